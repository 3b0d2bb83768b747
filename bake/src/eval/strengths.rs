//! What strength families (`STRN`) buy: held-out scripts whose hits strike the scene's
//! excitations with a strength range at random strengths, simulated at those strengths
//! and played five ways — `excite_scaled` (`Blend::Matched`: the IRF or pair of IRFs of
//! the family nearest after the impulse), the linear blend of the two neighbouring baked
//! strengths' nearest IRFs, the nearest baked strength alone, the nearest plus the rest
//! of the impulse carried as a mismatch, and strength 1 (`excite`, what an engine without
//! strengths plays) — next to the one-frame-late yardstick. A second
//! set strikes outside the baked range, where the player clamps.

use quaver::{Blend, Portrait};

use super::playback::play_timing_hits;
use super::score::{percentile, score_with, Evaluation};
use super::script::{strength_scripts, Regime, Script, StrengthDraw};
use super::truth::{prepare_scripts, Simulate, Truth};
use crate::error::{Error, Result};
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// The ways of playing a hit with a strength, in table order.
const MODES: [(Option<Blend>, &str); 5] = [
    (Some(Blend::Matched), "blend (excite_scaled)"),
    (Some(Blend::Nearest), "nearest strength"),
    (Some(Blend::Extrapolated), "nearest + rest of impulse"),
    (None, "strength 1"),
    (Some(Blend::Linear), "linear blend of the two neighbours"),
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
    pub errors: [f64; MODES.len()],
    pub yardstick: f64,
}

/// The study, and per mode the excite call's p50 in nanoseconds over all its hits.
pub struct StrengthStudy {
    pub rows: Vec<StrengthRow>,
    pub excite_ns: [f64; MODES.len()],
    /// The scripts inside the range, simulated, with their blended playback
    /// (`excite_scaled`) and the nearest strength's: what other run-time methods are
    /// measured against on the same hits.
    pub inside: (Truth, Evaluation, Evaluation),
}

/// Runs the study with `per_regime` scripts per regime inside the range (half as many
/// outside); `None` when the scene has no strength range.
pub fn strength_study<S: Simulator>(scene: &Scene, setup: &Setup<S>, portrait_bytes: &[u8], per_regime: usize) -> Result<Option<StrengthStudy>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let frame_dt_s = portrait.meta().sample_dt_s as f64;
    let mut rows = Vec::new();
    let mut excite_s: [Vec<f64>; MODES.len()] = Default::default();
    let mut inside = None;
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
            let of_regime = truth.scripts_of(regime);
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
                errors: [0, 1, 2, 3, 4].map(|m| mean(&mut of_regime.iter().map(|&i| evaluations[m].results[i].relative_error))),
                yardstick: mean(&mut of_regime.iter().map(|&i| truth.yardstick[i])),
            });
        }
        if draw == StrengthDraw::Inside {
            let mut evaluations = evaluations.into_iter();
            if let (Some(blend), Some(nearest)) = (evaluations.next(), evaluations.next()) {
                inside = Some((truth, blend, nearest));
            }
        }
    }
    let excite_ns = excite_s.map(|mut t| 1e9 * percentile(&mut t, 0.5));
    let Some(inside) = inside else { return Ok(None) };
    Ok(Some(StrengthStudy { rows, excite_ns, inside }))
}

impl StrengthStudy {
    /// Mean over the in-range rows of blend (`excite_scaled`) error over nearest-strength
    /// error.
    pub fn blend_over_nearest(&self) -> f64 {
        self.mode_over_nearest(0)
    }

    /// Mean over the in-range rows of mode `m`'s error over nearest-strength error.
    fn mode_over_nearest(&self, m: usize) -> f64 {
        let inside: Vec<&StrengthRow> = self.rows.iter().filter(|r| r.draw == StrengthDraw::Inside).collect();
        let mean = |m: usize| inside.iter().map(|r| r.errors[m]).sum::<f64>() / inside.len().max(1) as f64;
        mean(m) / mean(1)
    }

