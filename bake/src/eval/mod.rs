//! `quaver eval`: held-out interaction scripts run through the full simulator and
//! through the player, with the error measures of docs/ARCHITECTURE.md (relative
//! mass-weighted RMS error per regime, the one-frame-late yardstick, pops) next to the
//! run time of both.
//!
//! `script` makes the scripts, `truth` simulates them, `playback` is the one loop that
//! plays a script through the player, `score` compares, `report` writes tables and
//! plots, `preview` pictures, `split` where the error comes from; `stress`, `normals`,
//! `lookup`, `strengths`, `mixes` and `transfer` are studies of one portrait. What makes
//! portraits again (sweeps, budgets) sits above the pipeline in `crate::studies`.

pub mod lookup;
pub mod mixes;
pub mod neighbours;
pub mod normals;
pub mod playback;
pub mod preview;
pub mod report;
pub mod score;
pub mod script;
pub mod split;
pub mod strengths;
pub mod stress;
pub mod transfer;
pub mod truth;

use std::path::Path;

use quaver::Portrait;

pub use playback::{play, played_frames, Played};
pub use score::{score, score_with, Evaluation, ScriptResult, Timings};
pub use script::{scripts, strength_scripts, Hit, Regime, Script, StrengthDraw};
pub use truth::{hit_impulse, prepare, prepare_scripts, Simulate, Truth};

use crate::error::{Error, Result};
use crate::scene::Scene;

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
