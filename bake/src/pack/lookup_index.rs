//! `LKIX`: a k-d tree with a bounding box per node over each large palette entry's start
//! states, for exact lookups in far less than a scan. The tree's leaves are runs of the
//! entry's IRFs, so the writer stores each entry's IRFs in leaf order (`plan`, before the
//! core sections are laid out); the lookup breaks ties by that order, as the scan does.

use quaver::sections::lookup_index::{MAX_BOX_AXES, MAX_DEPTH, NO_TREE, TAG};

use super::{f32_bytes, u32_bytes, Choice, Context, Entry, IrfData, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: TAG, key: "lookup_index", scene_default: Choice::Auto, accepts_auto: true, encode };

/// Starts per leaf. Measured at 16,384 IRFs, r = 32 (`benches/lookup.rs`), with the
/// player's scalar bounds: 8 → 3.7 µs, 16 → 3.4 µs, 32 → 3.2 µs p50 on real-shaped
/// queries. With its vector bounds (16 starts at a time), the mean of 3,000 real-shaped
/// lookups replayed 20 times was 2.55 µs at 16, 2.34 µs at 32 and 2.48 µs at 64 (one
/// session): 8 % for 32, kept at 16 because a new leaf size changes every tree the writer
/// writes, the goldens' too (`tests/golden.rs` reproduces them byte for byte).
pub const LEAF_SIZE: usize = 16;

/// Coordinates a box (and the compact copy of each start) spans, at most 2r: the
/// widest-spread ones carry most of a distance, and fewer are fewer bytes to read. At
/// 16,384 IRFs, r = 32: 4 → 4.6 µs, 8 → 3.4 µs, 16 → 3.7 µs p50 (real-shaped queries).
/// With the player's vector bounds, twice each in one session: 8 → 2.67 / 2.63 µs,
/// 16 → 2.85 / 2.86 µs. At r = 8, 16 axes (all of them) are 2.31 against 2.06–2.15 µs
/// on real-shaped queries but 6 against 34 µs p50 on uniform ones; the bars are on the
/// real-shaped ones, so 8.
pub const BOX_AXES: usize = 8;

/// Below this many IRFs `Auto` leaves an entry to the scan. At 64 IRFs the tree already
/// wins on states along trajectories but loses on arbitrary ones (0.38 against 0.24 µs,
/// r = 8); from 128 it wins on both (`cargo bench -p quaver --bench lookup`).
pub const AUTO_MIN_IRFS: usize = 128;

/// One node, laid out in depth-first preorder within its entry.
#[derive(Clone, Debug, PartialEq)]
struct Node {
    /// Inner: the two children (global node indices); leaf: (first, count) in the entry.
    a: u32,
    b: u32,
    leaf: bool,
    /// The box of every start under it on the entry's axes: low corner, then high.
    corners: Vec<f32>,
}

/// The trees of a portrait, built before its IRFs are laid out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// Per palette entry (excitations, then forces): (root, node_end), or none.
    trees: Vec<Option<(u32, u32)>>,
    /// Per palette entry, the coordinates its boxes span (M each; zeros without a tree).
    axes: Vec<Vec<u32>>,
    box_axes: usize,
    nodes: Vec<Node>,
    max_depth: u32,
}

/// Palette entry index of an IRF's entry: excitation e, or E + force.
fn entry_index(entry: Entry, excitations: usize) -> usize {
    match entry {
        Entry::Excitation(e) => e as usize,
        Entry::Continuation(k) => excitations + k as usize,
    }
}

/// Builds the trees for the entries that get one and reorders `cx.irfs` within each such
/// entry into leaf order. `None` when no entry gets a tree (the section is left out).
pub(super) fn plan(cx: &mut Context<'_>, choice: Choice) -> Option<Plan> {
    let data = cx.data;
    let (r, e_count) = (data.reduced_dim, data.excitations.len());
    let entries = e_count + data.forces.len();
    let min = match choice {
        Choice::Off => return None,
        Choice::On => 2,
        Choice::Auto => AUTO_MIN_IRFS,
    };
    let tau_c = data.tau_c_s;
    let box_axes = BOX_AXES.min(2 * r).min(MAX_BOX_AXES);
    let mut plan = Plan { trees: vec![None; entries], axes: vec![vec![0; box_axes]; entries], box_axes, nodes: Vec::new(), max_depth: 0 };
    let mut at = 0;
    for entry in 0..entries {
        let count = cx.irfs[at..].iter().take_while(|i| entry_index(i.entry, e_count) == entry).count();
        let range = at..at + count;
        at += count;
        if count < min {
            continue;
        }
        let points: Vec<&IrfData> = cx.irfs[range.clone()].to_vec();
        let all: Vec<usize> = (0..count).collect();
        let mut axes: Vec<usize> = (0..2 * r).collect();
        axes.sort_by(|&a, &b| spread(&points, &all, a, r, tau_c).total_cmp(&spread(&points, &all, b, r, tau_c)).reverse().then(a.cmp(&b)));
        axes.truncate(box_axes);
        let mut order = all;
        let root = plan.nodes.len() as u32;
        let depth = build(&points, &mut order, 0, count, r, tau_c, &axes, &mut plan.nodes, 0);
        plan.axes[entry] = axes.iter().map(|&k| k as u32).collect();
        plan.max_depth = plan.max_depth.max(depth);
        plan.trees[entry] = Some((root, plan.nodes.len() as u32));
        let reordered: Vec<&IrfData> = order.iter().map(|&i| points[i]).collect();
        cx.irfs[range].copy_from_slice(&reordered);
    }
    (plan.max_depth <= MAX_DEPTH && plan.trees.iter().any(Option::is_some)).then_some(plan)
}