    /// The study as Markdown: the table, then the excite cost of each mode.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "| strengths | regime | scripts | hits | clamped | {} | {} | {} | {} | {} | yardstick | blend / nearest |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            MODES[0].1, MODES[4].1, MODES[1].1, MODES[2].1, MODES[3].1
        );
        for r in &self.rows {
            let draw = match r.draw {
                StrengthDraw::Inside => "inside the range",
                StrengthDraw::Outside => "outside (clamped)",
            };
            let [blend, nearest, extrapolated, unit, linear] = r.errors.map(|e| format!("{:.1}%", 100.0 * e));
            s += &format!(
                "| {draw} | {} | {} | {} | {} | {blend} | {linear} | {nearest} | {extrapolated} | {unit} | {:.1}% | {:.2}x |\n",
                r.regime.name(),
                r.scripts,
                r.hits,
                r.clamped,
                100.0 * r.yardstick,
                r.errors[0] / r.errors[1]
            );
        }
        s += &format!(
            "\nMean over the in-range regimes: blend / nearest strength = {:.2}x (the linear blend: {:.2}x). Excite call p50: blend {:.0} ns, linear blend {:.0} ns, nearest strength {:.0} ns, nearest + rest of impulse {:.0} ns, strength 1 (`qv_player_excite`) {:.0} ns.\n",
            self.blend_over_nearest(),
            self.mode_over_nearest(4),
            self.excite_ns[0],
            self.excite_ns[4],
            self.excite_ns[1],
            self.excite_ns[2],
            self.excite_ns[3]
        );
        s
    }
}

/// A single hit from rest at each of `points` strengths spread geometrically over the
/// first ranged excitation's range, widened 1.3× each way: per strength the relative
/// error of each mode of `MODES`, and the baked strengths (for `curve_svg`).
pub struct StrengthCurve {
    pub excitation: String,
    pub points: Vec<(f64, [f64; 4])>,
    pub levels: Vec<f64>,
    pub range: (f64, f64),
}

/// `StrengthCurve` of the scene's first ranged excitation; `None` when it has none.
pub fn strength_curve<S: Simulator>(scene: &Scene, setup: &Setup<S>, portrait_bytes: &[u8], points: usize) -> Result<Option<StrengthCurve>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let frame_dt_s = portrait.meta().sample_dt_s as f64;
    let Some(&(e, [lo, hi])) = scene.ranged().first() else {
        return Ok(None);
    };
    let (from, to) = (lo / 1.3, hi * 1.3);
    let strengths: Vec<f64> = (0..points).map(|i| from * (to / from).powf(i as f64 / (points - 1).max(1) as f64)).collect();
    let frames = 1 + (2.0 * scene.excitations[e].duration_s / frame_dt_s).round() as usize;
    let scripts =
        strengths.iter().map(|&s| Script { regime: Regime::Single, hits: vec![(1, e as u32)], strengths: vec![s as f32], mixes: Vec::new(), frames }).collect();
    let truth = prepare_scripts(scene, setup, frame_dt_s, scripts, Simulate::Parallel)?;
    let evaluations = MODES.iter().map(|&(blend, _)| score_with(&truth, portrait_bytes, blend)).collect::<Result<Vec<_>>>()?;
    let points = strengths.iter().enumerate().map(|(i, &s)| (s, [0, 1, 2, 3].map(|m| evaluations[m].results[i].relative_error))).collect();
    let mut levels: Vec<f64> = scene.excitations.iter().filter(|x| x.family == e).map(|x| x.scale).collect();
    levels.sort_by(f64::total_cmp);
    Ok(Some(StrengthCurve { excitation: scene.excitations[e].name.clone(), points, levels, range: (lo, hi) }))
}

