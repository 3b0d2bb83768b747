//! Coverage by construction: a soft beam baked with almost no sampling (2 walks of 2
//! hits, three excitations, one switching on a wind) still plays every excitation fired
//! on the body at rest, under no force and under the wind, as the simulation does.

use std::path::Path;

use glam::DVec3;
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::{bake, BakeOptions};
use quaver_bake::scene::Scene;
use quaver_bake::sim::Simulator;

const SCENE: &str = include_str!("scenes/soft_beam.toml");

/// Relative mass-weighted RMS error of 40 frames of playback of excitation `e` fired on
/// the body at rest under force `k`, against the simulation of the same.
fn hit_from_rest(bytes: &[u8], scene: &Scene, e: usize, k: usize) -> f64 {
    let setup = scene.build(Path::new(".")).unwrap();
    let mut sim = setup.simulator.clone();
    sim.set_force(k).unwrap();
    sim.solve_static().unwrap();
    let impulse = scene.excitations[e].impulse(sim.rest_positions(), sim.masses());
    sim.apply_impulse(&impulse).unwrap();
    sim.set_force(setup.excitation_force[e]).unwrap();

    let portrait = Portrait::open(bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).unwrap();
    // Bring the player to rest under force k: fire an excitation that switches it on
    // and wait.
    if let Some(switch) = (0..scene.excitations.len()).find(|&x| setup.excitation_force[x] == k && k != 0) {
        player.excite(switch as u32).unwrap();
        let mut waited = 0;
        while !player.is_at_rest() {
            player.advance(0.1).unwrap();
            waited += 1;
            assert!(waited < 10_000, "the player never came to rest under force {k}");
        }
        // At rest the last mismatch still fades at rate λ: let it go.
        player.advance(60.0).unwrap();
    }
    assert!(player.is_at_rest() && player.state().force() == k as u32);
    player.excite(e as u32).unwrap();

    let n = portrait.meta().vertex_count as usize;
    let mut xyz = vec![0.0f32; 3 * n];
    let (mut err2, mut disp2) = (0.0f64, 0.0f64);
    let rest: Vec<DVec3> = {
        let mut s = setup.simulator.clone();
        s.set_force(k).unwrap();
        s.solve_static().unwrap();
        s.positions().to_vec()
    };
    for _ in 0..40 {
        sim.step().unwrap();
        player.advance(portrait.meta().sample_dt_s).unwrap();
        player.positions(0, n as u32, &mut xyz).unwrap();
        for (v, (x, r)) in sim.positions().iter().zip(&rest).enumerate() {
            let m = sim.masses()[v];
            err2 += m * (DVec3::new(xyz[3 * v] as f64, xyz[3 * v + 1] as f64, xyz[3 * v + 2] as f64) - *x).length_squared();
            disp2 += m * (*x - *r).length_squared();
        }
    }
    (err2 / disp2).sqrt()
}

#[test]
fn every_excitation_from_every_rest_state_plays_back_as_simulated() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("from_rest");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("soft.qvp");
    let scene = Scene::parse(SCENE, Path::new("soft_beam.toml")).unwrap();
    let report = bake(&scene, Path::new("."), &out, BakeOptions { shard: None, quiet: true }).unwrap();
    println!("{}", report.to_text());
    // Three excitations from rest under no force and under the wind.
    assert_eq!(report.from_rest.len(), 6, "{:?}", report.from_rest);
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    for k in [0, 1] {
        for e in 0..3 {
            let relative = hit_from_rest(&bytes, &scene, e, k);
            println!("{} from rest under force {k}: relative error {:.2}%", scene.excitations[e].name, 100.0 * relative);
            // The basis misses ≤ 1e-6 of the energy (0.1% RMS) and the samples are f32:
            // what is left is the player's blend of a start that matches to rounding.
            assert!(relative < 0.02, "{} from rest under force {k}: {relative}", scene.excitations[e].name);
        }
    }

    // Without the hits from rest this sampling never even fires every excitation: the
    // bake refuses, naming the one it missed.
    let bare = SCENE.replace("tuning_scripts = 0", "tuning_scripts = 0\nfrom_rest = false");
    let scene = Scene::parse(&bare, Path::new("soft_beam.toml")).unwrap();
    let refused = bake(&scene, Path::new("."), &dir.join("bare.qvp"), BakeOptions { shard: None, quiet: true }).err().map(|e| e.to_string());
    assert!(refused.as_deref().is_some_and(|e| e.contains("(side) has no IRF")), "{refused:?}");
}
