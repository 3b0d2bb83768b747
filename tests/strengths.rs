//! Hits between the baked strengths (`STRN`): on a linear system the blend of the two
//! neighbouring strengths' responses is the response at the requested strength, where
//! snapping to the nearest one is off by the strength ratio; requests clamp to the baked
//! range; bad strengths change nothing; portraits without families play strength 1.

use quaver::sections::strengths;
use quaver::{Blend, Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec, SyntheticSystem};

#[path = "support/response.rs"]
mod response;
use response::{play, two_hits_against_truth};

/// Excitation 0 (force 0) baked at strengths 1, 0.5 (entry 3) and 2 (entry 4).
const LEVELS: &[f64] = &[0.5, 2.0];
const HALF: u32 = 3;
const DOUBLE: u32 = 4;

fn with_families() -> PackOptions {
    PackOptions::default().with(strengths::TAG)
}

fn portrait(options: &PackOptions) -> (AlignedBytes, SyntheticSystem, SyntheticSpec) {
    portrait_fading_at(options, None)
}

/// `portrait`, with the mismatch fade λ set (1/s) instead of the synthetic default.
fn portrait_fading_at(options: &PackOptions, lambda_per_s: Option<f32>) -> (AlignedBytes, SyntheticSystem, SyntheticSpec) {
    let spec = SyntheticSpec { strengths: LEVELS, ..Default::default() };
    let (mut data, system) = synthetic(&spec);
    data.lambda_per_s = lambda_per_s.unwrap_or(data.lambda_per_s);
    (AlignedBytes::new(&pack::write(&data, options).unwrap()), system, spec)
}

/// Largest |q − truth| over the samples, for a hit of `strength` × excitation 0's kick
/// from rest, and the largest |truth| (the motion's amplitude).
fn error_against_truth(system: &SyntheticSystem, spec: &SyntheticSpec, strength: f64, played: &[Vec<f32>]) -> (f64, f64) {
    let kick: Vec<f64> = system.kicks[0].iter().map(|k| k * strength).collect();
    response::error_against_truth(system, spec, &kick, played)
}

#[test]
fn between_baked_strengths_the_blend_is_the_linear_response_and_snapping_is_not() {
    let (bytes, system, spec) = portrait(&with_families());
    let n = spec.samples - 1;
    for strength in [0.7, 1.5, 1.9] {
        let blended = play(&bytes, n, spec.sample_dt_s, |p| p.excite_scaled(0, strength as f32));
        let snapped = play(&bytes, n, spec.sample_dt_s, |p| p.excite_at(0, strength as f32, Blend::Nearest));
        let (blend_error, amplitude) = error_against_truth(&system, &spec, strength, &blended);
        let (snap_error, _) = error_against_truth(&system, &spec, strength, &snapped);
        // Linear superposition: exact up to f32 storage and time accumulation.
        assert!(blend_error < 1e-5 * amplitude.max(1.0), "strength {strength}: blend error {blend_error} of {amplitude}");
        // The nearest level misses by |s − s_nearest| / s of the motion (≥ 5 % here).
        assert!(snap_error > 0.04 * amplitude, "strength {strength}: snap error {snap_error} of {amplitude}");
    }
}

#[test]
fn the_nearest_strength_plus_the_rest_of_the_impulse_is_exact_with_transport() {
    // The rest of the impulse rides on the mismatch, which LTRN carries exactly here
    // when it does not fade (λ = 0).
    let (bytes, system, spec) = portrait_fading_at(&with_families().with(quaver::sections::transport::TAG), Some(0.0));
    for strength in [0.7, 1.5] {
        let played = play(&bytes, spec.samples - 1, spec.sample_dt_s, |p| p.excite_at(0, strength as f32, Blend::Extrapolated));
        let (error, amplitude) = error_against_truth(&system, &spec, strength, &played);
        assert!(error < 1e-4 * amplitude.max(1.0), "strength {strength}: error {error} of {amplitude}");
    }
}

#[test]
fn a_hit_on_a_moving_body_carries_what_its_irfs_miss_and_is_exact_with_transport() {
    // With LTRN and no fade (λ = 0) the mismatch is carried exactly, so a hit on a body
    // already moving plays the linear response whichever of the family's IRFs it picks,
    // provided the mismatch holds the strength they miss: a test of the unit impulse's
    // velocity jump and of the strengths the choice adds up.
    let (bytes, system, spec) = portrait_fading_at(&with_families().with(quaver::sections::transport::TAG), Some(0.0));
    assert!(Portrait::open(&bytes).unwrap().has_velocities(), "the matched choice needs TVEL");
    let kick = |s: f32| system.kicks[0].iter().map(|k| k * s as f64).collect::<Vec<f64>>();
    for (first, second) in [(0.7f32, 1.6f32), (2.0, 0.55), (1.0, 1.3), (0.5, 0.5)] {
        let kicks = (&kick(first)[..], &kick(second)[..]);
        let (error, amplitude) = two_hits_against_truth(&bytes, &system, &spec, kicks, 7, |p, n| p.excite_scaled(0, [first, second][n]));
        assert!(error < 1e-4 * amplitude.max(1.0), "{first} then {second}: error {error} of {amplitude}");
    }
}

