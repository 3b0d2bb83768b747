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
    Setup { simulator: chain, embedding: None, excitation_force: (0..scene.excitations.len()).map(|e| scene.force_index(e)).collect(), triangles: Vec::new() }
}

#[test]
fn a_chain_simulator_bakes_through_the_same_pipeline_and_plays_back_its_motion() {
    let scene = Scene::parse(SCENE, Path::new("chain.toml")).unwrap();
    let out = scratch("chain.qvp");
    let report = bake_setup(&scene, SCENE, chain_setup(&scene), &out, BakeOptions { shard: None, quiet: true }, Instant::now()).unwrap();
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
