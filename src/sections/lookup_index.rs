//! `LKIX`: an exact nearest-start-state index (optional, since v1.3): per palette entry a
//! k-d tree over its IRFs' start states (q, q̇) with a bounding box per node over the M
//! coordinates that spread the entry's starts most, whose leaves are contiguous runs of
//! the entry's IRFs (the writer stores each entry's IRFs in leaf order).
//!
//! ```text
//! header   u32 max_depth, u32 node_count, u32 M (1 ..= 32, ≤ 2r), u32 point_count
//! entries  [E + K] × (u32 root, u32 node_end, u32 point_first, u32 0)
//!            root = node_end = point_first = u32::MAX: no tree (the entry is scanned)
//! axes     u32 [E + K][M]   the coordinates (of the 2r) an entry's boxes span, distinct
//! nodes    [node_count] × (u32 a, u32 b, u32 kind, u32 0)
//!            kind 0, inner: a, b = children (after this node, before node_end)
//!            kind 1, leaf:  a = first IRF (relative to the entry's first), b = count ≥ 1
//! boxes    f32 [node_count][2][M]   per node the low corner, then the high corner
//! points   f32 [point_count][M]     each tree entry's start states on its M coordinates,
//!            IRF by IRF from point_first (a compact copy, read before a whole start)
//! ```
//!
//! A box's (or a point's) distance to a query over M coordinates is a lower bound on the
//! distance to every start under it (the other terms of d² are ≥ 0).
//!
//! Validation proves every index in range, links acyclic (children after their parent,
//! inside their entry's node range), depth ≤ `max_depth` ≤ [`MAX_DEPTH`], each tree's
//! leaves tiling its entry's IRFs exactly once in depth-first order, every box ordered
//! and finite, every leaf's starts inside its box and every child's box inside its
//! parent's. So a search can neither loop, overflow its fixed stack, read out of bounds,
//! nor prune the true nearest state.

use crate::bytes::{f32s, u32_at, u32s};
use crate::sections::{fourcc, plausible, slot, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"LKIX");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 3, built: cfg!(feature = "lookup-index"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// Deepest tree the format allows: the search keeps one pending entry per level.
pub const MAX_DEPTH: u32 = 48;

/// Most coordinates a box spans.
pub const MAX_BOX_AXES: usize = 32;

/// No tree for this entry: the player scans it.
pub const NO_TREE: u32 = u32::MAX;

const HEADER_WORDS: usize = 4;
const RECORD_WORDS: usize = 4;
const INNER: u32 = 0;
const LEAF: u32 = 1;

/// One node of a tree, with the box that holds every start under it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Node<'a> {
    Inner { children: [u32; 2], low: &'a [f32], high: &'a [f32] },
    Leaf { first: u32, count: u32, low: &'a [f32], high: &'a [f32] },
}

/// The index of a portrait.
#[derive(Clone, Copy)]
pub struct LookupIndex<'a> {
    max_depth: u32,
    entries: &'a [u32],
    axes: &'a [u32],
    nodes: &'a [u32],
    boxes: &'a [f32],
    points: &'a [f32],
    /// M: coordinates per box.
    box_axes: usize,
}

impl<'a> LookupIndex<'a> {
    fn layout(bytes: &'a [u8], entries: u32, reduced_dim: u32) -> QvResult<Self> {
        let words = u32s(bytes)?;
        let max_depth = u32_at(bytes, 0)?;
        let node_count = u32_at(bytes, 4)? as usize;
        let box_axes = u32_at(bytes, 8)? as usize;
        if box_axes == 0 || box_axes > MAX_BOX_AXES || box_axes > 2 * reduced_dim as usize {
            return Err(MALFORMED);
        }
        let entry_words = (entries as usize).checked_mul(RECORD_WORDS).ok_or(MALFORMED)?;
        let axis_words = (entries as usize).checked_mul(box_axes).ok_or(MALFORMED)?;
        let node_words = node_count.checked_mul(RECORD_WORDS).ok_or(MALFORMED)?;
        let box_floats = node_count.checked_mul(2 * box_axes).ok_or(MALFORMED)?;
        let point_floats = (u32_at(bytes, 12)? as usize).checked_mul(box_axes).ok_or(MALFORMED)?;
        let tables = HEADER_WORDS.checked_add(entry_words).and_then(|n| n.checked_add(axis_words)).and_then(|n| n.checked_add(node_words)).ok_or(MALFORMED)?;
        if words.len() != tables.checked_add(box_floats).and_then(|n| n.checked_add(point_floats)).ok_or(MALFORMED)? {
            return Err(MALFORMED);
        }
        let (entries, rest) = words.get(HEADER_WORDS..).ok_or(MALFORMED)?.split_at(entry_words);
        let (axes, rest) = rest.split_at(axis_words);
        let nodes = rest.get(..node_words).ok_or(MALFORMED)?;
        let floats = f32s(bytes.get(4 * tables..).ok_or(MALFORMED)?)?;
        let (boxes, points) = floats.split_at(box_floats);
        Ok(Self { max_depth, entries, axes, nodes, boxes, points, box_axes })
    }

