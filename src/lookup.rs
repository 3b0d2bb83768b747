//! Nearest IRF start state in the portrait's metric d² = |Δq|² + τ_c²|Δq̇|².

/// Index (within `starts`) of the start state nearest to `x`, and its squared distance.
/// `starts` holds `2r` floats per IRF (q then q̇), `x` is (q, q̇). Ties go to the lower
/// index, so the choice is deterministic. `None` when `starts` is empty.
///
/// An exhaustive scan with early exit on the position part: it streams the start states
/// once. A walk outward from the query's q₀ over q₀-sorted starts was measured slower at
/// every size benchmarked (64–16384 IRFs, r = 8–64, benches/player.rs), so it is not used.
pub fn nearest(starts: &[f32], x: &[f32], tau_c_s: f32) -> Option<(u32, f32)> {
    let width = x.len();
    if width == 0 || width % 2 != 0 {
        return None;
    }
    let w = tau_c_s * tau_c_s;
    let mut best: Option<(u32, f32)> = None;
    for (index, start) in starts.chunks_exact(width).enumerate() {
        let bound = best.map_or(f32::INFINITY, |(_, d)| d);
        if let Some(d) = bounded_distance(start, x, w, bound) {
            if d < bound {
                best = Some((index as u32, d));
            }
        }
    }
    best
}

/// d² of one start state, or `None` once its position part alone reaches `bound` (the
/// velocity part is then never computed). Same arithmetic as `distance_squared`.
fn bounded_distance(start: &[f32], x: &[f32], velocity_weight: f32, bound: f32) -> Option<f32> {
    let r = x.len() / 2;
    let (sq, sv) = start.split_at(r.min(start.len()));
    let (xq, xv) = x.split_at(r);
    let d = squared_distance(sq, xq);
    if d >= bound {
        return None;
    }
    Some(d + velocity_weight * squared_distance(sv, xv))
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
        assert_eq!(nearest(&starts, &[0.0, 0.0], 1.0).map(|(i, _)| i), Some(1));
        // With no velocity weight, q alone decides: q = 0 is exact.
        assert_eq!(nearest(&starts, &[0.0, 0.0], 0.0).map(|(i, _)| i), Some(0));
        assert_eq!(nearest(&[], &[0.0, 0.0], 1.0), None);
        // Exact ties go to the lower index.
        assert_eq!(nearest(&[1.0, 0.0, -1.0, 0.0], &[0.0, 0.0], 1.0).map(|(i, _)| i), Some(0));
    }
}