/// Range of coordinate `axis` over the starts `among`, in the lookup metric's units
/// (velocities scaled by τ_c).
fn spread(points: &[&IrfData], among: &[usize], axis: usize, r: usize, tau_c: f32) -> f64 {
    let (min, max) = among.iter().map(|&i| points[i].start[axis]).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    (max as f64 - min as f64) * if axis < r { 1.0 } else { tau_c as f64 }
}

/// The subtree over `order[lo..hi]` (start states of `points`), appended in preorder;
/// reorders that slice into leaf order and returns the subtree's depth. Splits the axis
/// of widest spread in the lookup metric (velocities weighted by τ_c) at the median,
/// ties by position, so the tree is deterministic.
#[allow(clippy::too_many_arguments)]
fn build(points: &[&IrfData], order: &mut [usize], lo: usize, hi: usize, r: usize, tau_c: f32, axes: &[usize], nodes: &mut Vec<Node>, depth: u32) -> u32 {
    let me = nodes.len();
    let slice = &mut order[lo..hi];
    let m = axes.len();
    let mut corners = vec![f32::INFINITY; m];
    corners.extend(vec![f32::NEG_INFINITY; m]);
    for &i in slice.iter() {
        for (k, &axis) in axes.iter().enumerate() {
            let x = points[i].start[axis];
            corners[k] = corners[k].min(x);
            corners[m + k] = corners[m + k].max(x);
        }
    }
    nodes.push(Node { a: lo as u32, b: (hi - lo) as u32, leaf: true, corners });
    if hi - lo <= LEAF_SIZE {
        return depth;
    }
    let axis = (0..2 * r).max_by(|&a, &b| spread(points, slice, a, r, tau_c).total_cmp(&spread(points, slice, b, r, tau_c)).then(b.cmp(&a))).unwrap_or(0);
    slice.sort_by(|&i, &j| points[i].start[axis].total_cmp(&points[j].start[axis]).then(i.cmp(&j)));
    let mid = lo + (hi - lo) / 2;
    let left = nodes.len() as u32;
    let left_depth = build(points, order, lo, mid, r, tau_c, axes, nodes, depth + 1);
    let right = nodes.len() as u32;
    let right_depth = build(points, order, mid, hi, r, tau_c, axes, nodes, depth + 1);
    (nodes[me].a, nodes[me].b, nodes[me].leaf) = (left, right, false);
    left_depth.max(right_depth)
}

/// Leaves store (first, count) relative to their entry; `build` gave them positions
/// within the entry's slice, which is the same thing.
fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let Some(plan) = &cx.lookup else { return Ok(None) };
    // The compact copy of each tree entry's starts, in the stored (leaf) order.
    let e_count = cx.data.excitations.len();
    let mut points = Vec::new();
    let mut point_first = Vec::new();
    for (entry, (tree, axes)) in plan.trees.iter().zip(&plan.axes).enumerate() {
        point_first.push(if tree.is_some() { (points.len() / plan.box_axes) as u32 } else { NO_TREE });
        if tree.is_some() {
            for irf in cx.irfs.iter().filter(|i| entry_index(i.entry, e_count) == entry) {
                points.extend(axes.iter().map(|&k| irf.start[k as usize]));
            }
        }
    }
    let mut words = vec![plan.max_depth, plan.nodes.len() as u32, plan.box_axes as u32, (points.len() / plan.box_axes) as u32];
    for (tree, first) in plan.trees.iter().zip(point_first) {
        let (root, end) = tree.unwrap_or((NO_TREE, NO_TREE));
        words.extend([root, end, first, 0]);
    }
    words.extend(plan.axes.iter().flatten());
    for n in &plan.nodes {
        words.extend([n.a, n.b, u32::from(n.leaf), 0]);
    }
    let mut bytes = u32_bytes(&words);
    bytes.extend(f32_bytes(&plan.nodes.iter().flat_map(|n| n.corners.iter().copied()).collect::<Vec<_>>()));
    bytes.extend(f32_bytes(&points));
    Ok(Some(bytes))
}
