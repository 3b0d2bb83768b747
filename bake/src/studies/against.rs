//! `quaver eval --against OTHER.qvp`: a second portrait of the same scene played through
//! the same held-out scripts, so what a preview bake (or any cheaper portrait) costs is
//! read off one table, regime by regime, without simulating the scripts twice.

use crate::error::{Error, Result};
use crate::eval::{score, Evaluation, Regime, Truth};

/// One regime's mean relative error in both portraits.
#[derive(Clone, Debug)]
pub struct Row {
    pub regime: Regime,
    pub scripts: usize,
    pub portrait: f64,
    pub against: f64,
}

/// Checks that `against_bytes` (named `name` in errors) is a portrait sampled every
/// `frame_dt_s`, as the one the truth is prepared for, so the two play the same frames;
/// `quaver eval` checks before it simulates the truth, so a wrong file costs nothing.
pub fn check(name: &str, against_bytes: &[u8], frame_dt_s: f64) -> Result<()> {
    let portrait = quaver::Portrait::open(against_bytes).map_err(|s| Error::player(name, s))?;
    let dt = portrait.meta().sample_dt_s as f64;
    if (dt - frame_dt_s).abs() > 1e-9 * frame_dt_s {
        return Err(Error::Mismatch(format!(
            "{name} samples every {dt} s, the evaluated portrait every {frame_dt_s} s: they must share the scene's sample step to play the same frames"
        )));
    }
    Ok(())
}

/// Scores `against_bytes` on `truth` and pairs it with `evaluation` (the portrait the
/// truth was prepared for) regime by regime.
pub fn compare(truth: &Truth, evaluation: &Evaluation, against_bytes: &[u8]) -> Result<Vec<Row>> {
    check("--against portrait", against_bytes, truth.frame_dt_s)?;
    let other = score(truth, against_bytes)?;
    Ok(Regime::ALL
        .iter()
        .filter_map(|&regime| {
            let scripts = evaluation.results.iter().filter(|r| r.regime == regime).count();
            (scripts > 0).then(|| Row { regime, scripts, portrait: evaluation.regime_error(regime), against: other.regime_error(regime) })
        })
        .collect())
}

/// The comparison as Markdown, the two portraits named by `names`.
pub fn markdown(rows: &[Row], names: [&str; 2]) -> String {
    use std::fmt::Write;
    let mut s = format!("| regime | scripts | {} | {} | difference |\n| --- | --- | --- | --- | --- |\n", names[0], names[1]);
    for row in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2}% | {:.2}% | {:+.2} points ({:.2}x) |",
            row.regime.name(),
            row.scripts,
            100.0 * row.portrait,
            100.0 * row.against,
            100.0 * (row.against - row.portrait),
            row.against / row.portrait.max(1e-300)
        );
    }
    s
}
