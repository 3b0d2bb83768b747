//! Playback against the analytic system a synthetic portrait tabulates: exact at the
//! stored samples, within interpolation error between them, through continuation chains
//! to rest; errors that change nothing; bit-identical determinism.

use quaver::sections::{bounds, normal_basis, triangles, velocities};
use quaver::{Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SplitMix, SyntheticSpec, SyntheticSystem};

struct Fixture {
    bytes: AlignedBytes,
    system: SyntheticSystem,
    spec: SyntheticSpec,
}

fn fixture(options: PackOptions) -> Fixture {
    let spec = SyntheticSpec::default();
    let (data, system) = synthetic(&spec);
    Fixture { bytes: AlignedBytes::new(&pack::write(&data, &options).unwrap()), system, spec }
}

fn with_player<R>(f: &Fixture, run: impl FnOnce(&mut Player<'_, '_>) -> R) -> R {
    let portrait = Portrait::open(&f.bytes).expect("valid");
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).unwrap();
    run(&mut player)
}

/// Exact state of the synthetic system `t` seconds after excitation `e` from rest.
fn truth_after_hit_from_rest(f: &Fixture, e: usize, t: f64) -> Vec<f64> {
    let r = f.spec.reduced_dim;
    let force = f.system.excitation_force[e] as usize;
    f.system.oscillators.evolve(&vec![0.0; r], &f.system.kicks[e], &f.system.rest[force], t).0
}

fn max_abs_diff(a: &[f32], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| (x as f64 - y).abs()).fold(0.0, f64::max)
}

#[test]
fn a_hit_from_rest_plays_its_irf_exactly_at_the_samples() {
    let f = fixture(PackOptions::default());
    let dt = f.spec.sample_dt_s;
    with_player(&f, |p| {
        for e in [0usize, 2] {
            p.reset().unwrap();
            p.excite(e as u32).unwrap();
            assert!(!p.is_at_rest());
            for s in 0..f.spec.samples - 1 {
                let truth = truth_after_hit_from_rest(&f, e, s as f64 * dt as f64);
                // Stored in f32; time accumulates in f32: a few ulps of the amplitude.
                assert!(max_abs_diff(p.reduced_state(), &truth) < 1e-5, "excitation {e}, sample {s}");
                p.advance(dt).unwrap();
            }
        }
    });
}

/// Largest interpolation error over one IRF when the game's dt is not the bake's.
fn interpolation_error(options: PackOptions) -> (f64, f64) {
    let f = fixture(options);
    let h = f.spec.sample_dt_s as f64;
    let game_dt = (h / 3.1) as f32;
    let amplitude = f.system.kicks[0].iter().zip(&f.system.oscillators.omega).map(|(k, w)| k.abs() / w).fold(0.0, f64::max);
    let worst = with_player(&f, |p| {
        p.excite(0).unwrap();
        let mut worst: f64 = 0.0;
        let mut t = 0.0f64;
        while t < h * (f.spec.samples - 2) as f64 {
            p.advance(game_dt).unwrap();
            t += game_dt as f64;
            worst = worst.max(max_abs_diff(p.reduced_state(), &truth_after_hit_from_rest(&f, 0, t)));
        }
        worst
    });
    (worst, amplitude)
}

#[test]
fn between_samples_the_error_is_the_interpolants() {
    let omega_max = SyntheticSpec::default().reduced_dim as f64 * 5.0 + 1.0;
    let h = SyntheticSpec::default().sample_dt_s as f64;
    // Cubic Hermite: |e| ≤ h⁴/384 · max|q⁗| ≤ h⁴ω⁴/384 · A.
    let (cubic, amplitude) = interpolation_error(PackOptions::default());
    let cubic_bound = (h * omega_max).powi(4) / 384.0 * amplitude * 2.0 + 1e-5;
    assert!(cubic < cubic_bound, "cubic error {cubic} > bound {cubic_bound}");
    // Linear (no stored velocities): |e| ≤ h²/8 · max|q̈| ≤ h²ω²/8 · A.
    let (linear, _) = interpolation_error(PackOptions::default().without(velocities::TAG));
    let linear_bound = (h * omega_max).powi(2) / 8.0 * amplitude * 2.0;
    assert!(linear < linear_bound, "linear error {linear} > bound {linear_bound}");
    assert!(cubic < linear, "stored velocities must make playback more accurate");
}

