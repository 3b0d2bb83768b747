//! Nearest IRF start state in the portrait's metric d² = |Δq|² + τ_c²|Δq̇|²: the
//! exhaustive scan, and the exact search of the `LKIX` trees, which chooses the same IRF
//! as the scan on every query, bit for bit.

use crate::sections::lookup_index::{LookupIndex, Node, MAX_BOX_AXES, MAX_DEPTH};
use crate::sections::Portrait;

/// How a lookup was answered (for the tools; the answer is the same either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// Every start state of the entry was compared.
    Scan,
    /// The entry's tree was searched.
    Tree,
}

/// The IRF of palette entry `entry` (an excitation, or E + force) whose start state is
/// nearest `x`, as an offset into the entry's IRFs, with its squared distance: the
/// scan's answer, found through the entry's tree when the portrait has one.
pub fn nearest_in(portrait: &Portrait<'_>, entry: u32, x: &[f32]) -> Option<(u32, f32, Route)> {
    let (first, count) = portrait.entry_irfs(entry)?;
    let starts = portrait.start_states(first, count)?;
    let tau_c = portrait.meta().tau_c_s;
    if cfg!(feature = "lookup-index") && x.iter().all(|v| v.is_finite()) {
        if let Some(index) = portrait.lookup_index() {
            if let (Some((root, _)), Some(axes)) = (index.tree(entry), index.axes(entry)) {
                // Any doubt (a tree that does not match, a distance that overflowed)
                // falls through to the scan, which then decides exactly as always.
                if let Some((offset, d)) = search(&index, entry, root, axes, starts, x, tau_c) {
                    if d.is_finite() {
                        return Some((offset, d, Route::Tree));
                    }
                }
            }
        }
    }
    nearest(starts, x, tau_c).map(|(offset, d)| (offset, d, Route::Scan))
}

/// Index (within `starts`) of the start state nearest to `x`, and its squared distance.
/// `starts` holds `2r` floats per IRF (q then q̇), `x` is (q, q̇). Ties go to the lower
/// index, so the choice is deterministic. `None` when `starts` is empty.
///
/// An exhaustive scan: it streams the start states once, and stops reading one as soon
/// as its partial distance reaches the best so far.
pub fn nearest(starts: &[f32], x: &[f32], tau_c_s: f32) -> Option<(u32, f32)> {
    let width = x.len();
    if width == 0 || width % 2 != 0 {
        return None;
    }
    let w = tau_c_s * tau_c_s;
    let mut best: Option<(u32, f32)> = None;
    for (index, start) in starts.chunks_exact(width).enumerate() {
        let bound = best.map_or(f32::INFINITY, |(_, d)| d);
        if let Some(d) = bounded_distance(start, x, w, bound, false) {
            if d < bound {
                best = Some((index as u32, d));
            }
        }
    }
    best
}