#[test]
fn excite_of_a_family_entry_plays_its_own_irf_from_rest_and_the_linear_response_on_a_moving_body() {
    let (bytes, system, spec) = portrait_fading_at(&with_families().with(quaver::sections::transport::TAG), Some(0.0));
    let n = spec.samples + 20; // into the continuations
    for e in [0, HALF, DOUBLE] {
        assert_eq!(play(&bytes, n, spec.sample_dt_s, |p| p.excite(e)), play(&bytes, n, spec.sample_dt_s, |p| p.excite_own(e)), "entry {e} from rest");
    }
    // A second hit while moving weighs the other strengths' IRFs; with the mismatch
    // carried exactly (LTRN, λ = 0) whichever it picks plays the linear response.
    let kick = |s: f64| system.kicks[0].iter().map(|k| k * s).collect::<Vec<f64>>();
    for (first, second) in [(0, HALF), (DOUBLE, 0), (HALF, DOUBLE)] {
        let strength = |e: u32| [(0, 1.0), (HALF, 0.5), (DOUBLE, 2.0)].iter().find(|l| l.0 == e).unwrap().1;
        let kicks = (&kick(strength(first))[..], &kick(strength(second))[..]);
        let (error, amplitude) = two_hits_against_truth(&bytes, &system, &spec, kicks, 7, |p, k| p.excite([first, second][k]));
        assert!(error < 1e-4 * amplitude.max(1.0), "entry {first} then {second}: error {error} of {amplitude}");
    }
}

#[test]
fn at_a_baked_strength_it_plays_that_entry_and_outside_the_range_it_clamps() {
    let (bytes, _, spec) = portrait(&with_families());
    let n = spec.samples + 20; // into the continuations
    let dt = spec.sample_dt_s;
    let entry = |e: u32| play(&bytes, n, dt, |p| p.excite(e));
    let scaled = |s: f32| play(&bytes, n, dt, |p| p.excite_scaled(0, s));
    assert_eq!(scaled(1.0), entry(0), "strength 1 is qv_player_excite");
    assert_eq!(scaled(0.5), entry(HALF));
    assert_eq!(scaled(2.0), entry(DOUBLE));
    assert_eq!(scaled(50.0), entry(DOUBLE), "above the range: the highest strength");
    assert_eq!(scaled(0.0), entry(HALF), "below the range: the lowest strength");
    // Any entry of the family names it.
    assert_eq!(play(&bytes, n, dt, |p| p.excite_scaled(DOUBLE, 1.5)), scaled(1.5));
    // Excitations without a range have the one strength 1.
    assert_eq!(play(&bytes, n, dt, |p| p.excite_scaled(1, 3.0)), entry(1));
    let portrait = Portrait::open(&bytes).unwrap();
    assert_eq!(portrait.strength_range(0), Some((0.5, 2.0)));
    assert_eq!(portrait.strength_range(HALF), Some((0.5, 2.0)));
    assert_eq!(portrait.strength_range(1), Some((1.0, 1.0)));
    assert_eq!(portrait.strength_range(5), None);
}

#[test]
fn without_strength_families_every_strength_plays_strength_one() {
    let (bytes, _, spec) = portrait(&PackOptions::default());
    let n = spec.samples;
    let dt = spec.sample_dt_s;
    assert_eq!(play(&bytes, n, dt, |p| p.excite_scaled(0, 1.7)), play(&bytes, n, dt, |p| p.excite(0)));
    assert_eq!(Portrait::open(&bytes).unwrap().strength_range(0), Some((1.0, 1.0)));
}

#[test]
fn bad_strengths_are_errors_that_change_nothing() {
    let (bytes, _, spec) = portrait(&with_families());
    let portrait = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut p = Player::new(portrait, &mut buffer).unwrap();
    p.excite_scaled(0, 1.3).unwrap();
    p.advance(3.5 * spec.sample_dt_s).unwrap();
    let (state, q) = (p.state(), p.reduced_state().to_vec());
    for (strength, status) in [(f32::NAN, Status::QV_ERROR_NOT_FINITE), (f32::INFINITY, Status::QV_ERROR_NOT_FINITE), (-1.0, Status::QV_ERROR_OUT_OF_RANGE)] {
        assert_eq!(p.excite_scaled(0, strength), Err(status), "strength {strength}");
        assert_eq!((p.state(), p.reduced_state()), (state, &q[..]), "strength {strength}");
    }
    assert_eq!(p.excite_scaled(99, 1.0), Err(Status::QV_ERROR_OUT_OF_RANGE));
    assert_eq!((p.state(), p.reduced_state()), (state, &q[..]));
}

#[test]
fn a_blend_hands_over_to_continuations_and_comes_to_rest() {
    let (bytes, _, spec) = portrait(&with_families());
    let portrait = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut p = Player::new(portrait, &mut buffer).unwrap();
    p.excite_scaled(0, 1.4).unwrap();
    assert!(p.state().partner().is_some());
    p.advance(0.3 * spec.sample_dt_s).unwrap();
    p.excite_scaled(0, 0.8).unwrap(); // again while the blend plays
    for _ in 0..2000 {
        p.advance(spec.sample_dt_s).unwrap();
        assert!(p.reduced_state().iter().all(|q| q.is_finite()));
    }
    assert!(p.is_at_rest());
    assert_eq!(p.state().partner(), None);
}