    /// Depth bound of every tree (≤ `MAX_DEPTH`).
    pub fn max_depth(&self) -> u32 {
        self.max_depth
    }

    /// (root, node_end) of palette entry `entry` (an excitation, or E + force), or
    /// `None` when it has no tree.
    pub fn tree(&self, entry: u32) -> Option<(u32, u32)> {
        let at = (entry as usize).checked_mul(RECORD_WORDS)?;
        match *self.entries.get(at..at.checked_add(2)?)? {
            [NO_TREE, _] => None,
            [root, end] => Some((root, end)),
            _ => None,
        }
    }

    /// The compact copy of the start states of `entry`'s IRFs [first, first + count), M
    /// floats each.
    pub fn points(&self, entry: u32, first: u32, count: u32) -> Option<&'a [f32]> {
        let at = (entry as usize).checked_mul(RECORD_WORDS)?.checked_add(2)?;
        let from = (*self.entries.get(at)? as usize).checked_add(first as usize)?.checked_mul(self.box_axes)?;
        self.points.get(from..from.checked_add((count as usize).checked_mul(self.box_axes)?)?)
    }

    /// The coordinates the boxes of `entry` span, in the order they are summed.
    pub fn axes(&self, entry: u32) -> Option<&'a [u32]> {
        let at = (entry as usize).checked_mul(self.box_axes)?;
        self.axes.get(at..at.checked_add(self.box_axes)?)
    }

    /// Node `index`.
    pub fn node(&self, index: u32) -> Option<Node<'a>> {
        let at = (index as usize).checked_mul(RECORD_WORDS)?;
        let &[a, b, kind, _] = self.nodes.get(at..at.checked_add(RECORD_WORDS)?)? else { return None };
        let m = self.box_axes;
        let start = (index as usize).checked_mul(2 * m)?;
        let corners = self.boxes.get(start..start.checked_add(2 * m)?)?;
        let (low, high) = corners.split_at(m);
        match kind {
            INNER => Some(Node::Inner { children: [a, b], low, high }),
            LEAF => Some(Node::Leaf { first: a, count: b, low, high }),
            _ => None,
        }
    }

    /// The tree of one entry is well formed, its leaves tile the entry's IRFs, and
    /// every box holds what is under it.
    fn check_tree(&self, root: u32, end: u32, axes: &[u32], starts: &[f32], points: &[f32], width: usize) -> QvResult<()> {
        const LEVELS: usize = MAX_DEPTH as usize + 2;
        // Depth-first, first child first: (node, depth, parent).
        let mut stack = [(0u32, 0u32, u32::MAX); LEVELS];
        let mut top = 1;
        stack[0] = (root, 0, u32::MAX);
        let mut next_first = 0u32;
        while top > 0 {
            top -= 1;
            let (index, depth, parent) = stack[top];
            if index < root || index >= end || depth > self.max_depth {
                return Err(MALFORMED);
            }
            let node = self.node(index).ok_or(MALFORMED)?;
            let (Node::Inner { low, high, .. } | Node::Leaf { low, high, .. }) = node;
            for (&l, &h) in low.iter().zip(high) {
                plausible(l)?;
                plausible(h)?;
                if !(l <= h) {
                    return Err(MALFORMED);
                }
            }
            if parent != u32::MAX {
                let Some(Node::Inner { low: outer_low, high: outer_high, .. }) = self.node(parent) else { return Err(MALFORMED) };
                if !inside(low, outer_low, outer_high) || !inside(high, outer_low, outer_high) {
                    return Err(MALFORMED);
                }
            }
            match node {
                Node::Inner { children: [a, b], .. } => {
                    if a <= index || b <= index || a >= end || b >= end || top + 2 > LEVELS {
                        return Err(MALFORMED);
                    }
                    stack[top] = (b, depth + 1, index);
                    stack[top + 1] = (a, depth + 1, index);
                    top += 2;
                }
                Node::Leaf { first, count, low, high } => {
                    if first != next_first || count == 0 {
                        return Err(MALFORMED);
                    }
                    next_first = first.checked_add(count).ok_or(MALFORMED)?;
                    let run = starts.get(first as usize * width..next_first as usize * width).ok_or(MALFORMED)?;
                    let projected_inside =
                        |start: &[f32]| axes.iter().zip(low).zip(high).all(|((&k, &l), &h)| start.get(k as usize).is_some_and(|&x| l <= x && x <= h));
                    if !run.chunks_exact(width).all(projected_inside) {
                        return Err(MALFORMED);
                    }
                }
            }
        }
        if next_first as usize * width != starts.len() || points.len() != next_first as usize * axes.len() {
            return Err(MALFORMED);
        }
        // The compact copy is the starts themselves, bit for bit.
        for (start, point) in starts.chunks_exact(width).zip(points.chunks_exact(axes.len())) {
            for (&k, &x) in axes.iter().zip(point) {
                if start.get(k as usize).map(|s| s.to_bits()) != Some(x.to_bits()) {
                    return Err(MALFORMED);
                }
            }
        }
        Ok(())
    }
}

