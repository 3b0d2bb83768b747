//! `quaver budget`: error against bake budget. The scene is baked once at the largest
//! budget (resumable, like any bake); each smaller budget is the portrait a bake of that
//! many walks would make — the hits from rest and the first n walks, its own basis, its
//! own τ_c and λ tuning (no radiance transfer: it does not change the motion) — so every
//! point is scored on the same held-out scripts without resimulating anything.

use std::path::Path;
use std::time::Instant;

use crate::aligned::AlignedBytes;
use crate::bake::{bake, variants, BakeOptions, Variant};
use crate::error::{Error, Result};
use crate::eval::score;
use crate::eval::Regime;
use crate::sample::checkpoint_dir;
use crate::scene::Scene;

/// One budget: what it cost and how well it plays.
#[derive(Clone, Debug)]
pub struct BudgetPoint {
    pub walks: usize,
    /// Steps simulated by its runs (hits from rest and walks).
    pub steps: usize,
    /// What a bake of this budget takes here: its share of the sampling at the
    /// measured throughput, plus setup, reduction, tabulation and packing, timed.
    pub bake_seconds: f64,
    pub portrait_bytes: usize,
    pub irfs: usize,
    /// The lookup parameters its tuning chose: τ_c (s) and λ (1/s).
    pub tau_c_s: f64,
    pub lambda_per_s: f64,
    /// Mean relative error per regime (single, sparse, dense) and over all scripts.
    pub errors: [f64; 3],
    pub mean_error: f64,
    /// The dense scripts' error over their one-frame-late yardstick.
    pub dense_over_yardstick: f64,
}

/// Links (or, across file systems, copies) every run checkpoint beside the bake `from`
/// into the checkpoint directory of `portrait`, but for those already there; how many.
/// Runs of another scene or body come along but are never read: their key differs, and
/// the bake simulates those runs itself. Checkpoints are only ever replaced by a rename,
/// never written in place, so a link shares nothing a later bake changes.
fn reuse_runs(from: &Path, portrait: &Path) -> Result<usize> {
    let (source, target) = (checkpoint_dir(from), checkpoint_dir(portrait));
    crate::error::create_dir_all(&target)?;
    let mut added = 0;
    for entry in std::fs::read_dir(&source).map_err(|e| Error::io(&source, e))? {
        let path = entry.map_err(|e| Error::io(&source, e))?.path();
        let (Some(name), Some("bin")) = (path.file_name(), path.extension().and_then(|e| e.to_str())) else { continue };
        let to = target.join(name);
        if to.exists() {
            continue;
        }
        std::fs::hard_link(&path, &to).or_else(|_| std::fs::copy(&path, &to).map(|_| ())).map_err(|e| Error::io(&to, e))?;
        added += 1;
    }
    Ok(added)
}

