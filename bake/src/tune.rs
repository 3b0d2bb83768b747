//! The lookup's two parameters measured, not guessed: the bake replays held-out tuning
//! scripts (every regime, seeded apart from both the walks and `quaver eval`'s scripts)
//! through the player for a small grid of τ_c (the velocity weight of the nearest-state
//! metric) and λ (the fade of mismatches), and keeps the pair with the least error among
//! those that beat the rules of thumb by more than the scripts can resolve; the rules of
//! thumb otherwise. The grid is centred on them, τ_c = RMS q / RMS q̇ and λ = 1/(π τ_c).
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
    /// `mean` minus the rules of thumb's, and the standard error of that difference over
    /// the scripts (paired: the same scripts played both ways).
    pub gain: f64,
    pub gain_error: f64,
}

/// How many standard errors a candidate must beat the rules of thumb by to be chosen:
/// on a few dense scripts, differences of tenths of a point are noise, and choosing on
/// them made a bigger bake play worse than a smaller one.
pub const RESOLVED: f64 = 2.0;

/// Tuning scripts per regime below which no candidate replaces the rules of thumb (the
/// grid is still scored and reported). Measured on the demo (`quaver budget` at 1 to 32
/// walks, every candidate also played on 16 other held-out scripts a regime, tuning sets
/// drawn 200 times from 16 tuning scripts a regime): a pick from 2 scripts a regime,
/// resolved by the rule above, played those scripts worse on average than the rules of
/// thumb at 5 of the 6 budgets, from 4 at 3 of them, by up to 0.3 points (the demo's own
/// 4 picked λ × ½ at 32 walks: 10.18 % against the rules' 9.88 %), while from 8 scripts a
/// regime its picks were never more than 0.01 points worse and up to 0.27 better. Few
/// scripts miss the rare dense burst a parameter change ruins; their spread cannot show it.
pub const MIN_SCRIPTS_TO_CHOOSE: usize = 8;

/// With fewer scripts than that, a resolved candidate still replaces the rules of thumb
/// when it also lowers their error by at least this share of it: a gain few scripts can
/// show for certain, as λ = 0 on a linear body with `transport` (exact there; the rules'
/// fade costs 25 % sparse, 50 % dense on `bake/tests/simulator_trait.rs`'s chain). The
/// demo's misleading picks gained 4–13 % of the rules' error on their 4 scripts, and of
/// the 200 draws of 2 or 4 above, at most 6 % at any budget cleared this share, which
/// cost at most 0.01 points on average on the 16 held-out scripts.
pub const DECISIVE_GAIN: f64 = 0.25;

impl Candidate {
    /// Whether it beats the rules of thumb by more than `RESOLVED` standard errors.
    pub fn resolved(&self) -> bool {
        self.gain + RESOLVED * self.gain_error < 0.0
    }
}

/// Index in `candidates` (best first) of the one to keep: the best `resolved` one, given
/// `MIN_SCRIPTS_TO_CHOOSE` scripts a regime or a `DECISIVE_GAIN`; else the rules of thumb
/// (`tau_rule`, `lambda_rule`).
fn choose(candidates: &[Candidate], per_regime: usize, (tau_rule, lambda_rule): (f32, f32)) -> usize {
    let rules = candidates.iter().position(|c| (c.tau_c_s, c.lambda_per_s) == (tau_rule, lambda_rule));
    let rules_mean = rules.map_or(f64::INFINITY, |i| candidates[i].mean);
    let enough = |c: &Candidate| per_regime >= MIN_SCRIPTS_TO_CHOOSE || -c.gain >= DECISIVE_GAIN * rules_mean;
    candidates.iter().position(|c| c.resolved() && enough(c)).or(rules).unwrap_or(0)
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

/// What tuning found: every candidate, best first, the one chosen (an index into
/// `candidates`), and the coverage of each regime.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tuning {
    pub candidates: Vec<Candidate>,
    pub chosen: usize,
    /// Tuning scripts per regime the candidates were scored on.
    pub per_regime: usize,
    pub coverage: Vec<Coverage>,
}

impl Tuning {
    pub fn chosen(&self) -> Option<&Candidate> {
        self.candidates.get(self.chosen)
    }
}