/// Depth-first search of one tree, nearer box first. A subtree is skipped only when the
/// distance from `x` to its box proves every start in it farther, in the scan's own f32
/// arithmetic, than the best so far; leaves compare with the scan's distance and its tie
/// rule (lowest index), so the answer is the scan's. `None` if the tree does not match
/// the starts (only on bytes `Portrait::open` rejected).
fn search(index: &LookupIndex<'_>, entry: u32, root: u32, axes: &[u32], starts: &[f32], x: &[f32], tau_c_s: f32) -> Option<(u32, f32)> {
    const LEVELS: usize = MAX_DEPTH as usize + 2;
    let width = x.len();
    let w = tau_c_s * tau_c_s;
    // The query on the boxes' coordinates, with each one's weight in the metric.
    let (mut xs, mut ws) = ([0.0f32; MAX_BOX_AXES], [0.0f32; MAX_BOX_AXES]);
    for ((xk, wk), &k) in xs.iter_mut().zip(ws.iter_mut()).zip(axes) {
        *xk = *x.get(k as usize)?;
        *wk = if (k as usize) < width / 2 { 1.0 } else { w };
    }
    let m = axes.len().min(MAX_BOX_AXES);
    let (xs, ws) = (&xs[..m], &ws[..m]);
    // A box bound and a point's distance each carry a relative f32 error below
    // (2r + 8) ε; scaling the bound down by twice both keeps every pruned start strictly
    // farther than the best.
    let keep = 1.0 - 4.0 * (width as f32 + 8.0) * f32::EPSILON;
    let mut best: Option<(u32, f32)> = None;
    let mut stack = [(0u32, 0.0f32); LEVELS];
    stack[0] = (root, 0.0);
    let mut top = 1usize;
    while top > 0 {
        top -= 1;
        let (node, bound) = stack[top];
        let limit = best.map_or(f32::INFINITY, |(_, d)| d);
        if bound * keep > limit {
            continue;
        }
        match index.node(node)? {
            Node::Leaf { first, count, .. } => {
                let run = starts.get((first as usize).checked_mul(width)?..(first as usize).checked_add(count as usize)?.checked_mul(width)?)?;
                let points = index.points(entry, first, count)?;
                for ((i, start), point) in (first..).zip(run.chunks_exact(width)).zip(points.chunks_exact(m)) {
                    let limit = best.map_or(f32::INFINITY, |(_, d)| d);
                    // The compact copy first: most starts are ruled out from its few
                    // coordinates, without reading the whole start.
                    if point_distance(point, xs, ws, limit / keep) * keep > limit {
                        continue;
                    }
                    if let Some(d) = bounded_distance(start, x, w, limit, true) {
                        if best.is_none_or(|(j, b)| d < b || (d == b && i < j)) {
                            best = Some((i, d));
                        }
                    }
                }
            }
            Node::Inner { children: [a, b], .. } => {
                let reach = |child: u32| -> Option<(u32, f32)> {
                    let (Node::Inner { low, high, .. } | Node::Leaf { low, high, .. }) = index.node(child)?;
                    Some((child, box_distance(low, high, xs, ws, limit / keep)))
                };
                let (ea, eb) = (reach(a)?, reach(b)?);
                let (near, far) = if ea.1 <= eb.1 { (ea, eb) } else { (eb, ea) };
                if top + 2 > LEVELS {
                    return None;
                }
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            }
        }
    }
    best
}

/// Σ wₖ max(0, lₖ − xₖ, xₖ − hₖ)² over the box's coordinates (zero inside the box), or
/// infinity once a partial sum exceeds `limit`. Four lanes; a check per 8 coordinates.
fn box_distance(low: &[f32], high: &[f32], x: &[f32], weight: &[f32], limit: f32) -> f32 {
    let mut acc = [0.0f32; 4];
    let (mut cl, mut ch, mut cx, mut cw) = (low.chunks_exact(4), high.chunks_exact(4), x.chunks_exact(4), weight.chunks_exact(4));
    for (n, (((l, h), v), w)) in (&mut cl).zip(&mut ch).zip(&mut cx).zip(&mut cw).enumerate() {
        for lane in 0..4 {
            let gap = (l[lane] - v[lane]).max(v[lane] - h[lane]).max(0.0);
            acc[lane] += w[lane] * gap * gap;
        }
        if n % 2 == 1 && (acc[0] + acc[1]) + (acc[2] + acc[3]) > limit {
            return f32::INFINITY;
        }
    }
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (((l, h), v), w) in cl.remainder().iter().zip(ch.remainder()).zip(cx.remainder()).zip(cw.remainder()) {
        let gap = (l - v).max(v - h).max(0.0);
        sum += w * gap * gap;
    }
    sum
}

/// Σ wₖ (pₖ − xₖ)² over the compact coordinates, or infinity once it exceeds `limit`.
fn point_distance(point: &[f32], x: &[f32], weight: &[f32], limit: f32) -> f32 {
    let mut acc = [0.0f32; 4];
    let (mut cp, mut cx, mut cw) = (point.chunks_exact(4), x.chunks_exact(4), weight.chunks_exact(4));
    for (n, ((p, v), w)) in (&mut cp).zip(&mut cx).zip(&mut cw).enumerate() {
        for lane in 0..4 {
            let d = p[lane] - v[lane];
            acc[lane] += w[lane] * d * d;
        }
        if n % 2 == 1 && (acc[0] + acc[1]) + (acc[2] + acc[3]) > limit {
            return f32::INFINITY;
        }
    }
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for ((p, v), w) in cp.remainder().iter().zip(cx.remainder()).zip(cw.remainder()) {
        sum += w * (p - v) * (p - v);
    }
    sum
}

