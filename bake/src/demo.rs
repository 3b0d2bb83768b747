//! `quaver demo`: the built-in scene baked, played back through the player, and given a
//! quick evaluation, all into one folder.

use std::path::Path;
use std::time::Instant;

use quaver::Portrait;

use crate::aligned::AlignedBytes;
use crate::bake::{bake, BakeOptions};
use crate::error::{Error, Result};
use crate::eval::{self, Script};
use crate::scene::Scene;

/// The demo scene file (bake/scenes/demo.toml), built in so the demo needs no files.
pub const SCENE: &str = include_str!("../scenes/demo.toml");

/// Bakes the demo scene into `out/demo.qvp` (writing `out/demo.toml` beside it), plays
/// ten seconds at 60 Hz, evaluates one held-out script per regime and stresses the
/// player; progress and results go to `log`.
pub fn run(out: &Path, log: &mut dyn FnMut(&str)) -> Result<()> {
    crate::error::create_dir_all(out)?;
    let scene_path = out.join("demo.toml");
    crate::error::write(&scene_path, SCENE)?;
    let scene = Scene::parse(SCENE, &scene_path)?;
    let portrait_path = out.join("demo.qvp");
    log(&format!("demo: baking {} (a soft plant swaying into a ball) ...", scene_path.display()));
    let report = bake(&scene, out, &portrait_path, BakeOptions::default())?;
    log(report.to_text().trim_end());
    let bytes = AlignedBytes::new(&crate::error::read(&portrait_path)?);
    let portrait = Portrait::open(&bytes).map_err(|s| Error::player(portrait_path.display().to_string(), s))?;
    // Ten seconds at 60 Hz, the next palette entry every 1.5 s.
    let script = Script::periodic(portrait.meta().excitation_count, 90, 600);
    let vertices = portrait.meta().vertex_count;
    let mut xyz = vec![0.0f32; 3 * vertices as usize];
    let mut peak: f32 = 0.0;
    let start = Instant::now();
    eval::play(portrait, &script, 1.0 / 60.0, |_, player| {
        player.positions(0, vertices, &mut xyz).map_err(|s| Error::player("positions", s))?;
        peak = xyz.iter().zip(portrait.rest_positions()).fold(peak, |m, (p, r)| m.max((p - r).abs()));
        Ok(())
    })?;
    let per_frame = start.elapsed().as_secs_f64() / script.frames as f64;
    log(&format!(
        "played {} frames at 60 Hz through the player: largest displacement {peak:.3} m, {:.2} us per frame (advance + {vertices} vertices)",
        script.frames,
        per_frame * 1e6
    ));
    log(&format!("portrait: {}", portrait_path.display()));
    log("quick evaluation (1 held-out script per regime; `quaver eval` runs more):");
    let truth = eval::prepare(&scene, &scene.build(out)?, portrait.meta().sample_dt_s as f64, 1)?;
    let evaluation = eval::score(&truth, &bytes)?;
    log(eval::write_all(&evaluation, &truth, &bytes, out)?.trim_end());
    if let Some(study) = eval::strengths::strength_study(&scene, &scene.build(out)?, &bytes, 1)? {
        log(&format!("hits between and beyond the baked strengths of push (1 script per regime):\n{}", study.markdown().trim_end()));
        crate::error::write(&out.join("strengths.md"), study.markdown())?;
        if let Some(curve) = eval::strengths::strength_curve(&scene, &scene.build(out)?, &bytes, 11)? {
            crate::error::write(&out.join("strength_curve.svg"), curve.svg())?;
        }
    }
    if let Some(study) = eval::mixes::mix_study(&scene, &scene.build(out)?, &bytes, 1)? {
        log(&format!("hits between two excitations of one force (excite_mix, 1 script per regime):\n{}", study.markdown().trim_end()));
        crate::error::write(&out.join("mixes.md"), study.markdown())?;
    }
    let triangles: Vec<[u32; 3]> = scene.build(out)?.triangles.iter().map(|t| t.map(|v| v as u32)).collect();
    if let Some(study) = eval::transfer::transfer_study(&scene, &truth, &triangles, &bytes, 10)? {
        log(&format!("ambient occlusion and bent normals against ray-cast truth (every 10th frame):\n{}", study.markdown().trim_end()));
        crate::error::write(&out.join("transfer.md"), study.markdown())?;
        crate::error::write(&out.join("transfer.svg"), &study.svg)?;
        if let Some(dense) = eval::first_dense(&truth) {
            crate::error::write(&out.join("transfer.gif"), eval::transfer::transfer_gif(&scene, &truth, &triangles, &bytes, dense)?)?;
        }
    }
    log(&eval::stress::stress(&bytes, 1_000_000, scene.sampling.seed)?.line());
    // The same portrait for any engine or viewer that imports glTF.
    crate::export::run(&portrait_path, &out.join("demo.glb"), None, None, log)?;
    log(&format!(
        "wrote {}/report.md, results.csv, strengths.md, mixes.md, transfer.md, error_over_time.svg, strength_curve.svg, transfer.svg, preview.svg, preview.gif, transfer.gif, demo.glb",
        out.display()
    ));
    Ok(())
}