/// `point` lies in the box [low, high] (every coordinate).
fn inside(point: &[f32], low: &[f32], high: &[f32]) -> bool {
    point.len() == low.len() && point.iter().zip(low).zip(high).all(|((&x, &l), &h)| l <= x && x <= h)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let m = p.meta();
    let entries = m.excitation_count + m.force_count;
    let bytes = p.slot(SLOT).ok_or(MALFORMED)?;
    let index = LookupIndex::layout(bytes, entries, m.reduced_dim)?;
    if index.max_depth > MAX_DEPTH {
        return Err(MALFORMED);
    }
    let node_count = (index.nodes.len() / RECORD_WORDS) as u32;
    let width = 2 * p.reduced_dim();
    let (mut previous_end, mut points_end) = (0u32, 0u32);
    for entry in 0..entries {
        let at = entry as usize * RECORD_WORDS;
        let &[root, end, point_first, reserved] = index.entries.get(at..at + RECORD_WORDS).ok_or(MALFORMED)? else { return Err(MALFORMED) };
        if reserved != 0 {
            return Err(MALFORMED);
        }
        let axes = index.axes(entry).ok_or(MALFORMED)?;
        if root == NO_TREE {
            if end != NO_TREE || point_first != NO_TREE || axes.iter().any(|&k| k != 0) {
                return Err(MALFORMED);
            }
            continue;
        }
        // Distinct coordinates: a repeated one would count its gap twice.
        for (i, &k) in axes.iter().enumerate() {
            if k as usize >= width || axes.get(..i).is_some_and(|before| before.contains(&k)) {
                return Err(MALFORMED);
            }
        }
        // Trees own ascending, disjoint node and point ranges: validation is linear.
        if root < previous_end || root >= end || end > node_count || point_first != points_end {
            return Err(MALFORMED);
        }
        previous_end = end;
        let (first, count) = p.entry_irfs(entry).ok_or(MALFORMED)?;
        let points = index.points(entry, 0, count).ok_or(MALFORMED)?;
        index.check_tree(root, end, axes, p.start_states(first, count).ok_or(MALFORMED)?, points, width)?;
        points_end = point_first.checked_add(count).ok_or(MALFORMED)?;
    }
    // Every stored point belongs to a tree.
    if points_end as usize * index.box_axes != index.points.len() {
        return Err(MALFORMED);
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    /// The lookup index, when stored and built with `lookup-index`.
    pub fn lookup_index(&self) -> Option<LookupIndex<'a>> {
        if !INFO.built {
            return None;
        }
        let m = self.meta();
        LookupIndex::layout(self.slot(SLOT)?, m.excitation_count + m.force_count, m.reduced_dim).ok()
    }

    /// (first, count) of the IRFs of palette entry `entry`: excitation `entry`, or the
    /// continuations of force `entry − E`.
    pub fn entry_irfs(&self, entry: u32) -> Option<(u32, u32)> {
        let e = self.meta().excitation_count;
        match entry.checked_sub(e) {
            None => self.excitation(entry).map(|x| (x.irf_first, x.irf_count)),
            Some(k) => self.continuations(k),
        }
    }
}
