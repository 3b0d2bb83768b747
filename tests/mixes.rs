//! Hits between two excitations (`excite_mix`): on a linear system the blend of the two
//! responses is the response to the mixed impulse, where snapping to the heavier one is
//! off by the other's share; the weight clamps to [0, 1]; bad arguments change nothing.

use quaver::{Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec, SyntheticSystem};

#[path = "support/response.rs"]
mod response;
use response::{play, two_hits_against_truth};

/// Excitations 0 and 2 switch to force 0, excitation 1 to force 1.
const A: u32 = 0;
const B: u32 = 2;
const OTHER_FORCE: u32 = 1;

fn portrait() -> (AlignedBytes, SyntheticSystem, SyntheticSpec) {
    let spec = SyntheticSpec::default();
    let (data, system) = synthetic(&spec);
    (AlignedBytes::new(&pack::write(&data, &PackOptions::default()).unwrap()), system, spec)
}

/// Largest |q − truth| for the kick (1 − w) k_A + w k_B from rest, and the largest |truth|.
fn error_against_truth(system: &SyntheticSystem, spec: &SyntheticSpec, w: f64, played: &[Vec<f32>]) -> (f64, f64) {
    let kick: Vec<f64> = system.kicks[A as usize].iter().zip(&system.kicks[B as usize]).map(|(a, b)| (1.0 - w) * a + w * b).collect();
    response::error_against_truth(system, spec, &kick, played)
}

#[test]
fn a_mix_plays_the_linear_response_to_the_mixed_impulse_and_snapping_does_not() {
    let (bytes, system, spec) = portrait();
    let n = spec.samples - 1;
    for w in [0.2, 0.5, 0.8] {
        let mixed = play(&bytes, n, spec.sample_dt_s, |p| p.excite_mix(A, B, w as f32));
        let snapped = play(&bytes, n, spec.sample_dt_s, |p| p.excite(if w > 0.5 { B } else { A }));
        let (mix_error, amplitude) = error_against_truth(&system, &spec, w, &mixed);
        let (snap_error, _) = error_against_truth(&system, &spec, w, &snapped);
        // Superposition: exact up to f32 storage and time accumulation.
        assert!(mix_error < 1e-5 * amplitude.max(1.0), "w = {w}: mix error {mix_error} of {amplitude}");
        // The two kicks differ in every mode, so the snap misses the other's share.
        assert!(snap_error > 0.05 * amplitude, "w = {w}: snap error {snap_error} of {amplitude}");
    }
}

#[test]
fn a_mix_on_a_moving_body_is_exact_with_transport() {
    // As for strengths (tests/strengths.rs): with LTRN and no fade the mismatch after the
    // impulse, which holds the share of the mix the played IRFs miss, is carried exactly.
    let spec = SyntheticSpec::default();
    let (mut data, system) = synthetic(&spec);
    data.lambda_per_s = 0.0;
    let bytes = AlignedBytes::new(&pack::write(&data, &PackOptions::default().with(quaver::sections::transport::TAG)).unwrap());
    assert!(Portrait::open(&bytes).unwrap().has_velocities(), "the matched choice needs TVEL");
    let kick = |w: f64| system.kicks[A as usize].iter().zip(&system.kicks[B as usize]).map(|(a, b)| (1.0 - w) * a + w * b).collect::<Vec<f64>>();
    for (first, second) in [(0.0, 0.35), (1.0, 0.8), (0.6, 0.1)] {
        let kicks = (&kick(first)[..], &kick(second)[..]);
        let (error, amplitude) = two_hits_against_truth(&bytes, &system, &spec, kicks, 9, |p, n| p.excite_mix(A, B, [first, second][n] as f32));
        assert!(error < 1e-4 * amplitude.max(1.0), "w {first} then {second}: error {error} of {amplitude}");
    }
}