/// Bakes `scene` at `max(budgets)` walks into `dir/budget.qvp` and scores every budget.
/// `from`: a bake of the scene already made (its output path), whose finished runs the
/// budget's bake takes instead of simulating them again.
pub fn run(
    scene: &Scene,
    base_dir: &Path,
    dir: &Path,
    budgets: &[usize],
    scripts: usize,
    from: Option<&Path>,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<BudgetPoint>> {
    let most = budgets.iter().copied().max().filter(|&m| m > 0).ok_or_else(|| Error::Mismatch("budget: no positive walk counts".into()))?;
    let mut big = scene.clone();
    big.sampling.walks = most;
    crate::error::create_dir_all(dir)?;
    let portrait = dir.join("budget.qvp");
    if let Some(from) = from {
        let added = reuse_runs(from, &portrait)?;
        log(&format!("budget: took {added} finished runs from {}", checkpoint_dir(from).display()));
    }
    log(&format!("budget: baking {most} walks into {} (rerun to resume) ...", portrait.display()));
    let report = bake(&big, base_dir, &portrait, BakeOptions::default())?;
    // The sampling throughput of the bake that simulated the walks, kept beside them so
    // that a resumed budget still knows it.
    let rate_path = dir.join("budget_throughput.txt");
    if report.effort_now.steps > 0 && report.seconds_sampling > 0.0 {
        crate::error::write(&rate_path, format!("{} steps in {} s\n", report.effort_now.steps, report.seconds_sampling))?;
    }
    let steps_per_second = std::fs::read_to_string(&rate_path).ok().and_then(|text| {
        let words: Vec<f64> = text.split_whitespace().filter_map(|w| w.parse().ok()).collect();
        (words.len() == 2 && words[1] > 0.0).then(|| words[0] / words[1])
    });
    match steps_per_second {
        Some(rate) => log(&format!("budget: sampling throughput {rate:.1} steps/s ({})", rate_path.display())),
        None => log("budget: every walk was resumed and no throughput was recorded: the points' sampling time is unknown, shown as 0"),
    }
    let setup = big.build(base_dir)?;
    let bytes = AlignedBytes::new(&crate::error::read(&portrait)?);
    let frame_dt = quaver::Portrait::open(&bytes).map_err(|s| Error::player(portrait.display().to_string(), s))?.meta().sample_dt_s as f64;
    log(&format!("budget: simulating {scripts} held-out scripts per regime ..."));
    let truth = crate::eval::prepare(&big, &setup, frame_dt, scripts)?;
    let mut points = Vec::new();
    let mut sorted: Vec<usize> = budgets.iter().copied().filter(|&w| w > 0).collect();
    sorted.sort_unstable();
    sorted.dedup();
    for walks in sorted {
        let variant = Variant { label: format!("walks={walks}"), r: None, walks, encoding: big.output.encoding(), lambda_scale: 1.0, as_baked: true };
        let started = Instant::now();
        let sweep = variants(&big, setup.clone(), &portrait, std::slice::from_ref(&variant))?;
        let fixed_seconds = started.elapsed().as_secs_f64();
        let Some((_, Ok(portrait_bytes))) = sweep.portraits.into_iter().next() else {
            log(&format!("budget: {walks} walks: skipped (the library lacks an excitation)"));
            continue;
        };
        let steps = crate::bake::budget_steps(&big, &setup, &portrait, walks);
        let aligned = AlignedBytes::new(&portrait_bytes);
        let evaluation = score(&truth, &aligned)?;
        let meta = quaver::Portrait::open(&aligned).map(|p| *p.meta()).map_err(|s| Error::player(format!("the {walks}-walk portrait"), s))?;
        let dense: Vec<_> = evaluation.results.iter().filter(|r| r.regime == Regime::Dense).collect();
        let dense_over_yardstick = dense.iter().map(|r| r.relative_error).sum::<f64>() / dense.iter().map(|r| r.yardstick).sum::<f64>().max(1e-12);
        let point = BudgetPoint {
            walks,
            steps,
            bake_seconds: fixed_seconds + steps_per_second.map_or(0.0, |rate| steps as f64 / rate),
            portrait_bytes: portrait_bytes.len(),
            irfs: meta.irf_count as usize,
            tau_c_s: meta.tau_c_s as f64,
            lambda_per_s: meta.lambda_per_s as f64,
            errors: [Regime::Single, Regime::Sparse, Regime::Dense].map(|r| evaluation.regime_error(r)),
            mean_error: evaluation.mean_error(),
            dense_over_yardstick,
        };
        log(&format!("budget: {}", row(&point)));
        points.push(point);
    }
    Ok(points)
}

fn row(p: &BudgetPoint) -> String {
    format!(
        "| {} | {} | {:.0} | {} | {} | {:.1} ms, {:.1}/s | {:.2}% | {:.2}% | {:.2}% | {:.2}% | {:.2}× |",
        p.walks,
        p.steps,
        p.bake_seconds,
        p.irfs,
        p.portrait_bytes,
        1e3 * p.tau_c_s,
        p.lambda_per_s,
        100.0 * p.errors[0],
        100.0 * p.errors[1],
        100.0 * p.errors[2],
        100.0 * p.mean_error,
        p.dense_over_yardstick
    )
}

pub fn markdown(points: &[BudgetPoint]) -> String {
    let mut s = String::from("| walks | steps | bake s | IRFs | portrait bytes | tuned τ_c, λ | single | sparse | dense | mean | dense / yardstick |\n");
    s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for p in points {
        s += &row(p);
        s.push('\n');
    }
    s
}

/// Error per regime (log scale) against portrait bytes (log scale), one line per
/// regime, each point labelled with its walks and bake time: bytes grow with the budget
/// exactly, where the timed bake seconds carry the machine's noise.
pub fn svg(points: &[BudgetPoint]) -> String {
    let (w, h, left, bottom) = (760.0, 420.0, 70.0, 45.0);
    let right = w - 90.0;
    let bytes = |p: &BudgetPoint| (p.portrait_bytes as f64).max(1.0);
    let lo = points.iter().map(bytes).fold(f64::INFINITY, f64::min).log10();
    let hi = points.iter().map(bytes).fold(f64::NEG_INFINITY, f64::max).log10().max(lo + 0.3);
    let (lo, hi) = (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo));
    let errors = points.iter().flat_map(|p| p.errors).filter(|e| e.is_finite() && *e > 0.0);
    let (elo, ehi) = errors.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), e| (a.min(e), b.max(e)));
    let (elo, ehi) = if elo.is_finite() { (elo.log10().floor(), ehi.log10().ceil().max(elo.log10().floor() + 1.0)) } else { (-3.0, 0.0) };
    let x = |b: f64| left + (right - left) * (b.log10() - lo) / (hi - lo);
    let y = |e: f64| (h - bottom) - (h - bottom - 20.0) * ((e.max(10f64.powf(elo)).log10() - elo) / (ehi - elo));
    let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' fill='white'/>\n");
    svg += &format!(
        "<line x1='{left}' y1='{b}' x2='{right}' y2='{b}' stroke='black'/><line x1='{left}' y1='20' x2='{left}' y2='{b}' stroke='black'/>\n",
        b = h - bottom
    );
    for p in points {
        svg += &format!("<text x='{:.1}' y='{}' text-anchor='middle'>{:.0}</text>\n", x(bytes(p)), h - bottom + 15.0, bytes(p) / 1e3);
    }
    let mut decade = elo;
    while decade <= ehi {
        let e = 10f64.powf(decade);
        svg += &format!("<text x='{}' y='{:.1}' text-anchor='end'>{}%</text>\n", left - 5.0, y(e) + 4.0, 100.0 * e);
        svg += &format!("<line x1='{left}' y1='{y:.1}' x2='{right}' y2='{y:.1}' stroke='#ddd'/>\n", y = y(e));
        decade += 1.0;
    }
    svg += &format!(
        "<text x='{}' y='{}' text-anchor='middle'>portrait kB (log scale); each point: walks baked, bake seconds</text>\n",
        (left + right) / 2.0,
        h - 8.0
    );
    svg += &format!("<text x='18' y='{m}' transform='rotate(-90 18 {m})' text-anchor='middle'>mean relative error (log scale)</text>\n", m = h / 2.0);
    for (k, (name, color)) in [("single", "#2ca02c"), ("sparse", "#1f77b4"), ("dense", "#d62728")].into_iter().enumerate() {
        let line: Vec<String> = points.iter().map(|p| format!("{:.1},{:.1}", x(bytes(p)), y(p.errors[k]))).collect();
        svg += &format!("<polyline points='{}' fill='none' stroke='{color}' stroke-width='2'/>\n", line.join(" "));
        for p in points {
            svg += &format!("<circle cx='{:.1}' cy='{:.1}' r='3.5' fill='{color}'/>\n", x(bytes(p)), y(p.errors[k]));
        }
        if let Some(p) = points.last() {
            svg += &format!("<text x='{:.1}' y='{:.1}' fill='{color}'>{name}</text>\n", x(bytes(p)) + 8.0, y(p.errors[k]) + 4.0);
        }
    }
    for (k, p) in points.iter().enumerate() {
        let label_y = 30 + 12 * (k % 2);
        svg += &format!("<text x='{:.1}' y='{label_y}' text-anchor='middle' fill='#555'>{} walks, {:.0} s</text>\n", x(bytes(p)), p.walks, p.bake_seconds);
    }
    svg + "</svg>\n"
}
