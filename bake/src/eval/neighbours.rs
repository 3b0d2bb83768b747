//! What a palette hit gains from the entries baked beside it: the held-out scripts played
//! with `excite` (an entry with other strengths of its family, or other weights of its
//! mix, weighs their IRFs too) and with `excite_own` (the entry's own IRFs alone), per
//! regime, next to the one-frame-late yardstick, with each excite call's p50.

use quaver::{Blend, Portrait};

use super::playback::play_timing_hits;
use super::score::{percentile, score_with, Evaluation};
use super::script::Regime;
use super::truth::Truth;
use crate::error::{Error, Result};
use crate::scene::Scene;

/// One regime's row: mean relative errors, the yardstick, and excite p50s (ns).
#[derive(Clone, Debug)]
pub struct NeighboursRow {
    pub regime: Regime,
    pub scripts: usize,
    pub with_neighbours: f64,
    pub own_alone: f64,
    pub yardstick: f64,
    pub excite_ns: (f64, f64),
}

/// The study over `truth`, whose `evaluation` (played with `excite`) the caller has;
/// `None` when no entry of `scene` has neighbours (no strength families, no mix levels).
pub fn neighbours_study(scene: &Scene, truth: &Truth, evaluation: &Evaluation, portrait_bytes: &[u8]) -> Result<Option<Vec<NeighboursRow>>> {
    if !scene.has_neighbours() {
        return Ok(None);
    }
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let own = score_with(truth, portrait_bytes, Some(Blend::Nearest))?;
    let mut rows = Vec::new();
    for regime in Regime::ALL {
        let of_regime = truth.scripts_of(regime);
        if of_regime.is_empty() {
            continue;
        }
        let (mut with, mut alone) = (Vec::new(), Vec::new());
        for &i in &of_regime {
            play_timing_hits(portrait, &truth.scripts[i], truth.frame_dt_s as f32, None, &mut with, |_, _| Ok(()))?;
            play_timing_hits(portrait, &truth.scripts[i], truth.frame_dt_s as f32, Some(Blend::Nearest), &mut alone, |_, _| Ok(()))?;
        }
        let p50 = |hits: &[(u32, f64)]| 1e9 * percentile(&mut hits.iter().map(|h| h.1).collect::<Vec<_>>(), 0.5);
        rows.push(NeighboursRow {
            regime,
            scripts: of_regime.len(),
            with_neighbours: truth.regime_mean(regime, |i| evaluation.results[i].relative_error),
            own_alone: truth.regime_mean(regime, |i| own.results[i].relative_error),
            yardstick: truth.regime_mean(regime, |i| truth.yardstick[i]),
            excite_ns: (p50(&with), p50(&alone)),
        });
    }
    Ok(Some(rows))
}

/// The study as Markdown.
pub fn markdown(rows: &[NeighboursRow]) -> String {
    let mut s = String::from(
        "| regime | scripts | with the neighbours' IRFs (excite) | the entry's own alone (excite_own) | yardstick | with / alone | excite p50 (with) | p50 (alone) |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.2}x | {:.0} ns | {:.0} ns |\n",
            r.regime.name(),
            r.scripts,
            100.0 * r.with_neighbours,
            100.0 * r.own_alone,
            100.0 * r.yardstick,
            r.with_neighbours / r.own_alone,
            r.excite_ns.0,
            r.excite_ns.1
        );
    }
    s
}
