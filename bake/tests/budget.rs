//! `quaver budget` on the tiny beam: the point at the bake's own walk count is the
//! portrait a plain bake of that many walks writes, byte for byte, and smaller budgets
//! simulate and store less.

use std::path::Path;

use quaver_bake::bake::{bake, variants, BakeOptions, Variant};
use quaver_bake::scene::Scene;
use quaver_bake::studies::budget;

const SCENE: &str = include_str!("scenes/tiny_beam.toml");

#[test]
fn every_budget_is_the_bake_of_that_many_walks() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("budget");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    assert_eq!(scene.sampling.walks, 2);
    let points = budget::run(&scene, Path::new("."), &dir, &[1, 2], 1, None, &mut |line| println!("{line}")).unwrap();
    assert_eq!(points.iter().map(|p| p.walks).collect::<Vec<_>>(), [1, 2]);
    let (one, two) = (&points[0], &points[1]);
    assert!(one.steps < two.steps && one.irfs < two.irfs && one.portrait_bytes < two.portrait_bytes, "{points:?}");
    assert!(points.iter().all(|p| p.errors.iter().all(|e| e.is_finite() && *e >= 0.0) && p.bake_seconds > 0.0), "{points:?}");

    // A plain bake of the scene (2 walks, no tuning scripts) writes the same bytes as the
    // 2-walk budget built from its own walks.
    let plain = dir.join("plain.qvp");
    bake(&scene, Path::new("."), &plain, BakeOptions { shard: None, quiet: true }).unwrap();
    let setup = scene.build(Path::new(".")).unwrap();
    let own = Variant { label: "walks=2".into(), r: None, walks: 2, encoding: scene.output.encoding(), lambda_scale: 1.0, as_baked: true };
    let sweep = variants(&scene, setup, &plain, &[own]).unwrap();
    let rebuilt = sweep.portraits.into_iter().next().unwrap().1.unwrap();
    assert!(rebuilt == std::fs::read(&plain).unwrap(), "the 2-walk variant differs from the bake");
    // The table's lookup parameters are the ones that portrait plays with.
    let bytes = quaver_bake::aligned::AlignedBytes::new(&rebuilt);
    let meta = *quaver::Portrait::open(&bytes).unwrap().meta();
    assert_eq!((two.tau_c_s, two.lambda_per_s), (meta.tau_c_s as f64, meta.lambda_per_s as f64));
    assert!(budget::markdown(&points).contains(&format!("| {:.1} ms, {:.1}/s |", 1e3 * two.tau_c_s, two.lambda_per_s)));

    // A budget given that bake takes its three runs (two walks, the hit from rest) and
    // simulates none: every point scores as before.
    let elsewhere = dir.join("elsewhere");
    let mut lines = Vec::new();
    let again = budget::run(&scene, Path::new("."), &elsewhere, &[1, 2], 1, Some(&plain), &mut |line| lines.push(line.to_string())).unwrap();
    assert!(lines.iter().any(|l| l.starts_with("budget: took 3 finished runs")), "{lines:?}");
    assert!(lines.iter().any(|l| l.contains("every walk was resumed")), "the budget simulated runs the bake had: {lines:?}");
    let errors = |p: &[budget::BudgetPoint]| p.iter().map(|p| (p.walks, p.steps, p.errors)).collect::<Vec<_>>();
    assert_eq!(errors(&again), errors(&points));
}
