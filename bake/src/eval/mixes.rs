//! What `excite_mix` buys: held-out scripts whose every hit strikes between two
//! excitations of one force, (1 − w) Δv_a + w Δv_b with w uniform in [0, 1] (a kick from
//! in between two baked directions, or places), simulated with the mixed impulse and
//! played two ways — the blend of the responses at the two neighbouring baked weights
//! (`excite_mix`; the two excitations themselves are weights 0 and 1, `MIXW` levels lie
//! between) and the nearest baked weight through `excite` (without levels the heavier
//! side: what an engine that never calls `excite_mix` plays) — next to the one-frame-late
//! yardstick.

use quaver::{Blend, Portrait};

use super::playback::play_timing_hits;
use super::score::{percentile, score_with, Evaluation};
use super::script::{mix_scripts, mixable_pairs, Regime};
use super::truth::{prepare_scripts, Simulate, Truth};
use crate::error::{Error, Result};
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// The ways of playing a mixed hit, in table order.
const MODES: [(Blend, &str); 3] =
    [(Blend::Matched, "blend (excite_mix)"), (Blend::Nearest, "nearest baked weight"), (Blend::Linear, "linear blend of the two neighbours")];

/// One regime's row: mean relative error of each mode, and the yardstick.
#[derive(Clone, Debug)]
pub struct MixRow {
    pub regime: Regime,
    pub scripts: usize,
    pub hits: usize,
    pub errors: [f64; MODES.len()],
    pub yardstick: f64,
}

/// The study: its rows, the pairs it mixed, and per mode the excite call's p50 (ns).
pub struct MixStudy {
    pub rows: Vec<MixRow>,
    pub pairs: Vec<(String, String)>,
    pub excite_ns: [f64; MODES.len()],
    /// The scripts, simulated, with the blend's playback (`excite_mix`) and the nearest
    /// baked weight's: what other run-time methods are measured against on the same hits.
    pub played: (Truth, Evaluation, Evaluation),
}

/// Runs the study with `per_regime` scripts per regime; `None` when no two declared
/// excitations share a force.
pub fn mix_study<S: Simulator>(scene: &Scene, setup: &Setup<S>, portrait_bytes: &[u8], per_regime: usize) -> Result<Option<MixStudy>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let frame_dt_s = portrait.meta().sample_dt_s as f64;
    let scripts = mix_scripts(scene, frame_dt_s, per_regime, scene.sampling.seed);
    if scripts.is_empty() {
        return Ok(None);
    }
    let truth = prepare_scripts(scene, setup, frame_dt_s, scripts, Simulate::Parallel)?;
    let evaluations = MODES.iter().map(|&(blend, _)| score_with(&truth, portrait_bytes, Some(blend))).collect::<Result<Vec<_>>>()?;
    let mut excite_ns = [0.0; MODES.len()];
    for (m, &(blend, _)) in MODES.iter().enumerate() {
        let mut hits = Vec::new();
        for script in &truth.scripts {
            play_timing_hits(portrait, script, frame_dt_s as f32, Some(blend), &mut hits, |_, _| Ok(()))?;
        }
        excite_ns[m] = 1e9 * percentile(&mut hits.iter().map(|h| h.1).collect::<Vec<_>>(), 0.5);
    }
    let mut rows = Vec::new();
    for regime in Regime::ALL {
        let of_regime = truth.scripts_of(regime);
        if of_regime.is_empty() {
            continue;
        }
        rows.push(MixRow {
            regime,
            scripts: of_regime.len(),
            hits: of_regime.iter().map(|&i| truth.scripts[i].hits.len()).sum(),
            errors: [0, 1, 2].map(|m| truth.regime_mean(regime, |i| evaluations[m].results[i].relative_error)),
            yardstick: truth.regime_mean(regime, |i| truth.yardstick[i]),
        });
    }
    let name = |e: u32| scene.excitations[e as usize].name.clone();
    let pairs = mixable_pairs(scene).into_iter().map(|(a, b)| (name(a), name(b))).collect();
    let mut evaluations = evaluations.into_iter();
    let (Some(blend), Some(nearest)) = (evaluations.next(), evaluations.next()) else { return Ok(None) };
    Ok(Some(MixStudy { rows, pairs, excite_ns, played: (truth, blend, nearest) }))
}

impl MixStudy {
    /// Mean over the regimes of blend error over nearest-weight error.
    pub fn blend_over_snap(&self) -> f64 {
        self.mode_over_snap(0)
    }

    /// Mean over the regimes of mode `m`'s error over nearest-weight error.
    fn mode_over_snap(&self, m: usize) -> f64 {
        let mean = |m: usize| self.rows.iter().map(|r| r.errors[m]).sum::<f64>() / self.rows.len().max(1) as f64;
        mean(m) / mean(1)
    }

    /// The study as Markdown: the pairs, the table, the excite cost of each mode.
    pub fn markdown(&self) -> String {
        let pairs: Vec<String> = self.pairs.iter().map(|(a, b)| format!("{a} / {b}")).collect();
        let mut s = format!(
            "Mixed pairs: {}.\n\n| regime | scripts | hits | {} | {} | {} | yardstick | blend / nearest |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
            pairs.join(", "),
            MODES[0].1,
            MODES[2].1,
            MODES[1].1
        );
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.2}x |\n",
                r.regime.name(),
                r.scripts,
                r.hits,
                100.0 * r.errors[0],
                100.0 * r.errors[2],
                100.0 * r.errors[1],
                100.0 * r.yardstick,
                r.errors[0] / r.errors[1]
            );
        }
        s += &format!(
            "\nMean over the regimes: blend / nearest baked weight = {:.2}x (the linear blend: {:.2}x). Excite call p50: blend {:.0} ns, linear blend {:.0} ns, nearest baked weight (`qv_player_excite`) {:.0} ns.\n",
            self.blend_over_snap(),
            self.mode_over_snap(2),
            self.excite_ns[0],
            self.excite_ns[2],
            self.excite_ns[1]
        );
        s
    }
}
