//! The Blender add-on (bindings/blender) under `blender -b`: installed from its zip, it
//! authors a scene on a mesh Blender makes (a vertex group clamps it, empties' arrows
//! strike it), bakes it with the quaver command, and its preview, driven frame by frame
//! by the real player through the C library with hits placed as timeline markers, is
//! the player's positions at every frame to 1e-5 of the bounding-box diagonal; bad inputs
//! get a message naming them. Skips without Blender; fails then under
//! QUAVER_REQUIRE_TOOLS. `QUAVER_BLENDER_RENDER=PATH.png` also renders a frame of the hit.

use std::path::{Path, PathBuf};
use std::process::Command;

use quaver::Portrait;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::hits::{self, Call};
use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

#[test]
fn the_blender_add_on_authors_bakes_and_plays_the_players_positions() {
    let found = Command::new("blender").arg("--version").output().is_ok_and(|o| o.status.success());
    if !found {
        assert!(std::env::var_os("QUAVER_REQUIRE_TOOLS").is_none(), "Blender is missing (.ci/run installs it)");
        eprintln!("skipped: no Blender (apt-get install blender)");
        return;
    }
    let work = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("blender_addon");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    // The shared library the add-on loads, as the release archive has it.
    let shipped = root().join("target/shipped");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let built = Command::new(cargo)
        .args(["build", "--release", "-p", "quaver", "--target-dir"])
        .arg(&shipped)
        .current_dir(root())
        .env_remove("RUSTFLAGS")
        .status()
        .unwrap();
    assert!(built.success());
    let library = shipped.join("release/libquaver.so");
    // The add-on as a user installs it: a zip of its folder.
    let zip = work.join("quaver_blender.zip");
    let zipped = Command::new("python3")
        .args(["-c", "import shutil, sys; shutil.make_archive(sys.argv[1], 'zip', sys.argv[2], 'quaver_blender')"])
        .arg(work.join("quaver_blender"))
        .arg(root().join("bindings/blender"))
        .status()
        .unwrap();
    assert!(zipped.success() && zip.is_file());
    let out = work.join("result.json");
    let mut blender = Command::new("blender");
    blender.args(["-b", "--factory-startup", "--python"]).arg(root().join("bindings/blender/tests/test_addon.py")).arg("--");
    blender.arg(&zip).arg(&work).arg(env!("CARGO_BIN_EXE_quaver")).arg(&library).arg(&out);
    if let Some(render) = std::env::var_os("QUAVER_BLENDER_RENDER") {
        blender.arg(render);
    }
    let run = blender.output().unwrap();
    let log = format!("{}\n{}", String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success() && out.is_file(), "blender:\n{log}");
    let result: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();

    // The same hits through the Rust player, at the same frame times.
    let portrait_path = PathBuf::from(result["portrait"].as_str().unwrap());
    let bytes = AlignedBytes::new(&std::fs::read(&portrait_path).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    let names = hits::names(&p);
    let index = |n: &str| names.iter().position(|x| x == n).unwrap() as u32;
    let (fps, start) = (result["fps"].as_f64().unwrap(), result["frame_start"].as_i64().unwrap());
    let mut calls = Vec::new();
    for marker in result["markers"].as_array().unwrap() {
        let (frame, name) = (marker[0].as_i64().unwrap(), marker[1].as_str().unwrap());
        let mut parts = name.split_whitespace();
        let head = parts.next().unwrap();
        let number: Option<f32> = parts.next().map(|x| x.parse().unwrap());
        let call = match head.split_once('+') {
            Some((a, b)) => Call::Mix { a: index(a), b: index(b), weight: number.unwrap_or(0.5) },
            None => match number {
                Some(strength) => Call::Scaled { excitation: index(head), strength },
                None => Call::Plain { excitation: index(head) },
            },
        };
        calls.push(((frame - start) as f64 / fps, call));
    }
    calls.sort_by(|a, b| a.0.total_cmp(&b.0));
    let frames = result["frames"].as_array().unwrap();
    let played = hits::play(&p, &calls, fps, frames.len()).unwrap();
    let v = p.meta().vertex_count;
    let rest = p.rest_positions();
    let (lo, hi) = rest
        .chunks_exact(3)
        .fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), c| (std::array::from_fn(|a| lo[a].min(c[a] as f64)), std::array::from_fn(|a| hi[a].max(c[a] as f64))));
    let diagonal = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    let (mut worst, mut moved) = (0.0f64, 0.0f64);
    for (k, (theirs, q)) in frames.iter().zip(&played.q).enumerate() {
        let mut xyz = vec![0.0f32; 3 * v as usize];
        quaver::reconstruct(&p, q, 0, v, &mut xyz).unwrap();
        let theirs: Vec<f64> = theirs.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert_eq!(theirs.len(), xyz.len(), "frame {k}: Blender's preview has another vertex count");
        for (a, b) in theirs.iter().zip(&xyz) {
            worst = worst.max((a - *b as f64).abs());
        }
        moved = moved.max(xyz.iter().zip(rest).map(|(a, b)| (a - b).abs() as f64).fold(0.0, f64::max));
    }
    println!(
        "Blender's preview against the player over {} frames: largest difference {:.2e} of the diagonal (the body moved up to {:.3} m)",
        frames.len(),
        worst / diagonal,
        moved
    );
    assert!(moved > 0.01 * diagonal, "the hits moved nothing");
    assert!(worst <= 1e-5 * diagonal, "Blender's preview differs from the player by {:.2e} of the diagonal", worst / diagonal);

    let errors = &result["errors"];
    let message = |key: &str| errors[key].to_string();
    assert!(message("missing group").contains("no group") && message("missing group").contains("\\\"clamp\\\""), "{}", message("missing group"));
    assert!(message("zero arrow").contains("zero arrow push") && message("zero arrow").contains("zero length"), "{}", message("zero arrow"));
    assert!(message("refused bake").contains("CANCELLED") && message("refused bake").contains("lattice cells"), "{}", message("refused bake"));
}