#[test]
fn continuation_chains_carry_the_motion_to_rest() {
    let f = fixture(PackOptions::default());
    let dt = 1.0 / 60.0f32;
    with_player(&f, |p| {
        p.excite(1).unwrap(); // switches to force 1, whose rest is not zero
        let mut t = 0.0f64;
        let mut hops = 0;
        let mut last_irf = p.state().irf();
        let mut worst: f64 = 0.0;
        while !p.is_at_rest() && t < 30.0 {
            p.advance(dt).unwrap();
            t += dt as f64;
            if p.state().irf() != last_irf {
                hops += 1;
                last_irf = p.state().irf();
            }
            worst = worst.max(max_abs_diff(p.reduced_state(), &truth_after_hit_from_rest(&f, 1, t)));
        }
        assert!(hops >= 2, "expected the chain to hop through continuations, got {hops}");
        assert!(p.is_at_rest(), "still playing after {t} s");
        // Chains start exactly where the previous IRF ended: the mismatch is rounding only.
        assert!(worst < 2e-3, "chain playback strayed {worst} from the analytic motion");
        let rest = &f.system.rest[1];
        assert!(max_abs_diff(p.reduced_state(), rest) <= 2e-3, "not at the rest state of force 1");
        assert_eq!(p.state().force(), 1);
    });
}

#[test]
fn a_huge_step_is_bounded_work_and_settles_at_rest() {
    let f = fixture(PackOptions::default());
    with_player(&f, |p| {
        p.excite(1).unwrap();
        p.advance(1.0e30).unwrap();
        assert!(p.is_at_rest());
        let rest: Vec<f32> = f.system.rest[1].iter().map(|&x| x as f32).collect();
        assert_eq!(p.reduced_state(), &rest[..]);
        p.advance(f32::MAX).unwrap();
        assert!(p.reduced_state().iter().all(|x| x.is_finite()));
    });
}