/// The held-out scripts the tuning simulates, `per_regime` a regime at frame step
/// `frame_dt` (the portrait's sample step).
pub fn tuning_scripts(scene: &Scene, frame_dt: f64, per_regime: usize) -> Vec<eval::Script> {
    eval::scripts(scene, frame_dt, per_regime, scene.sampling.seed ^ 0x7E57_0000_0000_0000)
}

/// Simulator steps the tuning's scripts take at time step `dt_s`: what the bake's
/// forecast adds to sampling.
pub fn tuning_steps(scene: &Scene, dt_s: f64) -> u64 {
    let every = scene.sampling.sample_every;
    tuning_scripts(scene, dt_s * every as f64, scene.sampling.tuning_scripts).iter().map(|s| (s.frames * every) as u64).sum()
}

/// Scores every candidate on `per_regime` tuning scripts per regime and sets the chosen
/// one into `data` (`choose`: the best of those `resolved` against the rules of thumb,
/// on enough scripts or by a decisive gain, else the rules of thumb). `options` are the
/// scene's pack options (the renderer sections are left out of the trial packs: playback
/// does not read them). Nothing (and `data` untouched) when `per_regime` is 0.
#[allow(clippy::too_many_arguments)]
pub fn tune_lookup<S: Simulator>(
    scene: &Scene,
    setup: &Setup<S>,
    data: &mut PortraitData,
    options: &PackOptions,
    per_regime: usize,
    basis: &Basis,
    mass: &[f64],
    quiet: bool,
) -> Result<Tuning> {
    if per_regime == 0 {
        return Ok(Tuning::default());
    }
    let frame_dt = data.sample_dt_s as f64;
    let scripts = tuning_scripts(scene, frame_dt, per_regime);
    let truth = eval::prepare_scripts(scene, setup, frame_dt, scripts, eval::Simulate::NoYardstick { quiet })?;
    let scoring = crate::progress::bar(quiet, (TAU_SCALES.len() * LAMBDA_SCALES.len()) as u64, "tuning: candidates played");
    let trial = [quaver::sections::triangles::TAG, quaver::sections::bounds::TAG, quaver::sections::normal_basis::TAG]
        .into_iter()
        .fold(options.clone(), PackOptions::without);
    let (tau0, lambda0) = (data.tau_c_s, data.lambda_per_s);
    let mut scored = Vec::new();
    for tau_scale in TAU_SCALES {
        for lambda_scale in LAMBDA_SCALES {
            let mut d = data.clone();
            d.tau_c_s = tau0 * tau_scale;
            d.lambda_per_s = lambda0 * lambda_scale;
            let bytes = crate::aligned::AlignedBytes::new(&pack::write(&d, &trial)?);
            let evaluation = eval::score(&truth, &bytes)?;
            let regimes = Regime::ALL.map(|r| evaluation.regime_error(r));
            let errors: Vec<(Regime, f64)> = evaluation.results.iter().map(|r| (r.regime, r.relative_error)).collect();
            scored.push(((tau_scale, lambda_scale), d.tau_c_s, d.lambda_per_s, regimes, errors));
            scoring.inc(1);
        }
    }
    let rule = scored.iter().position(|&(scales, ..)| scales == (1.0, 1.0)).unwrap_or(0);
    let (tau_rule, lambda_rule) = (scored[rule].1, scored[rule].2);
    let mut candidates: Vec<Candidate> = scored
        .iter()
        .map(|&(_, tau_c_s, lambda_per_s, regimes, ref errors)| {
            let (gain, gain_error) = paired_gain(errors, &scored[rule].4);
            Candidate { tau_c_s, lambda_per_s, regimes, mean: regimes.iter().sum::<f64>() / regimes.len() as f64, gain, gain_error }
        })
        .collect();
    candidates.sort_by(|a, b| a.mean.total_cmp(&b.mean));
    let chosen = choose(&candidates, per_regime, (tau_rule, lambda_rule));
    if let Some(c) = candidates.get(chosen) {
        data.tau_c_s = c.tau_c_s;
        data.lambda_per_s = c.lambda_per_s;
    }
    let coverage = coverage(scene, &truth, data, basis, mass);
    Ok(Tuning { candidates, chosen, per_regime, coverage })
}

