//! The demo scene baked with a lookup tree for every entry: on every hit of the held-out
//! eval scripts (and every continuation hand-over between them) the tree picks the
//! scan's IRF; `quaver eval`'s lookup study reports it. On the same portrait, palette
//! hits that weigh the IRFs of the strengths baked beside them follow the simulation
//! closer in bursts than the entry's own IRFs alone, and `quaver eval`'s table of run-time
//! methods puts the shipped playback where the transport and the neighbours take it, and
//! the reduced model with cubature ahead of it in bursts.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use quaver::lookup::{self, Route};
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::{bake, BakeOptions};
use quaver_bake::eval;
use quaver_bake::scene::Scene;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("demo_lookup");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Asserts the tree and the scan agree for `entry` at the player's current state.
fn agree(p: &Portrait<'_>, player: &Player<'_, '_>, entry: u32) -> bool {
    let x: Vec<f32> = player.reduced_state().iter().chain(player.reduced_velocity()).copied().collect();
    let (first, count) = p.entry_irfs(entry).unwrap();
    let scan = lookup::nearest(p.start_states(first, count).unwrap(), &x, p.meta().tau_c_s).unwrap();
    let (offset, d, route) = lookup::nearest_in(p, entry, &x).unwrap();
    assert_eq!((offset, d.to_bits()), (scan.0, scan.1.to_bits()), "entry {entry}: the tree and the scan differ");
    route == Route::Tree
}

/// The demo with a tree for every entry, untuned (τ_c and λ at their rules of thumb), baked
/// once for the tests of this file.
fn demo() -> &'static (Scene, AlignedBytes) {
    static DEMO: OnceLock<(Scene, AlignedBytes)> = OnceLock::new();
    DEMO.get_or_init(|| {
        let text = quaver_bake::demo::SCENE.replace("[output]", "[output]\nlookup_index = true").replace("tuning_scripts = 16", "tuning_scripts = 0");
        let scene = Scene::parse(&text, Path::new("demo.toml")).unwrap();
        assert_eq!(scene.sampling.tuning_scripts, 0, "the demo's tuning line changed: this test would tune");
        let out = scratch("demo.qvp");
        bake(&scene, Path::new("."), &out, BakeOptions { shard: None, quiet: true }).unwrap();
        let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
        (scene, bytes)
    })
}

/// The held-out scripts `quaver eval` plays (4 per regime), simulated once for the tests
/// of this file.
fn truth() -> &'static eval::Truth {
    static TRUTH: OnceLock<eval::Truth> = OnceLock::new();
    TRUTH.get_or_init(|| {
        let (scene, bytes) = demo();
        let frame_dt_s = Portrait::open(bytes).unwrap().meta().sample_dt_s as f64;
        let scripts = eval::scripts(scene, frame_dt_s, 4, scene.sampling.seed);
        eval::prepare_scripts(scene, &scene.build(Path::new(".")).unwrap(), frame_dt_s, scripts, eval::Simulate::Parallel).unwrap()
    })
}

#[test]
fn on_the_demo_every_lookup_of_the_eval_scripts_is_the_scans() {
    // Tuning τ_c and λ changes nothing this test checks: the tree answers as the scan.
    let (scene, bytes) = demo();
    let p = Portrait::open(bytes).unwrap();
    let e_count = p.meta().excitation_count;
    assert!((0..e_count).all(|e| p.lookup_index().unwrap().tree(e).is_some()), "every excitation has a tree");
    // The held-out scripts `quaver eval` plays (4 per regime), without simulating them.
    let frame_dt_s = p.meta().sample_dt_s as f64;
    let scripts = eval::scripts(scene, frame_dt_s, 4, scene.sampling.seed);
    let (mut hits, mut hand_overs) = (0, 0);
    for script in &scripts {
        let mut buffer = vec![0.0; Player::buffer_len(&p)];
        let mut player = Player::new(p, &mut buffer).unwrap();
        for f in 0..script.frames {
            for e in script.hits_at(f) {
                assert!(agree(&p, &player, e));
                hits += 1;
                player.excite(e).unwrap();
            }
            // The continuation lookup an advance may make: at the current force.
            let force = player.state().force();
            if p.continuations(force).unwrap().1 > 0 {
                agree(&p, &player, e_count + force);
                hand_overs += 1;
            }
            player.advance(frame_dt_s as f32).unwrap();
        }
    }
    assert!(hits >= 12 * 3, "{hits} hits");
    println!("{hits} hits and {hand_overs} continuation states checked");
    let rows = eval::lookup::lookup_study(&scripts, frame_dt_s, bytes).unwrap().expect("the portrait has an index");
    println!("{}", eval::lookup::markdown(&rows));
    assert_eq!(rows.iter().map(|r| r.hits).sum::<usize>(), hits);
    assert!(rows.iter().all(|r| r.tree_hits == r.hits));
}

