//! `quaver eval`, `quaver budget` and the sweep: the studies that need the pipeline as
//! well as the evaluation. `run` evaluates one portrait with every study of
//! `crate::eval`; `sweep` makes portraits again from a bake's checkpoints with one knob
//! turned and scores them next to the `baselines` (other run-time models); `budget`
//! bakes the scene at growing budgets; `against` scores a second portrait on the same
//! scripts. The pipeline (`crate::bake`) never imports this.

pub mod against;
pub mod baselines;
pub mod budget;
pub mod methods;
pub mod sweep;

use std::path::Path;

use quaver::Portrait;

pub use sweep::SweepPoint;

use crate::aligned::AlignedBytes;
use crate::error::{Error, Result};
use crate::eval::{first_dense, lookup, mixes, neighbours, normals, prepare, score, script, split, strengths, stress, transfer, write_all};
use crate::scene::Scene;

/// What `run` does besides the basic evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Options<'a> {
    /// Scripts per regime.
    pub scripts: usize,
    /// Also sweep r, library size, quantisation and λ (needs the bake's checkpoints).
    pub sweep: bool,
    /// Random advances of the player stress (0: none).
    pub stress: u64,
    /// A second portrait of the scene (a preview bake, say) scored on the same scripts.
    pub against: Option<&'a Path>,
}

