//! The lookup's two parameters measured, not guessed: the bake replays held-out tuning
//! scripts (every regime, seeded apart from both the walks and `quaver eval`'s scripts)
//! through the player for a small grid of τ_c (the velocity weight of the nearest-state
//! metric) and λ (the fade of mismatches), and keeps the pair with the least error.
//! The grid is centred on the rules of thumb, τ_c = RMS q / RMS q̇ and λ = 1/(π τ_c).
//! The same scripts say how well the library covers each regime: how far the states
//! their hits land in are from the nearest stored start.

use crate::error::Result;
use crate::eval::{self, Regime};
use crate::pack::{self, Entry, PackOptions, PortraitData};
use crate::reduce::Basis;
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// Multiples of the rule-of-thumb τ_c tried.
pub const TAU_SCALES: [f32; 3] = [0.5, 1.0, 2.0];
/// Multiples of the rule-of-thumb λ tried (0: mismatches only transported, never faded).
pub const LAMBDA_SCALES: [f32; 5] = [0.0, 0.25, 0.5, 1.0, 2.0];

/// One candidate and what it scored on the tuning scripts.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    pub tau_c_s: f32,
    pub lambda_per_s: f32,
    /// Mean relative error of each regime (single, sparse, dense), and their mean.
    pub regimes: [f64; 3],
    pub mean: f64,
}

/// How far the states the tuning scripts' hits land in are from the nearest stored start
/// of the same excitation, in the lookup's metric, relative to the RMS start.
#[derive(Clone, Debug, PartialEq)]
pub struct Coverage {
    pub regime: Regime,
    pub excitation: String,
    pub hits: usize,
    pub mean: f64,
    pub max: f64,
}

/// What tuning found: every candidate, best first, and the coverage of each regime.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tuning {
    pub candidates: Vec<Candidate>,
    pub coverage: Vec<Coverage>,
}

/// Scores every candidate on `per_regime` tuning scripts per regime and sets the best
/// into `data`. `options` are the scene's pack options (the renderer sections are left
/// out of the trial packs: playback does not read them). Nothing (and `data` untouched)
/// when `per_regime` is 0.
pub fn tune_lookup<S: Simulator>(
    scene: &Scene,
    setup: &Setup<S>,
    data: &mut PortraitData,
    options: &PackOptions,
    per_regime: usize,
    basis: &Basis,
    mass: &[f64],
) -> Result<Tuning> {
    if per_regime == 0 {
        return Ok(Tuning::default());
    }
    let frame_dt = data.sample_dt_s as f64;
    let scripts = eval::scripts(scene, frame_dt, per_regime, scene.sampling.seed ^ 0x7E57_0000_0000_0000);
    let truth = eval::prepare_scripts(scene, setup, frame_dt, scripts, eval::Simulate::NoYardstick)?;
    let trial = [quaver::sections::triangles::TAG, quaver::sections::bounds::TAG, quaver::sections::normal_basis::TAG]
        .into_iter()
        .fold(options.clone(), PackOptions::without);
    let (tau0, lambda0) = (data.tau_c_s, data.lambda_per_s);
    let mut candidates = Vec::new();
    for tau_scale in TAU_SCALES {
        for lambda_scale in LAMBDA_SCALES {
            let mut d = data.clone();
            d.tau_c_s = tau0 * tau_scale;
            d.lambda_per_s = lambda0 * lambda_scale;
            let bytes = crate::aligned::AlignedBytes::new(&pack::write(&d, &trial)?);
            let evaluation = eval::score(&truth, &bytes)?;
            let regimes = Regime::ALL.map(|r| evaluation.regime_error(r));
            let mean = regimes.iter().sum::<f64>() / regimes.len() as f64;
            candidates.push(Candidate { tau_c_s: d.tau_c_s, lambda_per_s: d.lambda_per_s, regimes, mean });
        }
    }
    candidates.sort_by(|a, b| a.mean.total_cmp(&b.mean));
    if let Some(best) = candidates.first() {
        data.tau_c_s = best.tau_c_s;
        data.lambda_per_s = best.lambda_per_s;
    }
    let coverage = coverage(scene, &truth, data, basis, mass);
    Ok(Tuning { candidates, coverage })
}

fn coverage(scene: &Scene, truth: &eval::Truth, data: &PortraitData, basis: &Basis, mass: &[f64]) -> Vec<Coverage> {
    let r = basis.rank();
    let tau_c2 = (data.tau_c_s as f64).powi(2);
    let metric = |a: &[f32], b: &[f32]| (0..2 * r).map(|i| (a[i] as f64 - b[i] as f64).powi(2) * if i < r { 1.0 } else { tau_c2 }).sum::<f64>().sqrt();
    let zero = vec![0.0f32; 2 * r];
    let norm = (data.irfs.iter().map(|i| metric(&i.start, &zero).powi(2)).sum::<f64>() / data.irfs.len().max(1) as f64).sqrt().max(1e-300);
    let mut out = Vec::new();
    for regime in Regime::ALL {
        for (e, spec) in scene.excitations.iter().enumerate() {
            let library: Vec<&[f32]> = data.irfs.iter().filter(|i| i.entry == Entry::Excitation(e as u32)).map(|i| i.start.as_slice()).collect();
            let distances: Vec<f64> = truth
                .scripts
                .iter()
                .zip(&truth.hit_states)
                .filter(|(script, _)| script.regime == regime)
                .flat_map(|(_, hits)| hits.iter().filter(|(hit, _, _)| *hit == e as u32))
                .map(|(_, u, v)| {
                    let mut x = basis.project(mass, u);
                    x.extend(basis.project(mass, v));
                    library.iter().map(|l| metric(&x, l)).fold(f64::INFINITY, f64::min) / norm
                })
                .collect();
            if !distances.is_empty() {
                out.push(Coverage {
                    regime,
                    excitation: spec.name.clone(),
                    hits: distances.len(),
                    mean: distances.iter().sum::<f64>() / distances.len() as f64,
                    max: distances.iter().copied().fold(0.0, f64::max),
                });
            }
        }
    }
    out
}