/// d² of one start state, computed exactly as `distance_squared` computes it, or `None`
/// once a partial sum shows it reaches `bound` (`keep_ties`: exceeds it; an equal
/// distance may still win on its index). Partial sums of squares only grow, so a start
/// given up on could never have come out below the bound.
fn bounded_distance(start: &[f32], x: &[f32], velocity_weight: f32, bound: f32, keep_ties: bool) -> Option<f32> {
    let past = |d: f32| if keep_ties { d > bound } else { d >= bound };
    let r = x.len() / 2;
    let (sq, sv) = start.split_at(r.min(start.len()));
    let (xq, xv) = x.split_at(r);
    let dq = squared_distance_until(sq, xq, past)?;
    let dv = squared_distance_until(sv, xv, |partial| past(dq + velocity_weight * partial))?;
    Some(dq + velocity_weight * dv)
}

/// Squared distance in the stored metric between two (q, q̇) states.
pub fn distance_squared(a: &[f32], b: &[f32], tau_c_s: f32) -> f32 {
    let r = a.len().min(b.len()) / 2;
    let (aq, av) = a.split_at(r);
    let (bq, bv) = b.split_at(r);
    squared_distance(aq, bq) + tau_c_s * tau_c_s * squared_distance(av, bv)
}

fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
    squared_distance_until(a, b, |_| false).unwrap_or(f32::INFINITY)
}

/// Σ (aᵢ − bᵢ)², or `None` as soon as `give_up(partial sum)` after a block of 16 terms.
/// Four partial sums let the compiler use SIMD lanes without reassociating freely, so
/// results stay bit-identical across runs of one build; the checks only read them.
fn squared_distance_until(a: &[f32], b: &[f32], give_up: impl Fn(f32) -> bool) -> Option<f32> {
    let mut acc = [0.0f32; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (n, (x, y)) in (&mut ca).zip(&mut cb).enumerate() {
        for lane in 0..4 {
            let diff = x[lane] - y[lane];
            acc[lane] += diff * diff;
        }
        if n % 4 == 3 && give_up((acc[0] + acc[1]) + (acc[2] + acc[3])) {
            return None;
        }
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += (x - y) * (x - y);
    }
    let sum = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
    if give_up(sum) {
        None
    } else {
        Some(sum)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_nearest_with_velocity_weight() {
        // r = 1: states (q, q̇).
        let starts = [0.0, 10.0, 1.0, 0.0, 5.0, 5.0];
        assert_eq!(nearest(&starts, &[0.0, 0.0], 1.0).map(|(i, _)| i), Some(1));
        // With no velocity weight, q alone decides: q = 0 is exact.
        assert_eq!(nearest(&starts, &[0.0, 0.0], 0.0).map(|(i, _)| i), Some(0));
        assert_eq!(nearest(&[], &[0.0, 0.0], 1.0), None);
        // Exact ties go to the lower index.
        assert_eq!(nearest(&[1.0, 0.0, -1.0, 0.0], &[0.0, 0.0], 1.0).map(|(i, _)| i), Some(0));
    }

    #[test]
    fn giving_up_early_never_changes_a_distance() {
        let a: [f32; 67] = core::array::from_fn(|i| libm::sinf(i as f32 * 0.37));
        let b: [f32; 67] = core::array::from_fn(|i| libm::cosf(i as f32 * 0.11));
        let full = squared_distance(&a, &b);
        assert_eq!(squared_distance_until(&a, &b, |d| d > full), Some(full));
        assert_eq!(squared_distance_until(&a, &b, |d| d >= full), None);
    }
}