#[test]
fn the_ends_play_each_excitation_and_the_weight_clamps() {
    let (bytes, _, spec) = portrait();
    let n = spec.samples + 20; // into the continuations
    let dt = spec.sample_dt_s;
    let entry = |e: u32| play(&bytes, n, dt, |p| p.excite(e));
    let mix = |a: u32, b: u32, w: f32| play(&bytes, n, dt, |p| p.excite_mix(a, b, w));
    assert_eq!(mix(A, B, 0.0), entry(A));
    assert_eq!(mix(A, B, 1.0), entry(B));
    assert_eq!(mix(A, B, -3.0), entry(A), "below 0: a alone");
    assert_eq!(mix(A, B, 7.0), entry(B), "above 1: b alone");
    assert_eq!(mix(A, A, 0.4), entry(A), "an excitation mixed with itself is itself");
    // The order of the two is the weight's side.
    assert_eq!(mix(A, B, 0.3), mix(B, A, 0.7));
}

#[test]
fn bad_mixes_are_errors_that_change_nothing() {
    let (bytes, _, spec) = portrait();
    let portrait = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut p = Player::new(portrait, &mut buffer).unwrap();
    p.excite_mix(A, B, 0.4).unwrap();
    assert!(p.state().partner().is_some());
    p.advance(2.5 * spec.sample_dt_s).unwrap();
    let (state, q) = (p.state(), p.reduced_state().to_vec());
    let excitations = portrait.meta().excitation_count;
    for (a, b, w, status) in [
        (A, B, f32::NAN, Status::QV_ERROR_NOT_FINITE),
        (A, B, f32::NEG_INFINITY, Status::QV_ERROR_NOT_FINITE),
        (A, OTHER_FORCE, 0.5, Status::QV_ERROR_OUT_OF_RANGE),
        (A, excitations, 0.5, Status::QV_ERROR_OUT_OF_RANGE),
        (excitations, B, 0.5, Status::QV_ERROR_OUT_OF_RANGE),
    ] {
        assert_eq!(p.excite_mix(a, b, w), Err(status), "{a}/{b} at {w}");
        assert_eq!((p.state(), p.reduced_state()), (state, &q[..]), "{a}/{b} at {w}");
    }
    // A mix while a mix plays, then back to rest.
    p.excite_mix(B, A, 0.9).unwrap();
    for _ in 0..2000 {
        p.advance(spec.sample_dt_s).unwrap();
        assert!(p.reduced_state().iter().all(|q| q.is_finite()));
    }
    assert!(p.is_at_rest());
}

/// `portrait` with hits between A and B also baked at these weights (entries 3, 4, 5).
fn with_levels() -> (AlignedBytes, SyntheticSystem, SyntheticSpec) {
    let spec = SyntheticSpec { mixes: &[0.25, 0.5, 0.75], ..Default::default() };
    let (data, system) = synthetic(&spec);
    (AlignedBytes::new(&pack::write(&data, &PackOptions::default().with(quaver::sections::mixes::TAG)).unwrap()), system, spec)
}

#[test]
fn excite_of_a_mix_end_or_level_plays_its_own_irf_from_rest_and_the_linear_response_on_a_moving_body() {
    let spec = SyntheticSpec { mixes: &[0.25, 0.5, 0.75], ..Default::default() };
    let (mut data, system) = synthetic(&spec);
    data.lambda_per_s = 0.0;
    let options = PackOptions::default().with(quaver::sections::mixes::TAG).with(quaver::sections::transport::TAG);
    let bytes = AlignedBytes::new(&pack::write(&data, &options).unwrap());
    let n = spec.samples + 20; // into the continuations
                               // Entries 3, 4, 5 are the levels at 0.25, 0.5, 0.75 of B.
    let weight = |e: u32| [(A, 0.0), (3, 0.25), (4, 0.5), (5, 0.75), (B, 1.0)].iter().find(|l| l.0 == e).unwrap().1;
    for e in [A, 3, 4, 5, B] {
        assert_eq!(play(&bytes, n, spec.sample_dt_s, |p| p.excite(e)), play(&bytes, n, spec.sample_dt_s, |p| p.excite_own(e)), "entry {e} from rest");
    }
    // While moving the pair's other weights are candidates too; with the mismatch carried
    // exactly (LTRN, λ = 0) whichever it picks plays the linear response.
    let kick = |w: f64| system.kicks[A as usize].iter().zip(&system.kicks[B as usize]).map(|(a, b)| (1.0 - w) * a + w * b).collect::<Vec<f64>>();
    for (first, second) in [(A, 4), (B, A), (3, 5), (5, B)] {
        let kicks = (&kick(weight(first))[..], &kick(weight(second))[..]);
        let (error, amplitude) = two_hits_against_truth(&bytes, &system, &spec, kicks, 9, |p, k| p.excite([first, second][k]));
        assert!(error < 1e-4 * amplitude.max(1.0), "entry {first} then {second}: error {error} of {amplitude}");
    }
}

