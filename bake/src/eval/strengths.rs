//! What strength families (`STRN`) buy: held-out scripts whose hits strike the scene's
//! excitations with a strength range at random strengths, simulated at those strengths
//! and played four ways — the linear blend of the two neighbouring baked strengths
//! (`excite_scaled`), the nearest baked strength alone, the nearest plus the rest of the
//! impulse carried as a mismatch, and strength 1 (`excite`, what an engine without
//! strengths plays) — next to the one-frame-late yardstick. A second
//! set strikes outside the baked range, where the player clamps.

use quaver::{Blend, Portrait};

use super::playback::play_timing_hits;
use super::score::{percentile, score_with};
use super::script::{strength_scripts, Regime, StrengthDraw};
use super::truth::{prepare_scripts, Simulate};
use crate::error::{Error, Result};
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// The ways of playing a hit with a strength, in table order.
const MODES: [(Option<Blend>, &str); 4] = [
    (Some(Blend::Linear), "blend"),
    (Some(Blend::Nearest), "nearest strength"),
    (Some(Blend::Extrapolated), "nearest + rest of impulse"),
    (None, "strength 1"),
];

/// One (draw, regime) row: mean relative error of each mode, and the yardstick.
#[derive(Clone, Debug)]
pub struct StrengthRow {
    pub draw: StrengthDraw,
    pub regime: Regime,
    pub scripts: usize,
    pub hits: usize,
    /// Hits whose strength lay outside the baked range (the player clamped them).
    pub clamped: usize,
    /// Per mode of `MODES`.
    pub errors: [f64; 4],
    pub yardstick: f64,
}

/// The study, and per mode the excite call's p50 in nanoseconds over all its hits.
pub struct StrengthStudy {
    pub rows: Vec<StrengthRow>,
    pub excite_ns: [f64; 4],
}

/// Runs the study with `per_regime` scripts per regime inside the range (half as many
/// outside); `None` when the scene has no strength range.
pub fn strength_study<S: Simulator>(scene: &Scene, setup: &Setup<S>, portrait_bytes: &[u8], per_regime: usize) -> Result<Option<StrengthStudy>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let frame_dt_s = portrait.meta().sample_dt_s as f64;
    let mut rows = Vec::new();
    let mut excite_s: [Vec<f64>; 4] = Default::default();
    for (draw, count) in [(StrengthDraw::Inside, per_regime), (StrengthDraw::Outside, per_regime.div_ceil(2))] {
        let scripts = strength_scripts(scene, frame_dt_s, count, scene.sampling.seed, draw);
        if scripts.is_empty() {
            return Ok(None);
        }
        let truth = prepare_scripts(scene, setup, frame_dt_s, scripts, Simulate::Parallel)?;
        let evaluations = MODES.iter().map(|&(blend, _)| score_with(&truth, portrait_bytes, blend)).collect::<Result<Vec<_>>>()?;
        for (m, &(blend, _)) in MODES.iter().enumerate() {
            let mut hits = Vec::new();
            for script in &truth.scripts {
                play_timing_hits(portrait, script, frame_dt_s as f32, blend, &mut hits, |_, _| Ok(()))?;
            }
            excite_s[m].extend(hits.iter().map(|h| h.1));
        }
        for regime in Regime::ALL {
            let of_regime: Vec<usize> = (0..truth.scripts.len()).filter(|&i| truth.scripts[i].regime == regime).collect();
            if of_regime.is_empty() {
                continue;
            }
            let mean = |values: &mut dyn Iterator<Item = f64>| values.sum::<f64>() / of_regime.len() as f64;
            let outside = |e: u32, s: f32| portrait.strength_range(e).is_some_and(|(lo, hi)| s < lo || s > hi);
            let scripts = || of_regime.iter().map(|&i| &truth.scripts[i]);
            rows.push(StrengthRow {
                draw,
                regime,
                scripts: of_regime.len(),
                hits: scripts().map(|s| s.hits.len()).sum(),
                clamped: scripts().map(|s| s.hits.iter().zip(&s.strengths).filter(|(h, &st)| outside(h.1, st)).count()).sum(),
                errors: [0, 1, 2, 3].map(|m| mean(&mut of_regime.iter().map(|&i| evaluations[m].results[i].relative_error))),
                yardstick: mean(&mut of_regime.iter().map(|&i| truth.yardstick[i])),
            });
        }
    }
    let excite_ns = excite_s.map(|mut t| 1e9 * percentile(&mut t, 0.5));
    Ok(Some(StrengthStudy { rows, excite_ns }))
}

impl StrengthStudy {
    /// Mean over the in-range rows of blend error over nearest-strength error.
    pub fn blend_over_nearest(&self) -> f64 {
        let inside: Vec<&StrengthRow> = self.rows.iter().filter(|r| r.draw == StrengthDraw::Inside).collect();
        let mean = |m: usize| inside.iter().map(|r| r.errors[m]).sum::<f64>() / inside.len().max(1) as f64;
        mean(0) / mean(1)
    }

    /// The study as Markdown: the table, then the excite cost of each mode.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "| strengths | regime | scripts | hits | clamped | {} | {} | {} | {} | yardstick | blend / nearest |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            MODES[0].1, MODES[1].1, MODES[2].1, MODES[3].1
        );
        for r in &self.rows {
            let draw = match r.draw {
                StrengthDraw::Inside => "inside the range",
                StrengthDraw::Outside => "outside (clamped)",
            };
            let [blend, nearest, extrapolated, unit] = r.errors.map(|e| format!("{:.1}%", 100.0 * e));
            s += &format!(
                "| {draw} | {} | {} | {} | {} | {blend} | {nearest} | {extrapolated} | {unit} | {:.1}% | {:.2}x |\n",
                r.regime.name(),
                r.scripts,
                r.hits,
                r.clamped,
                100.0 * r.yardstick,
                r.errors[0] / r.errors[1]
            );
        }
        s += &format!(
            "\nMean over the in-range regimes: blend / nearest strength = {:.2}x. Excite call p50: blend {:.0} ns, nearest strength {:.0} ns, nearest + rest of impulse {:.0} ns, strength 1 (`qv_player_excite`) {:.0} ns.\n",
            self.blend_over_nearest(),
            self.excite_ns[0],
            self.excite_ns[1],
            self.excite_ns[2],
            self.excite_ns[3]
        );
        s
    }
}
