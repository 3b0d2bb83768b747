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
    // The baker's box width, known at compile time, unrolls the bounds into a few
    // vector operations; any other width takes the same code with a run-time count.
    match axes.len() {
        8 => search_with::<8>(index, entry, root, axes, starts, x, tau_c_s),
        _ => search_with::<0>(index, entry, root, axes, starts, x, tau_c_s),
    }
}

/// Starts whose compact bounds a leaf computes together, before reading any start in
/// full: one branch per survivor instead of one per start.
const BOUND_BATCH: usize = 16;

/// `search` over boxes of `M` coordinates (0: as many as `axes`).
fn search_with<const M: usize>(index: &LookupIndex<'_>, entry: u32, root: u32, axes: &[u32], starts: &[f32], x: &[f32], tau_c_s: f32) -> Option<(u32, f32)> {
    const LEVELS: usize = MAX_DEPTH as usize + 2;
    let width = x.len();
    let w = tau_c_s * tau_c_s;
    let m = if M == 0 { axes.len().min(MAX_BOX_AXES) } else { M };
    // The query on the boxes' coordinates, with each one's weight in the metric.
    let (mut xs, mut ws) = ([0.0f32; MAX_BOX_AXES], [0.0f32; MAX_BOX_AXES]);
    for ((xk, wk), &k) in xs.iter_mut().zip(ws.iter_mut()).zip(axes.get(..m)?) {
        *xk = *x.get(k as usize)?;
        *wk = if (k as usize) < width / 2 { 1.0 } else { w };
    }
    let (xs, ws) = (&xs[..m], &ws[..m]);
    // A box bound and a point's distance each carry a relative f32 error below
    // (2r + 8) ε; scaling the bound down by twice both keeps every pruned start strictly
    // farther than the best.
    let keep = 1.0 - 4.0 * (width as f32 + 8.0) * f32::EPSILON;
    let ruled_out = |bound: f32, limit: f32| bound * keep > limit;
    let mut best: Option<(u32, f32)> = None;
    let mut stack = [(0u32, 0.0f32); LEVELS];
    stack[0] = (root, 0.0);
    let mut top = 1usize;
    while top > 0 {
        top -= 1;
        let (node, bound) = stack[top];
        let limit = best.map_or(f32::INFINITY, |(_, d)| d);
        if ruled_out(bound, limit) {
            continue;
        }
        // Every start below is at least as far as the best: only a lower index could
        // still win the tie. Exact ties are common (every walk of a bake starts its first
        // hit from rest), and without this a hit at rest would read every tied start.
        // (Nearer-first with ties to the first child finds the lowest tied index first;
        // the index test keeps the rule right whatever the order.)
        if let Some((j, _)) = best {
            if bound * keep >= limit && first_irf(index, node)? > j {
                continue;
            }
        }
        match index.node(node)? {
            Node::Leaf { first, count, .. } => {
                let run = starts.get((first as usize).checked_mul(width)?..(first as usize).checked_add(count as usize)?.checked_mul(width)?)?;
                let points = index.points(entry, first, count)?;
                for ((batch_first, run), points) in (first..).step_by(BOUND_BATCH).zip(run.chunks(BOUND_BATCH * width)).zip(points.chunks(BOUND_BATCH * m)) {
                    // The compact copies first: most starts are ruled out from their few
                    // coordinates, without reading the whole start.
                    let limit = best.map_or(f32::INFINITY, |(_, d)| d);
                    let mut near = if M != 0 {
                        lanes::survivors::<M>(points, xs.try_into().ok()?, ws.try_into().ok()?, keep, limit)
                    } else {
                        survivors(points, xs, ws, keep, limit)
                    };
                    while near != 0 {
                        let bit = near.trailing_zeros();
                        near &= near - 1;
                        let start = run.get(bit as usize * width..)?.get(..width)?;
                        let i = batch_first + bit;
                        let limit = best.map_or(f32::INFINITY, |(_, d)| d);
                        if let Some(d) = bounded_distance(start, x, w, limit, true) {
                            if best.is_none_or(|(j, b)| d < b || (d == b && i < j)) {
                                best = Some((i, d));
                            }
                        }
                    }
                }
            }
            Node::Inner { children: [a, b], .. } => {
                let corners = |child: u32| -> Option<(&[f32], &[f32])> {
                    let (Node::Inner { low, high, .. } | Node::Leaf { low, high, .. }) = index.node(child)?;
                    Some((low.get(..m)?, high.get(..m)?))
                };
                let (ca, cb) = (corners(a)?, corners(b)?);
                let (da, db) = if M != 0 {
                    fn fixed<const M: usize>(c: &[f32]) -> Option<&[f32; M]> {
                        c.try_into().ok()
                    }
                    lanes::box_pair::<M>([fixed(ca.0)?, fixed(ca.1)?, fixed(cb.0)?, fixed(cb.1)?], xs.try_into().ok()?, ws.try_into().ok()?)
                } else {
                    (box_distance(ca.0, ca.1, xs, ws), box_distance(cb.0, cb.1, xs, ws))
                };
                let (ea, eb) = ((a, da), (b, db));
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

/// The lowest IRF (relative to the entry) under `node`: its leftmost leaf's first, as
/// the leaves tile the entry in depth-first order, first child first. At most
/// `MAX_DEPTH` steps on a validated tree (children come after their parent).
fn first_irf(index: &LookupIndex<'_>, mut node: u32) -> Option<u32> {
    for _ in 0..=MAX_DEPTH {
        match index.node(node)? {
            Node::Leaf { first, .. } => return Some(first),
            Node::Inner { children: [a, _], .. } => node = a,
        }
    }
    None
}

/// Σ wₖ max(0, lₖ − xₖ, xₖ − hₖ)² over the box's coordinates (zero inside the box), in
/// four lanes.
#[inline(always)]
fn box_distance(low: &[f32], high: &[f32], x: &[f32], weight: &[f32]) -> f32 {
    let mut acc = [0.0f32; 4];
    let (mut cl, mut ch, mut cx, mut cw) = (low.chunks_exact(4), high.chunks_exact(4), x.chunks_exact(4), weight.chunks_exact(4));
    for (((l, h), v), w) in (&mut cl).zip(&mut ch).zip(&mut cx).zip(&mut cw) {
        for lane in 0..4 {
            let gap = (l[lane] - v[lane]).max(v[lane] - h[lane]).max(0.0);
            acc[lane] += w[lane] * gap * gap;
        }
    }
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (((l, h), v), w) in cl.remainder().iter().zip(ch.remainder()).zip(cx.remainder()).zip(cw.remainder()) {
        let gap = (l - v).max(v - h).max(0.0);
        sum += w * gap * gap;
    }
    sum
}

/// Bit i set when point i (`x.len()` coordinates each, at most 32 points) may be nearer
/// than `limit`: `!(point_distance · keep > limit)`, not `≤`, so that a NaN bound (an
/// overflowed gap times a zero weight) rules nothing out.
fn survivors(points: &[f32], x: &[f32], weight: &[f32], keep: f32, limit: f32) -> u32 {
    points.chunks_exact(x.len()).enumerate().fold(0, |near, (bit, point)| near | (u32::from(!(point_distance(point, x, weight) * keep > limit)) << bit))
}

/// Σ wₖ (pₖ − xₖ)² over the compact coordinates, in four lanes.
#[inline(always)]
fn point_distance(point: &[f32], x: &[f32], weight: &[f32]) -> f32 {
    let mut acc = [0.0f32; 4];
    let (mut cp, mut cx, mut cw) = (point.chunks_exact(4), x.chunks_exact(4), weight.chunks_exact(4));
    for ((p, v), w) in (&mut cp).zip(&mut cx).zip(&mut cw) {
        for lane in 0..4 {
            let d = p[lane] - v[lane];
            acc[lane] += w[lane] * d * d;
        }
    }
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for ((p, v), w) in cp.remainder().iter().zip(cx.remainder()).zip(cw.remainder()) {
        sum += w * (p - v) * (p - v);
    }
    sum
}

#[cfg(not(target_arch = "x86_64"))]
mod lanes {
    /// `super::survivors` of points of `N` coordinates.
    #[inline(always)]
    pub(super) fn survivors<const N: usize>(points: &[f32], x: &[f32; N], weight: &[f32; N], keep: f32, limit: f32) -> u32 {
        super::survivors(points, x, weight, keep, limit)
    }

    /// `box_distance` of two boxes [low a, high a, low b, high b] of `N` coordinates.
    #[inline(always)]
    pub(super) fn box_pair<const N: usize>(corners: [&[f32; N]; 4], x: &[f32; N], weight: &[f32; N]) -> (f32, f32) {
        (super::box_distance(corners[0], corners[1], x, weight), super::box_distance(corners[2], corners[3], x, weight))
    }
}

/// Vector bounds for `N` = 4, 8, 12 or 16 coordinates (checked at compile time), with
/// the portable bounds' bits: a point's (or box's) four lane sums accumulate its
/// coordinates four at a time in `point_distance`'s order, and a 4 × 4 transpose adds
/// them as it does.
#[cfg(target_arch = "x86_64")]
mod lanes {
    use core::arch::x86_64::*;

    /// The query and the weights as up to four vectors.
    struct Query {
        x: [__m128; 4],
        w: [__m128; 4],
    }

    impl Query {
        #[inline(always)]
        fn new<const N: usize>(x: &[f32; N], weight: &[f32; N]) -> Self {
            // (`search_with::<0>` names these too, but never calls them.)
            const { assert!(N % 4 == 0 && N <= 16) };
            // SAFETY: SSE2 is in the x86-64 baseline; chunk c < N / 4 reads floats
            // 4c .. 4c + 4 of an N-float array.
            unsafe {
                let zero = _mm_setzero_ps();
                let (mut xs, mut ws) = ([zero; 4], [zero; 4]);
                for c in 0..N / 4 {
                    xs[c] = _mm_loadu_ps(x.as_ptr().add(4 * c));
                    ws[c] = _mm_loadu_ps(weight.as_ptr().add(4 * c));
                }
                Self { x: xs, w: ws }
            }
        }

        /// The four lane sums of Σ w (p − x)² over the N floats at `p`.
        ///
        /// # Safety
        /// `p` points to N readable floats.
        #[inline(always)]
        unsafe fn point<const N: usize>(&self, p: *const f32) -> __m128 {
            // SAFETY: SSE2 is in the x86-64 baseline; the caller gives N floats at `p`.
            unsafe {
                let mut acc = _mm_setzero_ps();
                for c in 0..N / 4 {
                    let d = _mm_sub_ps(_mm_loadu_ps(p.add(4 * c)), self.x[c]);
                    acc = _mm_add_ps(acc, _mm_mul_ps(_mm_mul_ps(self.w[c], d), d));
                }
                acc
            }
        }

        /// The four lane sums of Σ w max(l − x, x − h, 0)² (nothing here is NaN, so
        /// `maxps` takes what `f32::max` takes).
        ///
        /// # Safety
        /// `l` and `h` point to N readable floats.
        #[inline(always)]
        unsafe fn gap<const N: usize>(&self, l: *const f32, h: *const f32) -> __m128 {
            // SAFETY: SSE2 is in the x86-64 baseline; the caller gives N floats at each.
            unsafe {
                let mut acc = _mm_setzero_ps();
                for c in 0..N / 4 {
                    let x = self.x[c];
                    let gap = _mm_max_ps(_mm_max_ps(_mm_sub_ps(_mm_loadu_ps(l.add(4 * c)), x), _mm_sub_ps(x, _mm_loadu_ps(h.add(4 * c)))), _mm_setzero_ps());
                    acc = _mm_add_ps(acc, _mm_mul_ps(_mm_mul_ps(self.w[c], gap), gap));
                }
                acc
            }
        }
    }

    /// (s0₀ + s0₁) + (s0₂ + s0₃), … for four vectors of lane sums: one sum per lane.
    #[inline(always)]
    fn add_lanes(s0: __m128, s1: __m128, s2: __m128, s3: __m128) -> __m128 {
        // SAFETY: SSE2 is in the x86-64 baseline; register operations only.
        unsafe {
            let (lo01, hi01, lo23, hi23) = (_mm_unpacklo_ps(s0, s1), _mm_unpackhi_ps(s0, s1), _mm_unpacklo_ps(s2, s3), _mm_unpackhi_ps(s2, s3));
            let (a0, a1) = (_mm_movelh_ps(lo01, lo23), _mm_movehl_ps(lo23, lo01));
            let (a2, a3) = (_mm_movelh_ps(hi01, hi23), _mm_movehl_ps(hi23, hi01));
            _mm_add_ps(_mm_add_ps(a0, a1), _mm_add_ps(a2, a3))
        }
    }

    /// `super::survivors` of points of `N` coordinates, four points at a time.
    #[inline(always)]
    pub(super) fn survivors<const N: usize>(points: &[f32], x: &[f32; N], weight: &[f32; N], keep: f32, limit: f32) -> u32 {
        let query = Query::new(x, weight);
        let mut quads = points.chunks_exact(4 * N);
        let mut near = 0u32;
        let mut bit = 0;
        // SAFETY: SSE2 is in the x86-64 baseline; each point read is one of a quad's four
        // N-float points.
        unsafe {
            let (keep4, limit4) = (_mm_set1_ps(keep), _mm_set1_ps(limit));
            for quad in &mut quads {
                let p = quad.as_ptr();
                let sums = add_lanes(query.point::<N>(p), query.point::<N>(p.add(N)), query.point::<N>(p.add(2 * N)), query.point::<N>(p.add(3 * N)));
                near |= (_mm_movemask_ps(_mm_cmpngt_ps(_mm_mul_ps(sums, keep4), limit4)) as u32) << bit;
                bit += 4;
            }
        }
        near | super::survivors(quads.remainder(), x, weight, keep, limit) << bit
    }

    /// `box_distance` of two boxes [low a, high a, low b, high b] of `N` coordinates.
    #[inline(always)]
    pub(super) fn box_pair<const N: usize>(corners: [&[f32; N]; 4], x: &[f32; N], weight: &[f32; N]) -> (f32, f32) {
        let query = Query::new(x, weight);
        let mut sums = [0.0f32; 4];
        // SAFETY: SSE2 is in the x86-64 baseline; the corners are N-float arrays and the
        // store writes the 4 floats of `sums`.
        unsafe {
            let zero = _mm_setzero_ps();
            let a = query.gap::<N>(corners[0].as_ptr(), corners[1].as_ptr());
            let b = query.gap::<N>(corners[2].as_ptr(), corners[3].as_ptr());
            _mm_storeu_ps(sums.as_mut_ptr(), add_lanes(a, b, zero, zero));
        }
        (sums[0], sums[1])
    }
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

    /// The vector bounds (on x86-64; the portable ones elsewhere, trivially) give the
    /// bits of `point_distance` and `box_distance`, also where a gap overflows and a zero
    /// weight makes it NaN.
    #[test]
    fn vector_bounds_have_the_bits_of_the_portable_ones() {
        same_bits::<8>();
        same_bits::<16>();
    }

    fn same_bits<const N: usize>() {
        let special = [0.0, -0.0, 1e-45, 1e-20, 1.0, -2.5, 3e19, -1e30, f32::MAX, -f32::MAX];
        let mut next = crate::test_rng::xorshift(0x2545_F491);
        for round in 0..20_000 {
            let value = |bits: u32| if round % 3 == 0 { special[bits as usize % special.len()] } else { (bits as f32 / u32::MAX as f32 - 0.5) * 4.0 };
            let points: [f32; 16 * 13] = core::array::from_fn(|_| value(next()));
            let x: [f32; N] = core::array::from_fn(|_| value(next()));
            let w: [f32; N] = core::array::from_fn(|k| if k < N / 2 { 1.0 } else { [0.0, 0.25][round % 2] });
            let keep = 1.0 - 4.0 * 72.0 * f32::EPSILON;
            let count = 1 + round % 13;
            let points = &points[..N * count];
            // Limits on a point's own bound (and just below it) show a bound off by one bit.
            let edge = point_distance(&points[N * (round % count)..][..N], &x, &w) * keep;
            let limit = [f32::INFINITY, edge, f32::from_bits(edge.to_bits().saturating_sub(1)), 1.0][round % 4];
            let want = points.chunks_exact(N).enumerate().fold(0u32, |near, (bit, p)| near | (u32::from(!(point_distance(p, &x, &w) * keep > limit)) << bit));
            assert_eq!(lanes::survivors::<N>(points, &x, &w, keep, limit), want, "N = {N}, round {round}");
            let corner = |i: usize| -> [f32; N] { core::array::from_fn(|k| points[(N * i + k) % points.len()]) };
            let (la, lb) = (corner(0), corner(1));
            let (ha, hb): ([f32; N], [f32; N]) = (core::array::from_fn(|k| la[k].max(lb[k])), core::array::from_fn(|k| la[k].min(lb[k])));
            let (a, b) = lanes::box_pair::<N>([&la, &ha, &hb, &la], &x, &w);
            assert_eq!(
                (a.to_bits(), b.to_bits()),
                (box_distance(&la, &ha, &x, &w).to_bits(), box_distance(&hb, &la, &x, &w).to_bits()),
                "N = {N}, round {round}"
            );
        }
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