/// The tuning score (the mean over regimes of each regime's mean error) of `errors` minus
/// that of `reference` (the same scripts, in the same order), and its standard error from
/// the spread of the per-script differences within each regime (a regime of one script
/// counts its difference as its spread).
fn paired_gain(errors: &[(Regime, f64)], reference: &[(Regime, f64)]) -> (f64, f64) {
    let (mut gain, mut variance) = (0.0, 0.0);
    let regimes = Regime::ALL.iter().filter(|&&r| errors.iter().any(|e| e.0 == r)).count().max(1) as f64;
    for regime in Regime::ALL {
        let d: Vec<f64> = errors.iter().zip(reference).filter(|(e, _)| e.0 == regime).map(|(e, r)| e.1 - r.1).collect();
        if d.is_empty() {
            continue;
        }
        let n = d.len() as f64;
        let mean = d.iter().sum::<f64>() / n;
        let spread = if d.len() > 1 { d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { mean * mean };
        gain += mean / regimes;
        variance += spread / n / (regimes * regimes);
    }
    (gain, variance.sqrt())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Per-script errors of a reference, two scripts a regime.
    fn reference() -> Vec<(Regime, f64)> {
        Regime::ALL.iter().flat_map(|&r| [(r, 0.10), (r, 0.30)]).collect()
    }

    fn candidate(errors: &[(Regime, f64)]) -> Candidate {
        let (gain, gain_error) = paired_gain(errors, &reference());
        Candidate { tau_c_s: 0.1, lambda_per_s: 1.0, regimes: [0.0; 3], mean: 0.0, gain, gain_error }
    }

    /// A pair that is better on every script by about the same margin is chosen over the
    /// rules of thumb, even by a small margin; one whose mean gain is larger but comes
    /// from one script while another got worse is not (the noise the rule is there for).
    #[test]
    fn a_candidate_replaces_the_rules_of_thumb_only_when_its_gain_is_resolved() {
        let steady: Vec<_> = reference().iter().enumerate().map(|(i, &(r, e))| (r, e - 0.010 - 0.001 * (i % 2) as f64)).collect();
        let steady = candidate(&steady);
        assert!((steady.gain + 0.0105).abs() < 1e-12, "{}", steady.gain);
        assert!(steady.resolved());

        let mut lucky = reference();
        lucky[4].1 -= 0.20; // one dense script much better ...
        lucky[5].1 += 0.12; // ... another worse
        let lucky = candidate(&lucky);
        assert!(lucky.gain < steady.gain, "the lucky candidate has the larger mean gain");
        assert!(!lucky.resolved());

        let same = candidate(&reference());
        assert_eq!((same.gain, same.gain_error), (0.0, 0.0));
        assert!(!same.resolved(), "the rules of thumb never beat themselves");
    }

    /// A resolved win on fewer than `MIN_SCRIPTS_TO_CHOOSE` scripts a regime is reported
    /// but not taken unless it is decisive: the rules of thumb stay. From that many on,
    /// the best resolved one is.
    #[test]
    fn few_tuning_scripts_keep_the_rules_of_thumb_unless_the_gain_is_decisive() {
        let rules = Candidate { tau_c_s: 0.1, lambda_per_s: 1.0, regimes: [0.2; 3], mean: 0.2, gain: 0.0, gain_error: 0.0 };
        let modest = Candidate { tau_c_s: 0.2, lambda_per_s: 0.5, regimes: [0.18; 3], mean: 0.18, gain: -0.02, gain_error: 0.001 };
        let unresolved = Candidate { tau_c_s: 0.05, mean: 0.05, gain: -0.15, gain_error: 0.1, ..modest.clone() };
        assert!(modest.resolved() && !unresolved.resolved());
        let best_first = [unresolved.clone(), modest, rules.clone()];
        assert_eq!(choose(&best_first, MIN_SCRIPTS_TO_CHOOSE, (0.1, 1.0)), 1, "the best resolved candidate");
        assert_eq!(choose(&best_first, MIN_SCRIPTS_TO_CHOOSE - 1, (0.1, 1.0)), 2, "the rules of thumb");
        assert_eq!(choose(&best_first[..2], 2, (0.1, 1.0)), 0, "no rules in the grid: the first");
        // λ = 0 on a linear body: a quarter of the error and more, on every script.
        let decisive = Candidate { tau_c_s: 0.1, lambda_per_s: 0.0, regimes: [0.01; 3], mean: 0.01, gain: -0.19, gain_error: 0.02 };
        assert_eq!(choose(&[unresolved, decisive, rules], 2, (0.1, 1.0)), 1, "a decisive win on 2 scripts");
    }
}
