//! Nearest IRF start state in the portrait's metric d² = |Δq|² + τ_c²|Δq̇|².

/// Index (within `starts`) of the start state nearest to `x`, and its squared distance.
/// `starts` holds `2r` floats per IRF (q then q̇), `x` is (q, q̇). Ties go to the lower
/// index, so the choice is deterministic. `None` when `starts` is empty.
///
/// With `sorted_by_q0` (the portrait's lookup flag: starts ascending in q₀, the PCA
/// coordinate of largest variance) the search starts at x's q₀ and walks outwards,
/// stopping on each side once (Δq₀)² alone exceeds the best distance; it returns exactly
/// what the exhaustive scan would.
pub fn nearest(starts: &[f32], x: &[f32], tau_c_s: f32, sorted_by_q0: bool) -> Option<(u32, f32)> {
    if sorted_by_q0 {
        nearest_sorted(starts, x, tau_c_s)
    } else {
        nearest_exhaustive(starts, x, tau_c_s)
    }
}

fn nearest_sorted(starts: &[f32], x: &[f32], tau_c_s: f32) -> Option<(u32, f32)> {
    let width = x.len();
    let x0 = *x.first()?;
    if width % 2 != 0 {
        return None;
    }
    let count = starts.len() / width;
    let q0 = |i: usize| starts.get(i * width).copied().unwrap_or(f32::INFINITY);
    // First start with q₀ ≥ x₀ (binary search over the sorted q₀ column).
    let (mut lo, mut hi) = (0usize, count);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if q0(mid) < x0 {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    let mut best: Option<(u32, f32)> = None;
    let (mut down, mut up) = (lo, lo); // next candidates: down - 1 and up
    while down > 0 || up < count {
        let bound = best.map_or(f32::INFINITY, |(_, d)| d);
        let gap = |i: usize| (q0(i) - x0) * (q0(i) - x0);
        let down_gap = if down > 0 { gap(down - 1) } else { f32::INFINITY };
        let up_gap = if up < count { gap(up) } else { f32::INFINITY };
        // Stop when neither side can hold a state within the best distance (ties count:
        // an equal distance at a lower index must still be found).
        let take_down = down_gap <= up_gap;
        let (i, g) = if take_down { (down.wrapping_sub(1), down_gap) } else { (up, up_gap) };
        if !(g <= bound) {
            break;
        }
        if take_down {
            down -= 1;
        } else {
            up += 1;
        }
        let Some(start) = starts.get(i * width..(i + 1) * width) else { break };
        let d = distance_squared(start, x, tau_c_s);
        let better = match best {
            None => true,
            Some((j, b)) => d < b || (d == b && (i as u32) < j),
        };
        if better {
            best = Some((i as u32, d));
        }
    }
    best
}

fn nearest_exhaustive(starts: &[f32], x: &[f32], tau_c_s: f32) -> Option<(u32, f32)> {
    let width = x.len();
    if width == 0 || width % 2 != 0 {
        return None;
    }
    let r = width / 2;
    let (xq, xv) = x.split_at(r);
    let w = tau_c_s * tau_c_s;
    let mut best: Option<(u32, f32)> = None;
    for (index, start) in starts.chunks_exact(width).enumerate() {
        let bound = best.map_or(f32::INFINITY, |(_, d)| d);
        let (sq, sv) = start.split_at(r);
        // Positions first; give up on this IRF as soon as it cannot win.
        let mut d = squared_distance(sq, xq);
        if d >= bound {
            continue;
        }
        d += w * squared_distance(sv, xv);
        if d < bound {
            best = Some((index as u32, d));
        }
    }
    best
}

/// Squared distance in the stored metric between two (q, q̇) states.
pub fn distance_squared(a: &[f32], b: &[f32], tau_c_s: f32) -> f32 {
    let r = a.len().min(b.len()) / 2;
    let (aq, av) = a.split_at(r);
    let (bq, bv) = b.split_at(r);
    squared_distance(aq, bq) + tau_c_s * tau_c_s * squared_distance(av, bv)
}

fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
    // Four partial sums: lets the compiler use SIMD lanes without reassociating freely,
    // so results stay bit-identical across runs of one build.
    let mut acc = [0.0f32; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for lane in 0..4 {
            let diff = x[lane] - y[lane];
            acc[lane] += diff * diff;
        }
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += (x - y) * (x - y);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_nearest_with_velocity_weight() {
        // r = 1: states (q, q̇).
        let starts = [0.0, 10.0, 1.0, 0.0, 5.0, 5.0];
        for sorted in [false, true] {
            assert_eq!(nearest(&starts, &[0.0, 0.0], 1.0, sorted).map(|(i, _)| i), Some(1));
            // With no velocity weight, q alone decides: q = 0 is exact.
            assert_eq!(nearest(&starts, &[0.0, 0.0], 0.0, sorted).map(|(i, _)| i), Some(0));
            assert_eq!(nearest(&[], &[0.0, 0.0], 1.0, sorted), None);
        }
    }

    #[test]
    fn the_sorted_walk_finds_what_the_exhaustive_scan_finds() {
        // r = 2, a sorted q₀ column with duplicates (ties must resolve to the lower index).
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            ((state >> 8) % 64) as f32 / 16.0 - 2.0
        };
        let mut starts: std::vec::Vec<[f32; 4]> = (0..300).map(|_| [next(), next(), next(), next()]).collect();
        starts.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let flat: std::vec::Vec<f32> = starts.iter().flatten().copied().collect();
        for _ in 0..500 {
            let x = [next(), next(), next(), next()];
            for tau_c in [0.0, 0.3, 2.0] {
                assert_eq!(nearest(&flat, &x, tau_c, true), nearest(&flat, &x, tau_c, false));
            }
        }
    }
}
