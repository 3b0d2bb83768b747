//! The pipeline drives a `Simulator`, not the FEM: an exactly integrated linear chain
//! (`sim::chain`) is sampled, reduced, tabulated and packed by the same code as the FEM,
//! and the portrait plays back the chain's own motion, scored by the same eval.

use std::path::{Path, PathBuf};
use std::time::Instant;

use quaver::Portrait;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::{bake_setup, BakeOptions};
use quaver_bake::eval::{self, Regime};
use quaver_bake::scene::{Scene, Setup};
use quaver_bake::sim::chain::ModalChain;

const SCENE: &str = include_str!("scenes/chain.toml");

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("simulator_trait");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_dir_all(path.with_extension("qvp.bake"));
    path
}

fn chain_setup(scene: &Scene) -> Setup<ModalChain> {
    let chain = ModalChain::new(9, 0.1, 0.1, 1.5, 0.05, scene.simulation.dt_s, Vec::new());
    Setup {
        simulator: chain,
        embedding: None,
        excitation_force: (0..scene.excitations.len()).map(|e| scene.force_index(e)).collect(),
        triangles: Vec::new(),
        asset: None,
    }
}

#[test]
fn a_chain_simulator_bakes_through_the_same_pipeline_and_plays_back_its_motion() {
    let scene = Scene::parse(SCENE, Path::new("chain.toml")).unwrap();
    let out = scratch("chain.qvp");
    let report = bake_setup(&scene, chain_setup(&scene), &out, BakeOptions { shard: None, quiet: true }, Instant::now()).unwrap();
    println!("{}", report.to_text());
    assert_eq!(report.render_vertices, 9);
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let portrait = Portrait::open(&bytes).expect("the chain's portrait opens");
    assert_eq!(portrait.meta().excitation_count, 2);
    let truth = eval::prepare(&scene, &chain_setup(&scene), portrait.meta().sample_dt_s as f64, 2).unwrap();
    let evaluation = eval::score(&truth, &bytes).unwrap();
    println!("{}", evaluation.markdown());
    // Hits from rest replay a sampled IRF of a linear system: only the basis (it misses
    // 1e-6 of the energy, about 0.1 % in RMS), f32 and the continuation hand-overs stand
    // between playback and the truth.
    let single = evaluation.regime_error(Regime::Single);
    assert!(single < 0.01, "single hits from rest: {:.2}% relative error", 100.0 * single);
    for r in &evaluation.results {
        assert!(r.relative_error.is_finite() && r.pop_ratio < 2.0, "script {} ({:?}): {r:?}", r.index, r.regime);
    }
}

/// Dense hits on a linear system: a hit that lands between stored starts plays the
/// nearest IRF plus the difference, and the difference moves by the system's own
/// dynamics. With that transport (`LTRN`) playback is superposition, exact up to the
/// basis; fading the difference instead (the player without `LTRN`) is off by the
/// difference's whole motion.
#[test]
fn on_a_linear_system_transported_mismatches_make_dense_hits_as_good_as_single_ones() {
    let scene = Scene::parse(SCENE, Path::new("chain.toml")).unwrap();
    let mut errors = Vec::new();
    for transport in [true, false] {
        let text = format!("{SCENE}\n[output]\ntransport = {transport}\n");
        let scene_t = Scene::parse(&text, Path::new("chain.toml")).unwrap();
        let out = scratch(&format!("chain-transport-{transport}.qvp"));
        bake_setup(&scene_t, chain_setup(&scene_t), &out, BakeOptions { shard: None, quiet: true }, Instant::now()).unwrap();
        let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
        let portrait = Portrait::open(&bytes).unwrap();
        assert_eq!(portrait.section(quaver::sections::transport::TAG).is_some(), transport);
        let truth = eval::prepare(&scene, &chain_setup(&scene), portrait.meta().sample_dt_s as f64, 3).unwrap();
        let evaluation = eval::score(&truth, &bytes).unwrap();
        println!("transport {transport}:\n{}", evaluation.markdown());
        errors.push((evaluation.regime_error(Regime::Sparse), evaluation.regime_error(Regime::Dense)));
    }
    let ((sparse, dense), (_, dense_faded)) = (errors[0], errors[1]);
    // The basis misses about 0.1 % in RMS; f32 samples and the lookup's λ fade (it
    // still fades the transported difference) add a little.
    assert!(sparse < 0.02 && dense < 0.02, "with transport: sparse {:.2}%, dense {:.2}%", 100.0 * sparse, 100.0 * dense);
    assert!(dense_faded > 5.0 * dense, "fading instead: dense {:.2}% (transported {:.2}%)", 100.0 * dense_faded, 100.0 * dense);
}
