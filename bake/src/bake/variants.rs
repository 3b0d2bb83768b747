//! Portraits made again from a finished bake's checkpoints with one knob turned (r,
//! library size, quantisation, λ), for `quaver eval --sweep` and `quaver budget`.

use std::path::Path;

use quaver::Encoding;

use super::{missing, reduce, runs, stage, tabulate::tabulate, BakeReport};
use crate::error::{Error, Result};
use crate::pack;
use crate::reduce::Basis;
use crate::sample::Checkpoints;
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// One point of a sweep: a portrait made from the same sampled walks with one knob turned.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub label: String,
    /// Modes kept (≤ the baked r); `None` keeps the baked r.
    pub r: Option<usize>,
    /// Walks whose IRFs go into the library (the first `walks` of the bake).
    pub walks: usize,
    pub encoding: Encoding,
    /// Multiplies the baked λ.
    pub lambda_scale: f32,
    /// Made as a bake of only `walks` walks would make it: the basis reduced from its own
    /// walks and τ_c, λ tuned on its own library. Otherwise every variant shares the
    /// basis of all the bake's walks and keeps the rules of thumb.
    pub as_baked: bool,
}

/// The sweeps of `quaver eval --sweep`: r, library size, quantisation, λ.
pub fn standard_variants(scene: &Scene, baked_r: usize) -> Vec<Variant> {
    let base = Variant { label: String::new(), r: None, walks: scene.sampling.walks, encoding: Encoding::F32, lambda_scale: 1.0, as_baked: false };
    let mut out = Vec::new();
    let mut rs: Vec<usize> = [1, 2, 3, 5].into_iter().filter(|&r| r < baked_r).collect();
    rs.push(baked_r);
    for r in rs {
        out.push(Variant { label: format!("r={r}"), r: Some(r), ..base.clone() });
    }
    let mut walks = scene.sampling.walks;
    while walks > 1 {
        walks /= 2;
        out.push(Variant { label: format!("walks={walks}"), walks, ..base.clone() });
    }
    for (name, encoding) in [("f16", Encoding::F16), ("fixed16", Encoding::Fixed16)] {
        out.push(Variant { label: name.into(), encoding, ..base.clone() });
    }
    for scale in [0.25f32, 4.0] {
        out.push(Variant { label: format!("lambda x{scale}"), lambda_scale: scale, ..base.clone() });
    }
    out
}

/// What a sweep makes from a finished bake: the basis over the simulation mesh (for the
/// reduced-simulation baseline) and one portrait per variant.
pub struct Sweep {
    pub basis: Basis,
    /// A variant whose library lacks an excitation (too few walks) comes back as an error.
    pub portraits: Vec<(Variant, Result<Vec<u8>>)>,
}

/// Portraits of `variants`, from the walks a finished bake of `scene` left in
/// `output`'s checkpoint directory (no simulation is rerun).
pub fn variants<S: Simulator>(scene: &Scene, setup: Setup<S>, output: &Path, variants: &[Variant]) -> Result<Sweep> {
    let stage = stage(scene, setup)?;
    let checkpoints = Checkpoints::new(output, scene, &stage.setup.simulator);
    let missing = missing(&checkpoints, &runs(scene, &stage.setup, scene.sampling.walks));
    if !missing.is_empty() {
        return Err(Error::MissingWalks { dir: checkpoints.dir.clone(), walks: missing });
    }
    let basis = reduce(scene, &stage, &checkpoints, scene.sampling.walks);
    let mut out = Vec::new();
    for v in variants {
        let own;
        let basis = if v.as_baked {
            own = reduce(scene, &stage, &checkpoints, v.walks.clamp(1, scene.sampling.walks));
            &own
        } else {
            &basis
        };
        let r = v.r.unwrap_or(basis.rank()).clamp(1, basis.rank());
        let truncated = Basis {
            modes: basis.modes[..r].to_vec(),
            rest_modes: basis.rest_modes.min(r),
            captured: basis.captured.clone(),
            singular_values: basis.singular_values.clone(),
            choice: basis.choice,
        };
        let mut report = BakeReport::default();
        let mut data = tabulate(
            scene,
            &stage.setup,
            &truncated,
            &stage.mass,
            &checkpoints,
            &runs(scene, &stage.setup, v.walks.clamp(1, scene.sampling.walks)),
            &stage.rest_u,
            &mut report,
        );
        if v.as_baked {
            let options = scene.output.pack_options(v.encoding);
            crate::tune::tune_lookup(scene, &stage.setup, &mut data, &options, scene.sampling.tuning_scripts, basis, &stage.mass, true)?;
        }
        data.lambda_per_s *= v.lambda_scale;
        let bytes = pack::write(&data, &scene.output.pack_options(v.encoding)).map_err(Error::from);
        out.push((v.clone(), bytes));
    }
    Ok(Sweep { basis, portraits: out })
}

/// Steps simulated by the hits from rest and the first `walks` walks of the bake whose
/// checkpoints sit beside `output` (runs without a checkpoint count 0).
pub fn budget_steps<S: Simulator>(scene: &Scene, setup: &Setup<S>, output: &Path, walks: usize) -> usize {
    let checkpoints = Checkpoints::new(output, scene, &setup.simulator);
    runs(scene, setup, walks).into_iter().filter_map(|run| checkpoints.steps(run)).sum()
}