impl StrengthCurve {
    /// SVG: relative error against strength (log axis) for each mode, the baked
    /// strengths marked, the range shaded.
    pub fn svg(&self) -> String {
        let colours = ["#d62728", "#1f77b4", "#9467bd", "#7f7f7f"];
        let (w, h, left, bottom, right) = (760.0, 380.0, 70.0, 45.0, 20.0);
        let (s0, s1) = (self.points.first().map_or(0.1, |p| p.0), self.points.last().map_or(10.0, |p| p.0));
        // Scaled to the strength-aware modes; strength 1, far above, is clipped at the top.
        let top = 1.2 * self.points.iter().flat_map(|p| p.1[..3].to_vec()).filter(|e| e.is_finite()).fold(0.01f64, f64::max).min(1.5);
        let x = |s: f64| left + (w - left - right) * (s / s0).ln() / (s1 / s0).ln();
        let y = |e: f64| (h - bottom) - (h - bottom - 20.0) * (e.min(top) / top);
        let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n");
        svg += &format!(
            "<rect x='{:.1}' y='20' width='{:.1}' height='{}' fill='#f2f2f2'/>\n",
            x(self.range.0),
            x(self.range.1) - x(self.range.0),
            h - bottom - 20.0
        );
        for &l in &self.levels {
            svg += &format!("<line x1='{0:.1}' y1='20' x2='{0:.1}' y2='{1}' stroke='#bbbbbb' stroke-dasharray='2 3'/>\n", x(l), h - bottom);
        }
        svg += &format!(
            "<line x1='{left}' y1='{0}' x2='{1}' y2='{0}' stroke='black'/><line x1='{left}' y1='20' x2='{left}' y2='{0}' stroke='black'/>\n",
            h - bottom,
            w - right
        );
        for k in 0..=4 {
            let e = top * k as f64 / 4.0;
            svg += &format!("<text x='{}' y='{:.1}' text-anchor='end'>{:.0}%</text>\n", left - 5.0, y(e) + 4.0, 100.0 * e);
        }
        for &l in &self.levels {
            svg += &format!("<text x='{:.1}' y='{}' text-anchor='middle'>{}</text>\n", x(l), h - bottom + 15.0, (l * 100.0).round() / 100.0);
        }
        svg += &format!(
            "<text x='{}' y='{}' text-anchor='middle'>strength (x the designed impulse, log scale; dotted: baked strengths, shaded: range)</text>\n",
            (w + left) / 2.0,
            h - 8.0
        );
        svg += &format!("<text x='18' y='{0}' transform='rotate(-90 18 {0})' text-anchor='middle'>rel. RMS error, one hit from rest</text>\n", h / 2.0);
        for (m, ((_, name), colour)) in MODES.iter().zip(colours).enumerate() {
            let line: Vec<String> = self.points.iter().map(|(s, e)| format!("{:.1},{:.1}", x(*s), y(e[m]))).collect();
            svg += &format!("<polyline fill='none' stroke='{colour}' stroke-width='2' points='{}'/>\n", line.join(" "));
            svg += &format!("<text x='{}' y='{}' fill='{colour}'>{name}</text>\n", left + 15.0, 35.0 + 15.0 * m as f64);
        }
        svg += &format!("<text x='{}' y='35' fill='#444' text-anchor='end'>{}</text>\n", w - right - 5.0, self.excitation);
        svg + "</svg>\n"
    }

    /// The curve as a Markdown table.
    pub fn markdown(&self) -> String {
        let mut s = format!("| strength | {} | {} | {} | {} |\n| --- | --- | --- | --- | --- |\n", MODES[0].1, MODES[1].1, MODES[2].1, MODES[3].1);
        for (strength, e) in &self.points {
            s += &format!("| {strength:.3} | {:.1}% | {:.1}% | {:.1}% | {:.1}% |\n", 100.0 * e[0], 100.0 * e[1], 100.0 * e[2], 100.0 * e[3]);
        }
        s
    }
}