/// `quaver eval`: the evaluation of the portrait at `portrait_path` against `scene`,
/// written into `out` (report.md, results.csv, error_over_time.svg, preview.svg,
/// preview.gif, with `sweep` sweep.md, sweep.csv, error_vs_runtime.svg, with `against`
/// against.md). Progress and results go to `log`, a line at a time.
pub fn run(scene: &Scene, base_dir: &Path, portrait_path: &Path, out: &Path, options: Options<'_>, log: &mut dyn FnMut(&str)) -> Result<()> {
    let bytes = crate::error::read(portrait_path)?;
    let bytes = AlignedBytes::new(&bytes);
    let portrait = Portrait::open(&bytes).map_err(|s| Error::player(portrait_path.display().to_string(), s))?;
    let against = match options.against {
        Some(path) => {
            let other = AlignedBytes::new(&crate::error::read(path)?);
            against::check(&path.display().to_string(), &other, portrait.meta().sample_dt_s as f64)?;
            Some((path, other))
        }
        None => None,
    };
    crate::error::create_dir_all(out)?;
    log(&format!("simulating {} held-out scripts per regime (and each one frame late) ...", options.scripts));
    let truth = prepare(scene, &scene.build(base_dir)?, portrait.meta().sample_dt_s as f64, options.scripts)?;
    let mut evaluation = score(&truth, &bytes)?;
    // How each way of shading holds up: ring frames, triangle normals, a linear basis.
    evaluation.normals = normals::normals_study(&truth, &bytes)?;
    log(&write_all(&evaluation, &truth, &bytes, out)?);
    if let Some((other, other_bytes)) = &against {
        let other = *other;
        let rows = against::compare(&truth, &evaluation, other_bytes)?;
        // The file names, or the paths as given where the names are the same.
        let mut names = [portrait_path, other].map(|p| p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned()));
        if names[0] == names[1] {
            names = [portrait_path, other].map(|p| p.display().to_string());
        }
        let table = against::markdown(&rows, [&names[0], &names[1]]);
        log(&format!("\nthe same scripts through {} (--against), mean relative error:\n{table}", other.display()));
        crate::error::write(&out.join("against.md"), table)?;
    }
    let table = split::markdown(&split::split(&truth, &bytes)?);
    log(&format!("\nwhere the error comes from (the basis, then what the player was doing):\n{table}"));
    crate::error::write(&out.join("split.md"), table)?;
    let setup = scene.build(base_dir)?;
    let models = methods::train_models(scene, &setup, portrait_path, &bytes, log)?;
    let study = methods::methods_study(scene, &setup, &truth, &evaluation, &bytes, models.as_ref(), log)?;
    let table = methods::markdown(&study);
    log(&format!("\nthe error each run-time method buys per µs, same scripts (mean relative error per regime):\n{table}"));
    crate::error::write(&out.join("methods.md"), table)?;
    crate::error::write(&out.join("methods.svg"), methods::svg(&study))?;
    if let Some(rows) = neighbours::neighbours_study(scene, &truth, &evaluation, &bytes)? {
        let table = neighbours::markdown(&rows);
        log(&format!("\npalette hits with the IRFs of the entries baked beside them, and from their own alone, same scripts:\n{table}"));
        crate::error::write(&out.join("neighbours.md"), table)?;
    }
    if let Some(rows) = lookup::lookup_study(&truth.scripts, truth.frame_dt_s, &bytes)? {
        let table = lookup::markdown(&rows);
        log(&format!("\nlookup index (LKIX), same scripts, with and without it:\n{table}"));
        crate::error::write(&out.join("lookup.md"), table)?;
    }
    if let Some(study) = strengths::strength_study(scene, &scene.build(base_dir)?, &bytes, options.scripts)? {
        let table = study.markdown();
        log(&format!("\nhits between and beyond the baked strengths (excite_scaled), simulated at their strengths:\n{table}"));
        crate::error::write(&out.join("strengths.md"), table)?;
        if let Some(models) = &models {
            let (truth, blend, nearest) = &study.inside;
            let playbacks = [("playback, blend (excite_scaled)", blend), ("playback, nearest strength", nearest)];
            let table = methods::markdown(&methods::between_study(scene, &setup, truth, &playbacks, &bytes, models, log)?);
            log(&format!("\nthe same strengths inside the range through the reduced models:\n{table}"));
            crate::error::write(&out.join("methods_strengths.md"), table)?;
        }
        if let Some(curve) = strengths::strength_curve(scene, &scene.build(base_dir)?, &bytes, 15)? {
            log(&format!("\none hit from rest across the range of {}:\n{}", curve.excitation, curve.markdown()));
            crate::error::write(&out.join("strength_curve.svg"), curve.svg())?;
        }
    }
    if let Some(study) = mixes::mix_study(scene, &scene.build(base_dir)?, &bytes, options.scripts)? {
        let table = study.markdown();
        log(&format!("\nhits between two excitations (excite_mix), simulated with the mixed impulse:\n{table}"));
        crate::error::write(&out.join("mixes.md"), table)?;
        if let Some(models) = &models {
            let (truth, blend, nearest) = &study.played;
            let playbacks = [("playback, blend (excite_mix)", blend), ("playback, nearest baked weight", nearest)];
            let table = methods::markdown(&methods::between_study(scene, &setup, truth, &playbacks, &bytes, models, log)?);
            log(&format!("\nthe same mixes through the reduced models:\n{table}"));
            crate::error::write(&out.join("methods_mixes.md"), table)?;
        }
    }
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
        "wrote {} (report.md, results.csv, split.md, methods.md, methods.svg, error_over_time.svg, preview.svg, preview.gif{}{}{}{}{}{})",
        out.display(),
        if scene.has_neighbours() { ", neighbours.md" } else { "" },
        match (scene.has_strength_families(), models.is_some()) {
            (true, true) => ", strengths.md, strength_curve.svg, methods_strengths.md",
            (true, false) => ", strengths.md, strength_curve.svg",
            _ => "",
        },
        match (script::mixable_pairs(scene).is_empty(), models.is_some()) {
            (false, true) => ", mixes.md, methods_mixes.md",
            (false, false) => ", mixes.md",
            _ => "",
        },
        if portrait.transfer().is_some() { ", transfer.md, transfer.svg, transfer.gif" } else { "" },
        if options.sweep { ", sweep.md, sweep.csv, error_vs_runtime.svg" } else { "" },
        if options.against.is_some() { ", against.md" } else { "" }
    ));
    Ok(())
}