#[test]
fn bad_arguments_are_errors_that_change_nothing() {
    let f = fixture(PackOptions::default());
    with_player(&f, |p| {
        p.excite(0).unwrap();
        p.advance(0.05).unwrap();
        let state = p.state();
        let q = p.reduced_state().to_vec();
        assert_eq!(p.advance(f32::NAN), Err(Status::QV_ERROR_NOT_FINITE));
        assert_eq!(p.advance(f32::INFINITY), Err(Status::QV_ERROR_NOT_FINITE));
        assert_eq!(p.advance(-1e-3), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(p.excite(f.spec.excitations as u32), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(p.excite(u32::MAX), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(p.state(), state);
        assert_eq!(p.reduced_state(), &q[..]);
        let v = f.spec.vertices as u32;
        let mut xyz = vec![-7.0f32; 3 * v as usize];
        assert_eq!(p.positions(v - 1, 2, &mut xyz), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(p.positions(u32::MAX, 2, &mut xyz), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(p.positions(0, v, &mut xyz[..3 * v as usize - 1]), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
        assert!(xyz.iter().all(|&x| x == -7.0), "output written on failure");
        p.advance(0.0).unwrap(); // dt = 0 is fine
        assert_eq!(p.reduced_state(), &q[..]);
    });
    let portrait = Portrait::open(&f.bytes).unwrap();
    let mut short = vec![0.0f32; Player::buffer_len(&portrait) - 1];
    assert_eq!(Player::new(portrait, &mut short).err(), Some(Status::QV_ERROR_BUFFER_TOO_SMALL));
}

#[test]
fn positions_are_rest_plus_basis_times_q_for_any_range() {
    let f = fixture(PackOptions::default());
    let portrait = Portrait::open(&f.bytes).unwrap();
    let (r, v) = (portrait.reduced_dim(), f.spec.vertices);
    with_player(&f, |p| {
        p.excite(2).unwrap();
        p.advance(0.1).unwrap();
        let mut all = vec![0.0f32; 3 * v];
        p.positions(0, v as u32, &mut all).unwrap();
        let q = p.reduced_state();
        for vertex in 0..v {
            for axis in 0..3 {
                let mut want = portrait.rest_positions()[3 * vertex + axis] as f64;
                for i in 0..r {
                    want += portrait.basis_value(vertex, i, axis).unwrap() as f64 * q[i] as f64;
                }
                let got = all[3 * vertex + axis] as f64;
                assert!((got - want).abs() <= 1e-6 * (1.0 + want.abs()), "vertex {vertex}");
            }
        }
        // Disjoint ranges (as threads would fill them) give the same bits as one call.
        let mut pieces = vec![0.0f32; 3 * v];
        let split = 17u32;
        p.positions(0, split, &mut pieces[..3 * split as usize]).unwrap();
        p.positions(split, v as u32 - split, &mut pieces[3 * split as usize..]).unwrap();
        assert_eq!(all, pieces);
    });
}

#[test]
fn excite_picks_the_nearest_start_state_and_blends_the_mismatch_at_lambda() {
    let f = fixture(PackOptions::default());
    let portrait = Portrait::open(&f.bytes).unwrap();
    let m = *portrait.meta();
    let r = portrait.reduced_dim();
    with_player(&f, |p| {
        let mut rng = SplitMix(3);
        for _ in 0..40 {
            p.advance(rng.range(0.0, 0.3) as f32).unwrap();
            let e = (rng.next_u64() % f.spec.excitations as u64) as u32;
            let x: Vec<f32> = p.reduced_state().iter().chain(p.reduced_velocity()).copied().collect();
            p.excite(e).unwrap();
            let ex = portrait.excitation(e).unwrap();
            let distance = |j: u32| {
                let s = portrait.start_states(j, 1).unwrap();
                let w = (m.tau_c_s as f64).powi(2);
                (0..2 * r).map(|i| (s[i] as f64 - x[i] as f64).powi(2) * if i < r { 1.0 } else { w }).sum::<f64>()
            };
            let best = (ex.irf_first..ex.irf_first + ex.irf_count).map(distance).fold(f64::INFINITY, f64::min);
            let chosen = p.state().irf().unwrap();
            assert!((ex.irf_first..ex.irf_first + ex.irf_count).contains(&chosen));
            assert!(distance(chosen) <= best * (1.0 + 1e-5) + 1e-12, "not the nearest start state");
            // At τ = 0 the player is exactly where it was (positions do not pop).
            let start = portrait.start_states(chosen, 1).unwrap();
            let mut first = vec![0.0f32; r];
            portrait.sample(chosen, 0, false, &mut first);
            for i in 0..r {
                let expected_q = first[i] + (x[i] - start[i]);
                assert!((p.reduced_state()[i] - expected_q).abs() <= 1e-5, "pop at excite");
            }
            // After τ the mismatch has decayed by e^(−λτ).
            let tau = 2.0 * m.sample_dt_s;
            p.advance(tau).unwrap();
            let mut at = vec![0.0f32; r];
            portrait.sample(chosen, 2, false, &mut at);
            let fade = (-(m.lambda_per_s as f64) * tau as f64).exp();
            for i in 0..r {
                let expected = at[i] as f64 + (x[i] - start[i]) as f64 * fade;
                assert!((p.reduced_state()[i] as f64 - expected).abs() <= 1e-4, "blend is not e^(-λτ)");
            }
        }
    });
}

/// With `LTRN` (the synthetic system's exact dynamics) and no fade, a hit anywhere plays
/// the nearest IRF plus the mismatch carried by the system's own motion: the truth from
/// the actual state, for a linear system, whichever stored start was nearest, through
/// random hits, continuations and rest. The same portrait without `LTRN` fades the
/// mismatch and is off by its motion.
#[test]
fn transported_mismatches_play_a_linear_system_exactly_after_any_hits() {
    use quaver::sections::transport;
    let spec = SyntheticSpec::default();
    let (mut data, system) = synthetic(&spec);
    data.lambda_per_s = 0.0;
    let r = spec.reduced_dim;
    let worst = |options: PackOptions| {
        let bytes = AlignedBytes::new(&pack::write(&data, &options).unwrap());
        let portrait = Portrait::open(&bytes).unwrap();
        assert_eq!(portrait.section(transport::TAG).is_some(), options.choice(transport::TAG) == pack::Choice::On);
        let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
        let mut p = Player::new(portrait, &mut buffer).unwrap();
        let (mut q, mut v, mut force) = (vec![0.0f64; r], vec![0.0f64; r], 0usize);
        let (mut rng, mut worst, mut amplitude) = (SplitMix(21), 0.0f64, 0.0f64);
        for _ in 0..300 {
            if rng.unit() < 0.2 {
                let e = (rng.next_u64() % spec.excitations as u64) as usize;
                p.excite(e as u32).unwrap();
                v.iter_mut().zip(&system.kicks[e]).for_each(|(v, k)| *v += k);
                force = system.excitation_force[e] as usize;
            }
            // Whole samples: between them the cubic interpolant has its own error.
            let dt = (rng.next_u64() % 4) as f64 * spec.sample_dt_s as f64;
            p.advance(dt as f32).unwrap();
            (q, v) = system.oscillators.evolve(&q, &v, &system.rest[force], dt);
            worst = worst.max(max_abs_diff(p.reduced_state(), &q));
            amplitude = amplitude.max(q.iter().fold(0.0f64, |a, x| a.max(x.abs())));
        }
        worst / amplitude
    };
    let transported = worst(PackOptions::default().with(transport::TAG));
    let faded = worst(PackOptions::default());
    // f32 states and exp(Sτ) in f32 over hundreds of transitions (measured 1.5e-7).
    println!("worst error over the amplitude: transported {transported:.2e}, faded {faded:.2e}");
    assert!(transported < 1e-5, "transported: off by {transported:.2e} of the amplitude");
    assert!(faded > 1e-2, "faded: off by only {faded:.2e} of the amplitude");
}

/// FNV-1a over the bits of every position of a fixed script.
fn script_hash(f: &Fixture) -> u64 {
    with_player(f, |p| {
        let mut rng = SplitMix(11);
        let mut xyz = vec![0.0f32; 3 * f.spec.vertices];
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        for step in 0..600 {
            if step % 37 == 0 || rng.unit() < 0.03 {
                p.excite((rng.next_u64() % f.spec.excitations as u64) as u32).unwrap();
            }
            p.advance(rng.range(0.0, 0.05) as f32).unwrap();
            p.positions(0, f.spec.vertices as u32, &mut xyz).unwrap();
            for x in &xyz {
                for b in x.to_bits().to_le_bytes() {
                    hash = (hash ^ b as u64).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
        hash
    })
}

#[test]
fn same_calls_give_bit_identical_positions_and_the_golden_hash() {
    let f = fixture(PackOptions::default());
    let a = script_hash(&f);
    assert_eq!(a, script_hash(&f), "two players disagree on the same script");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/script_hash.txt");
    if std::env::var_os("QUAVER_BLESS").is_some() {
        std::fs::write(path, format!("{a:016x}\n")).unwrap();
    }
    let golden = std::fs::read_to_string(path).expect("tests/golden/script_hash.txt");
    assert_eq!(format!("{a:016x}"), golden.trim(), "playback output changed; re-bless only if intended");
}

#[test]
fn random_play_stays_finite_and_bounded() {
    let f = fixture(PackOptions::default().with_encoding(quaver::Encoding::Fixed16));
    with_player(&f, |p| {
        let mut rng = SplitMix(5);
        let mut peak: f32 = 0.0;
        for _ in 0..200_000 {
            if rng.unit() < 0.2 {
                p.excite((rng.next_u64() % f.spec.excitations as u64) as u32).unwrap();
            }
            p.advance(rng.range(0.0, 0.1) as f32).unwrap();
            for &q in p.reduced_state() {
                assert!(q.is_finite());
                peak = peak.max(q.abs());
            }
        }
        // Kicks of at most 2 per mode, ω ≥ 6: a few tenths per hit; allow a pile-up.
        assert!(peak < 10.0, "state grew to {peak}");
    });
}

/// A box around every point of `xyz`.
fn box_of(xyz: &[f32]) -> [f32; 6] {
    let mut b = [f32::INFINITY, f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
    for p in xyz.chunks_exact(3) {
        for a in 0..3 {
            b[a] = b[a].min(p[a]);
            b[a + 3] = b[a + 3].max(p[a]);
        }
    }
    b
}

#[test]
fn bounds_contain_every_vertex_through_random_play_in_every_encoding() {
    for encoding in [quaver::Encoding::F32, quaver::Encoding::F16, quaver::Encoding::Fixed16] {
        let f = fixture(PackOptions::default().with_encoding(encoding).with(triangles::TAG).with(bounds::TAG));
        let v = f.spec.vertices;
        let mut rng = SplitMix(21);
        let (mut worst_slack, mut frames) = (0.0f32, 0);
        with_player(&f, |p| {
            let mut xyz = vec![0.0f32; 3 * v];
            // At rest the box is the stored rest box, widened only by rounding.
            p.positions(0, v as u32, &mut xyz).unwrap();
            let (b, tight) = (p.bounds().unwrap(), box_of(&xyz));
            assert!((0..6).all(|a| (b[a] - tight[a]).abs() <= 1e-5), "{encoding:?} at rest: {b:?} vs {tight:?}");
            for step in 0..3000 {
                if rng.next_u64() % 9 == 0 {
                    p.excite((rng.next_u64() % 3) as u32).unwrap();
                }
                // Game steps between, on and far from the bake's samples.
                let dt = [0.004f32, 1.0 / 60.0, 0.05, 0.0][step % 4];
                p.advance(dt).unwrap();
                p.positions(0, v as u32, &mut xyz).unwrap();
                let (b, tight) = (p.bounds().unwrap(), box_of(&xyz));
                for a in 0..3 {
                    assert!(b[a] <= tight[a] && tight[a + 3] <= b[a + 3], "{encoding:?} step {step}: box {b:?} misses {tight:?}");
                    worst_slack = worst_slack.max((tight[a] - b[a]).max(b[a + 3] - tight[a + 3]));
                }
                frames += 1;
            }
        });
        // The box hugs the mesh: its slack stays small next to the mesh's own size.
        let extent = f.spec.vertices as f32 * 0.05;
        println!("{encoding:?}: {frames} frames, worst slack {worst_slack:.3e} (mesh extent {extent})");
        assert!(worst_slack < 0.2 * extent, "{encoding:?}: bounds {worst_slack} too loose to cull with");
    }
}

/// Area-weighted vertex normals in f64 from positions, the reference for the player's.
fn reference_normals(xyz: &[f32], triangles: &[[u32; 3]], v: usize) -> Vec<[f64; 3]> {
    let p = |i: u32| [xyz[3 * i as usize] as f64, xyz[3 * i as usize + 1] as f64, xyz[3 * i as usize + 2] as f64];
    let mut sum = vec![[0.0f64; 3]; v];
    for t in triangles {
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let (e1, e2) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
        let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
        for &i in t {
            (0..3).for_each(|k| sum[i as usize][k] += n[k]);
        }
    }
    sum.iter()
        .map(|s| {
            let l = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
            if l > 0.0 {
                s.map(|x| x / l)
            } else {
                [0.0; 3]
            }
        })
        .collect()
}

#[test]
fn normals_match_the_triangles_of_the_reconstructed_mesh_for_any_range() {
    let spec = SyntheticSpec::default();
    let (data, _) = synthetic(&spec);
    let f = fixture(PackOptions::default().with(triangles::TAG));
    let v = spec.vertices;
    with_player(&f, |p| {
        p.excite(1).unwrap();
        let mut xyz = vec![0.0f32; 3 * v];
        for _ in 0..5 {
            p.advance(0.03).unwrap();
            p.positions(0, v as u32, &mut xyz).unwrap();
            let want = reference_normals(&xyz, &data.triangles, v);
            let mut given = vec![0.0f32; 3 * v];
            p.normals(Some(&xyz), 0, v as u32, &mut given).unwrap();
            for (first, count) in [(0u32, v as u32), (3, 5), (v as u32 - 1, 1), (1, v as u32 / 2)] {
                let mut own = vec![7.0f32; 3 * count as usize];
                p.normals(None, first, count, &mut own).unwrap();
                for (k, n) in own.chunks_exact(3).enumerate() {
                    let i = first as usize + k;
                    let w = want[i];
                    let g = &given[3 * i..3 * i + 3];
                    let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    assert!((length - 1.0).abs() < 1e-5, "vertex {i}: |n| = {length}");
                    for a in 0..3 {
                        assert!((n[a] as f64 - w[a]).abs() < 1e-4, "vertex {i}: {n:?} vs {w:?}");
                        // Every path adds the same products in the same order.
                        assert_eq!(n[a].to_bits(), g[a].to_bits(), "vertex {i}: reconstructed {n:?} vs from positions {g:?}");
                    }
                }
            }
        }
        // Errors leave the output untouched.
        let mut out = vec![7.0f32; 6];
        assert_eq!(p.normals(None, v as u32 - 1, 2, &mut out), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(p.normals(None, 0, 3, &mut out), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
        assert_eq!(p.normals(Some(&xyz[..3]), 0, 2, &mut out), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
        assert!(out.iter().all(|&x| x == 7.0));
    });
    // A portrait baked without triangles or extents says so.
    let lean = fixture(PackOptions::default());
    with_player(&lean, |p| {
        let mut out = vec![0.0f32; 3];
        assert_eq!(p.normals(None, 0, 1, &mut out), Err(Status::QV_ERROR_MISSING_SECTION));
        assert_eq!(p.bounds(), Err(Status::QV_ERROR_MISSING_SECTION));
    });
}

#[test]
fn the_normal_basis_is_the_triangle_normals_to_first_order() {
    // A 5 × 5 grid in the xy-plane with a random basis: flat at rest, bent by any q.
    let spec = SyntheticSpec { vertices: 25, reduced_dim: 3, ..Default::default() };
    let (mut data, _) = synthetic(&spec);
    data.rest_positions = (0..25).flat_map(|i| [(i % 5) as f32 * 0.1, (i / 5) as f32 * 0.1, 0.0]).collect();
    data.triangles = (0..4u32)
        .flat_map(|y| {
            (0..4u32).flat_map(move |x| {
                let a = 5 * y + x;
                [[a, a + 1, a + 5], [a + 1, a + 6, a + 5]]
            })
        })
        .collect();
    let exact = AlignedBytes::new(&pack::write(&data, &PackOptions::default().with(triangles::TAG)).unwrap());
    let linear = AlignedBytes::new(&pack::write(&data, &PackOptions::default().with(normal_basis::TAG)).unwrap());
    let (exact, linear) = (Portrait::open(&exact).unwrap(), Portrait::open(&linear).unwrap());
    assert!(linear.triangles().is_none() && linear.normal_basis().is_some());
    let worst_angle = |scale: f32| -> f32 {
        let q: Vec<f32> = [0.7f32, -0.4, 0.9].iter().map(|x| x * scale).collect();
        let (mut a, mut b) = (vec![0.0f32; 75], vec![0.0f32; 75]);
        quaver::surface::normals(&exact, &q, None, 0, 25, &mut a).unwrap();
        quaver::surface::normals(&linear, &q, None, 0, 25, &mut b).unwrap();
        // atan2(|x × y|, x · y): well conditioned near zero, unlike acos.
        a.chunks_exact(3)
            .zip(b.chunks_exact(3))
            .map(|(x, y)| {
                let c = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
                (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt().atan2(x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
            })
            .fold(0.0, f32::max)
    };
    // Equal at rest; the error of dropping the quadratic term falls as q² (10× smaller q,
    // ~100× smaller angle).
    assert!(worst_angle(0.0) < 1e-6);
    let (big, small) = (worst_angle(0.2), worst_angle(0.02));
    println!("normal basis vs triangles: worst angle {:.3e} rad at |q|·0.2, {:.3e} at |q|·0.02", big, small);
    assert!(big > 1e-4 && small < big / 50.0, "{big} then {small}: not second order");
}