#[test]
fn baked_weights_play_their_level_and_between_them_the_blend_is_linear() {
    let (bytes, system, spec) = with_levels();
    let portrait = Portrait::open(&bytes).unwrap();
    assert_eq!(portrait.mix_of(4), Some((A, B, 0.5)));
    assert_eq!(portrait.mix_of(A), None);
    let n = spec.samples + 20;
    let dt = spec.sample_dt_s;
    let entry = |e: u32| play(&bytes, n, dt, |p| p.excite(e));
    let mix = |a: u32, b: u32, w: f32| play(&bytes, n, dt, |p| p.excite_mix(a, b, w));
    assert_eq!(mix(A, B, 0.5), entry(4), "a baked weight plays its level");
    assert_eq!(mix(B, A, 0.75), entry(3), "from the other side, 1 − w");
    assert_eq!(mix(A, B, 0.0), entry(A));
    assert_eq!(mix(A, B, 1.0), entry(B));
    // Between the levels (and between an end and a level) still the linear response.
    for w in [0.1, 0.4, 0.9] {
        let played = play(&bytes, spec.samples - 1, dt, |p| p.excite_mix(A, B, w as f32));
        let (error, amplitude) = error_against_truth(&system, &spec, w, &played);
        assert!(error < 1e-5 * amplitude.max(1.0), "w = {w}: error {error} of {amplitude}");
        let bracket = portrait.mix_bracket(A, B, w as f32);
        let expect = [(A, 3), (3, 4), (5, B)][[0.1, 0.4, 0.9].iter().position(|&x| x == w).unwrap()];
        assert_eq!((bracket.below, bracket.above), expect, "w = {w}");
    }
}

#[test]
fn malformed_mix_levels_are_refused_on_open() {
    let spec = SyntheticSpec { mixes: &[0.25, 0.5], ..Default::default() };
    let (data, _) = synthetic(&spec);
    let options = PackOptions::default().with(quaver::sections::mixes::TAG);
    let good = pack::write(&data, &options).unwrap();
    assert!(Portrait::open(&AlignedBytes::new(&good)).is_ok());
    let offset = quaver_bake::pack::section_table(&good).iter().find(|s| s.0 == "MIXW").map(|s| s.2 as usize).expect("MIXW written");
    let words = |bytes: &mut Vec<u8>, at: usize, value: u32| bytes[offset + 4 * at..offset + 4 * at + 4].copy_from_slice(&value.to_le_bytes());
    // Entry 3 is (0, 2, 0.25): break it in each way validation names.
    for (at, value, why) in [
        (10, 1, "b under another force"),
        (9, 2, "a == b"),
        (10, 99, "b out of range"),
        (10, 4, "b is a level itself"),
        (11, 0.0f32.to_bits(), "weight 0"),
        (11, 1.0f32.to_bits(), "weight 1"),
        (11, f32::NAN.to_bits(), "weight NaN"),
        (11, 0.5f32.to_bits(), "twin of entry 4"),
        (2, 1, "a plain entry with a weight"),
    ] {
        let mut bad = good.clone();
        words(&mut bad, at, value);
        pack::seal(&mut bad);
        assert!(Portrait::open(&AlignedBytes::new(&bad)).is_err(), "{why}");
    }
}
