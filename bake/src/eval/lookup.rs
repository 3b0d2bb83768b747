//! What the lookup index (`LKIX`) does on the held-out scripts: per regime, how many
//! hits its trees answered, and excite time p50 / p99 with the index next to the scan
//! of the same portrait without it, in the same run.

use quaver::Portrait;

use super::playback::play_timing_hits;
use super::score::percentile;
use super::script::{Regime, Script};
use crate::aligned::AlignedBytes;
use crate::error::{Error, Result};

/// One regime's lookups.
#[derive(Clone, Debug)]
pub struct LookupRow {
    pub regime: Regime,
    pub hits: usize,
    /// Hits whose excitation has a tree (the rest were scanned).
    pub tree_hits: usize,
    pub index_ns: (f64, f64),
    pub scan_ns: (f64, f64),
}

/// The lookups of `scripts` played at `frame_dt_s`; `None` when the portrait has no index.
pub fn lookup_study(scripts: &[Script], frame_dt_s: f64, portrait_bytes: &[u8]) -> Result<Option<Vec<LookupRow>>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let Some(index) = portrait.lookup_index() else { return Ok(None) };
    let scan_bytes = AlignedBytes::new(&crate::pack::without_section(portrait_bytes, quaver::sections::lookup_index::TAG));
    let scan = Portrait::open(&scan_bytes).map_err(|s| Error::player("portrait without its index", s))?;
    let mut rows = Vec::new();
    for regime in Regime::ALL {
        let (mut with, mut without) = (Vec::new(), Vec::new());
        for script in scripts.iter().filter(|s| s.regime == regime) {
            play_timing_hits(portrait, script, frame_dt_s as f32, None, &mut with, |_, _| Ok(()))?;
            play_timing_hits(scan, script, frame_dt_s as f32, None, &mut without, |_, _| Ok(()))?;
        }
        if with.is_empty() {
            continue;
        }
        let tree_hits = with.iter().filter(|(e, _)| index.tree(*e).is_some()).count();
        let ns = |hits: &[(u32, f64)]| -> (f64, f64) {
            let mut t: Vec<f64> = hits.iter().map(|h| 1e9 * h.1).collect();
            (percentile(&mut t, 0.5), percentile(&mut t, 0.99))
        };
        rows.push(LookupRow { regime, hits: with.len(), tree_hits, index_ns: ns(&with), scan_ns: ns(&without) });
    }
    Ok(Some(rows))
}

/// The study as Markdown.
pub fn markdown(rows: &[LookupRow]) -> String {
    let mut s = String::from(
        "| regime | hits | answered by a tree | excite p50 (index) | p99 | excite p50 (scan) | p99 |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {:.0} ns | {:.0} ns | {:.0} ns | {:.0} ns |\n",
            r.regime.name(),
            r.hits,
            r.tree_hits,
            r.index_ns.0,
            r.index_ns.1,
            r.scan_ns.0,
            r.scan_ns.1
        );
    }
    s
}
