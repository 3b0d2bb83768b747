//! `quaver eval`: held-out interaction scripts run through the full simulator and
//! through the player, with the error measures of docs/ARCHITECTURE.md (relative
//! mass-weighted RMS error per regime, the one-frame-late yardstick, pops) next to the
//! run time of both.
//!
//! `script` makes the scripts, `truth` simulates them, `playback` is the one loop that
//! plays a script through the player, `score` compares, `report` writes tables and
//! plots, `preview` pictures, `sweep` variants and `baselines` other run-time models,
//! `split` where the error comes from, `stress`, `normals`, `lookup` and `strengths`
//! studies.

pub mod baselines;
pub mod budget;
pub mod lookup;
pub mod mixes;
pub mod normals;
pub mod playback;
pub mod preview;
pub mod report;
pub mod score;
pub mod script;
pub mod split;
pub mod strengths;
pub mod stress;
pub mod sweep;
pub mod transfer;
pub mod truth;

use std::path::Path;

use quaver::Portrait;

pub use playback::{play, played_frames, Played};
pub use score::{score, score_with, Evaluation, ScriptResult, Timings};
pub use script::{scripts, strength_scripts, Regime, Script, StrengthDraw};
pub use sweep::SweepPoint;
pub use truth::{prepare, prepare_scripts, Simulate, Truth};

use crate::aligned::AlignedBytes;
use crate::error::{Error, Result};
use crate::scene::Scene;

/// What `run` does besides the basic evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Scripts per regime.
    pub scripts: usize,
    /// Also sweep r, library size, quantisation and λ (needs the bake's checkpoints).
    pub sweep: bool,
    /// Random advances of the player stress (0: none).
    pub stress: u64,
}

/// The first dense script: the hardest regime, shown and studied.
pub fn first_dense(truth: &Truth) -> Option<usize> {
    truth.scripts.iter().position(|s| s.regime == Regime::Dense)
}

/// `prepare` (FEM) at the portrait's sample step, then `score`.
pub fn evaluate(scene: &Scene, base_dir: &Path, portrait_bytes: &[u8], per_regime: usize) -> Result<Evaluation> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let truth = prepare(scene, &scene.build(base_dir)?, portrait.meta().sample_dt_s as f64, per_regime)?;
    score(&truth, portrait_bytes)
}

/// Writes the report files of `evaluation` and the previews of the first dense script
/// into `out`; returns the report's Markdown.
pub fn write_all(evaluation: &Evaluation, truth: &Truth, portrait_bytes: &[u8], out: &Path) -> Result<String> {
    evaluation.write(out)?;
    if let Some(dense) = first_dense(truth) {
        let write = |name: &str, data: &[u8]| crate::error::write(&out.join(name), data);
        write("preview.svg", preview::preview_svg(truth, portrait_bytes, dense, 8)?.as_bytes())?;
        write("preview.gif", &preview::preview_gif(truth, portrait_bytes, dense)?)?;
    }
    Ok(evaluation.markdown())
}

/// `quaver eval`: the evaluation of the portrait at `portrait_path` against `scene`,
/// written into `out` (report.md, results.csv, error_over_time.svg, preview.svg,
/// preview.gif, and with `sweep` sweep.md, sweep.csv, error_vs_runtime.svg). Progress
/// and results go to `log`, a line at a time.
pub fn run(scene: &Scene, base_dir: &Path, portrait_path: &Path, out: &Path, options: Options, log: &mut dyn FnMut(&str)) -> Result<()> {
    let bytes = crate::error::read(portrait_path)?;
    let bytes = AlignedBytes::new(&bytes);
    let portrait = Portrait::open(&bytes).map_err(|s| Error::player(portrait_path.display().to_string(), s))?;
    crate::error::create_dir_all(out)?;
    log(&format!("simulating {} held-out scripts per regime (and each one frame late) ...", options.scripts));
    let truth = prepare(scene, &scene.build(base_dir)?, portrait.meta().sample_dt_s as f64, options.scripts)?;
    let mut evaluation = score(&truth, &bytes)?;
    // How each way of shading holds up: ring frames, triangle normals, a linear basis.
    evaluation.normals = normals::normals_study(&truth, &bytes)?;
    log(&write_all(&evaluation, &truth, &bytes, out)?);
    let table = split::markdown(&split::split(&truth, &bytes)?);
    log(&format!("\nwhere the error comes from (the basis, then what the player was doing):\n{table}"));
    crate::error::write(&out.join("split.md"), table)?;
    if let Some(rows) = lookup::lookup_study(&truth.scripts, truth.frame_dt_s, &bytes)? {
        let table = lookup::markdown(&rows);
        log(&format!("\nlookup index (LKIX), same scripts, with and without it:\n{table}"));
        crate::error::write(&out.join("lookup.md"), table)?;
    }
    if let Some(study) = strengths::strength_study(scene, &scene.build(base_dir)?, &bytes, options.scripts)? {
        let table = study.markdown();
        log(&format!("\nhits between and beyond the baked strengths (excite_scaled), simulated at their strengths:\n{table}"));
        crate::error::write(&out.join("strengths.md"), table)?;
        if let Some(curve) = strengths::strength_curve(scene, &scene.build(base_dir)?, &bytes, 15)? {
            log(&format!("\none hit from rest across the range of {}:\n{}", curve.excitation, curve.markdown()));
            crate::error::write(&out.join("strength_curve.svg"), curve.svg())?;
        }
    }
    if let Some(study) = mixes::mix_study(scene, &scene.build(base_dir)?, &bytes, options.scripts)? {
        let table = study.markdown();
        log(&format!("\nhits between two excitations (excite_mix), simulated with the mixed impulse:\n{table}"));
        crate::error::write(&out.join("mixes.md"), table)?;
    }
    let setup = scene.build(base_dir)?;
    let triangles: Vec<[u32; 3]> = setup.triangles.iter().map(|t| t.map(|v| v as u32)).collect();
    if let Some(study) = transfer::transfer_study(scene, &truth, &triangles, &bytes, 5)? {
        let table = study.markdown();
        log(&format!("\nambient occlusion and bent normals against ray-cast truth (every 5th frame):\n{table}"));
        crate::error::write(&out.join("transfer.md"), table)?;
        crate::error::write(&out.join("transfer.svg"), &study.svg)?;
        if let Some(dense) = first_dense(&truth) {
            crate::error::write(&out.join("transfer.gif"), transfer::transfer_gif(scene, &truth, &triangles, &bytes, dense)?)?;
        }
    }
    if options.sweep {
        let points = sweep::run(&truth, scene, base_dir, portrait_path, portrait.reduced_dim(), log)?;
        log(&sweep::sweep_markdown(&points, truth.simulator_ms_per_frame));
        sweep::write(&points, truth.simulator_ms_per_frame, out)?;
    }
    if options.stress > 0 {
        let s = stress::stress(&bytes, options.stress, scene.sampling.seed)?;
        log(&s.line());
        if !s.all_finite {
            return Err(Error::Mismatch("player stress produced a non-finite state".into()));
        }
    }
    log(&format!(
        "wrote {} (report.md, results.csv, split.md, error_over_time.svg, preview.svg, preview.gif{}{}{}{})",
        out.display(),
        if scene.has_strength_families() { ", strengths.md, strength_curve.svg" } else { "" },
        if script::mixable_pairs(scene).is_empty() { "" } else { ", mixes.md" },
        if portrait.transfer().is_some() { ", transfer.md, transfer.svg, transfer.gif" } else { "" },
        if options.sweep { ", sweep.md, sweep.csv, error_vs_runtime.svg" } else { "" }
    ));
    Ok(())
}
