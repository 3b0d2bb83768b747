//! One hit from rest through the Rust player, against the synthetic system's exact
//! response (tests/strengths.rs, tests/mixes.rs).

use quaver::{Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::synthetic::{SyntheticSpec, SyntheticSystem};

/// q over `samples` frames of `dt` after `hit` from rest.
pub fn play(bytes: &AlignedBytes, samples: usize, dt: f32, hit: impl FnOnce(&mut Player<'_, '_>) -> Result<(), Status>) -> Vec<Vec<f32>> {
    let portrait = Portrait::open(bytes).unwrap();
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut p = Player::new(portrait, &mut buffer).unwrap();
    hit(&mut p).unwrap();
    (0..samples)
        .map(|_| {
            let q = p.reduced_state().to_vec();
            p.advance(dt).unwrap();
            q
        })
        .collect()
}

/// Two hits through the Rust player, `before` samples apart, the second on the moving
/// body: the largest |q − truth| over `spec.samples + 10` samples after it, and the
/// largest |truth|, against the exact motion under force 0 of the velocity kick `first`
/// from rest with `second` added at the second hit.
pub fn two_hits_against_truth(
    bytes: &AlignedBytes,
    system: &SyntheticSystem,
    spec: &SyntheticSpec,
    (first, second): (&[f64], &[f64]),
    before: usize,
    mut hit: impl FnMut(&mut Player<'_, '_>, usize) -> Result<(), Status>,
) -> (f64, f64) {
    let portrait = Portrait::open(bytes).unwrap();
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut p = Player::new(portrait, &mut buffer).unwrap();
    let dt = spec.sample_dt_s;
    hit(&mut p, 0).unwrap();
    for _ in 0..before {
        p.advance(dt).unwrap();
    }
    hit(&mut p, 1).unwrap();
    let rest = &system.rest[0];
    let (q, mut v) = system.oscillators.evolve(rest, first, rest, before as f64 * dt as f64);
    v.iter_mut().zip(second).for_each(|(v, k)| *v += k);
    let (mut error, mut amplitude) = (0.0f64, 0.0f64);
    for k in 0..spec.samples + 10 {
        let truth = system.oscillators.evolve(&q, &v, rest, k as f64 * dt as f64).0;
        for (&a, &b) in p.reduced_state().iter().zip(&truth) {
            error = error.max((a as f64 - b).abs());
            amplitude = amplitude.max(b.abs());
        }
        p.advance(dt).unwrap();
    }
    (error, amplitude)
}

/// Largest |q − truth| over `played` (one sample dt apart), for the velocity `kick` from
/// rest under force 0, and the largest |truth| (the motion's amplitude).
pub fn error_against_truth(system: &SyntheticSystem, spec: &SyntheticSpec, kick: &[f64], played: &[Vec<f32>]) -> (f64, f64) {
    let r = spec.reduced_dim;
    let (mut error, mut amplitude) = (0.0f64, 0.0f64);
    for (s, q) in played.iter().enumerate() {
        let truth = system.oscillators.evolve(&vec![0.0; r], kick, &system.rest[0], s as f64 * spec.sample_dt_s as f64).0;
        for (&a, &b) in q.iter().zip(&truth) {
            error = error.max((a as f64 - b).abs());
            amplitude = amplitude.max(b.abs());
        }
    }
    (error, amplitude)
}
