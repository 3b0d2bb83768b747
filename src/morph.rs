//! The portrait's basis as morph targets (blend shapes), as `quaver export` writes them:
//! target i's deltas are column i of U over `weight_scale[i]`, and its weight is
//! q_i × `weight_scale[i]`. Each scale is a power of two, so the blend is exact to the bit,
//! chosen so that every state the library stores has its weights within [−1, 1] (engines
//! and DCC tools clamp or scale blend-shape weights: Blender's shape keys stop at ±10,
//! Unity's sliders show 0–100 %).

use crate::portrait::Portrait;
use crate::status::{QvResult, Status};

/// The weight scales into `out[..r]`: per mode 1 / s with s the smallest power of two at
/// least every stored |q_i| (the rest states, every IRF's start and samples); 1 for a mode
/// that never moves.
pub fn weight_scales(portrait: &Portrait<'_>, out: &mut [f32]) -> QvResult<()> {
    let r = portrait.reduced_dim();
    let out = out.get_mut(..r).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
    out.fill(0.0);
    let take = |out: &mut [f32], k: usize, x: f32| {
        if let Some(m) = out.get_mut(k) {
            *m = m.max(libm::fabsf(x));
        }
    };
    let m = portrait.meta();
    for f in 0..m.force_count {
        for (k, &x) in portrait.force_rest(f).unwrap_or(&[]).iter().enumerate() {
            take(out, k, x);
        }
    }
    for j in 0..m.irf_count {
        for (k, &x) in portrait.start_states(j, 1).and_then(|s| s.get(..r)).unwrap_or(&[]).iter().enumerate() {
            take(out, k, x);
        }
        for s in 0..portrait.irf(j).map_or(0, |irf| irf.sample_count) {
            for k in 0..r {
                take(out, k, portrait.sample_value(j, s, k).unwrap_or(0.0));
            }
        }
    }
    for x in out.iter_mut() {
        *x = if *x > 0.0 && x.is_finite() { 1.0 / libm::exp2f(libm::ceilf(libm::log2f(*x))) } else { 1.0 };
    }
    Ok(())
}