#[test]
fn palette_hits_in_bursts_follow_the_simulation_closer_with_the_neighbouring_strengths() {
    // push is baked at 7 strengths: its entries' IRFs, shifted by the difference of the
    // impulses, cover states of a burst that the entry's own do not.
    let (scene, bytes) = demo();
    let truth = truth();
    let evaluation = eval::score(truth, bytes).unwrap();
    let rows = eval::neighbours::neighbours_study(scene, truth, &evaluation, bytes).unwrap().expect("push has a strength family");
    println!("{}", eval::neighbours::markdown(&rows));
    let row = |regime: eval::Regime| rows.iter().find(|r| r.regime == regime).unwrap();
    // From rest an entry plays its own IRF from rest, neighbours or not.
    let single = row(eval::Regime::Single);
    assert!((single.with_neighbours - single.own_alone).abs() < 1e-4, "single hits from rest: {} vs {}", single.with_neighbours, single.own_alone);
    let dense = row(eval::Regime::Dense);
    assert!(
        dense.with_neighbours < dense.own_alone,
        "dense bursts: {:.1}% with the neighbours, {:.1}% alone",
        100.0 * dense.with_neighbours,
        100.0 * dense.own_alone
    );
}

#[test]
fn the_table_of_run_time_methods_ranks_the_playbacks_by_what_each_carries_of_the_mismatch() {
    let (scene, bytes) = demo();
    let truth = truth();
    let evaluation = eval::score(truth, bytes).unwrap();
    let mut log = |line: &str| println!("{line}");
    let setup = scene.build(Path::new(".")).unwrap();
    let models = quaver_bake::studies::methods::train_models(scene, &setup, &scratch("demo.qvp"), bytes, &mut log).unwrap();
    assert!(models.is_some(), "the bake's checkpoints are beside the portrait");
    let methods = quaver_bake::studies::methods::methods_study(scene, &setup, truth, &evaluation, bytes, models.as_ref(), &mut log).unwrap();
    println!("{}", quaver_bake::studies::methods::markdown(&methods));
    let method = |start: &str| methods.iter().find(|m| m.label.starts_with(start)).unwrap_or_else(|| panic!("no method {start}"));
    let (faded, own, shipped) = (method("playback, mismatch faded"), method("playback, own IRFs"), method("playback as shipped"));
    // The shipped row is the evaluation itself, regime by regime.
    for (k, regime) in eval::Regime::ALL.into_iter().enumerate() {
        assert!((shipped.errors[k] - evaluation.regime_error(regime)).abs() < 1e-12, "{}", regime.name());
    }
    // From rest an entry plays its own IRF, neighbours or not. Its stored start and the
    // player's rest state are not bit-equal, and that residual, faded or carried, moves
    // the error by about 1e-4 of the motion (0.245% against 0.235% at r = 14).
    let single = [faded.errors[0], own.errors[0], shipped.errors[0]];
    assert!(own.errors[0] == shipped.errors[0] && (faded.errors[0] - shipped.errors[0]).abs() < 1e-3, "single hits from rest: faded, own, shipped {single:?}");
    // In bursts, carrying the mismatch by the dynamics beats fading it, and the
    // neighbours' IRFs add to that.
    let dense = 2;
    assert!(own.errors[dense] < faded.errors[dense], "dense: transported {:.1}% vs faded {:.1}%", 100.0 * own.errors[dense], 100.0 * faded.errors[dense]);
    assert!(shipped.errors[dense] < own.errors[dense]);
    // The bake's checkpoints are beside the portrait: the reduced FEM is scored too. Its
    // basis holds 99.99% of the motion's energy, so it follows a single hit closely.
    let reduced = method("FEM in the portrait's basis");
    assert!(reduced.errors.iter().all(|e| e.is_finite()) && reduced.errors[0] < 0.1, "{:?}", reduced.errors);
    // The same model with its forces and stiffness from a few cubature tets, trained on
    // the library's samples: in bursts it follows the simulation closer than playback.
    // Switched on only by a hit on a moving body, it leaves every single hit from rest to
    // playback, which plays it exactly as shipped.
    let cubature: Vec<_> = methods.iter().filter(|m| m.label.contains("cubature tets")).collect();
    let switched: Vec<_> = methods.iter().filter(|m| m.label.starts_with("playback, that model")).collect();
    // (At most 4 and 16 tets per reduced coordinate.)
    assert_eq!((cubature.len(), switched.len()), (2, 2));
    let (finest, finest_switched) = (cubature[1], switched[1]);
    assert!(finest.errors[dense] < shipped.errors[dense], "{}: {:?} against playback's {:?}", finest.label, finest.errors, shipped.errors);
    for m in &switched {
        assert!((m.errors[0] - shipped.errors[0]).abs() < 1e-9, "{}: single hits {:?} against playback's {:?}", m.label, m.errors, shipped.errors);
    }
    assert!(
        finest_switched.errors[dense] < shipped.errors[dense],
        "{}: {:?} against playback's {:?}",
        finest_switched.label,
        finest_switched.errors,
        shipped.errors
    );
    let late = method("full simulator one frame late");
    let yardstick: Vec<f64> = eval::Regime::ALL.iter().map(|&r| truth.scripts_of(r).iter().map(|&i| truth.yardstick[i]).sum::<f64>() / 4.0).collect();
    assert!(late.errors.iter().zip(&yardstick).all(|(a, b)| (a - b).abs() < 1e-12));
    let on_time = methods.iter().find(|m| m.label == "full simulator").expect("the simulator's row");
    assert_eq!(on_time.errors, [0.0; 3]);
}
