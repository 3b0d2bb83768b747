//! `quaver eval --sweep`: portraits of the same walks with one knob turned (r, library
//! size, quantisation, λ), scored on the same truth, next to the run-time baselines, as
//! a table, a CSV and a plot of error against run time.

use std::path::Path;

use super::baselines::{linear_modal_baseline, reduced_simulation_baseline};
use crate::aligned::AlignedBytes;
use crate::error::Result;
use crate::eval::Truth;
use crate::eval::{score, Evaluation};
use crate::scene::Scene;

/// Every variant of `bake::standard_variants` for the bake of `scene` whose checkpoints
/// sit beside `portrait_path`, then the two baselines. A variant whose library lacks an
/// excitation is reported through `log` and left out.
pub fn run(truth: &Truth, scene: &Scene, base_dir: &Path, portrait_path: &Path, baked_r: usize, log: &mut dyn FnMut(&str)) -> Result<Vec<SweepPoint>> {
    let setup = scene.build(base_dir)?;
    let variants = crate::bake::standard_variants(scene, baked_r);
    let sweep = crate::bake::variants(scene, setup.clone(), portrait_path, &variants)?;
    let mut points = Vec::new();
    for (variant, bytes) in sweep.portraits {
        match bytes {
            Ok(b) => points.push(SweepPoint::of(&variant.label, &score(truth, &AlignedBytes::new(&b))?, b.len())),
            Err(e) => log(&format!("sweep {}: skipped ({e})", variant.label)),
        }
    }
    points.push(linear_modal_baseline(truth, scene, &setup, baked_r)?);
    log(&format!("running the reduced nonlinear simulation baseline (r = {}) ...", sweep.basis.modes.len()));
    points.push(reduced_simulation_baseline(truth, scene, &setup, &sweep.basis.modes)?);
    Ok(points)
}

/// Writes sweep.md, sweep.csv and error_vs_runtime.svg into `dir`.
pub fn write(points: &[SweepPoint], simulator_ms_per_frame: f64, dir: &Path) -> Result<()> {
    let files = [
        ("sweep.md", sweep_markdown(points, simulator_ms_per_frame)),
        ("sweep.csv", sweep_csv(points, simulator_ms_per_frame)),
        ("error_vs_runtime.svg", error_vs_runtime_svg(points, simulator_ms_per_frame)),
    ];
    for (name, text) in files {
        crate::error::write(&dir.join(name), text)?;
    }
    Ok(())
}

/// One point of a sweep: a portrait variant's error next to its run time.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub label: String,
    pub mean_error: f64,
    /// Each script's relative error, in the order of the truth's scripts.
    pub script_errors: Vec<f64>,
    pub player_ns_per_frame: f64,
    pub reconstruction_ns_per_frame: f64,
    pub portrait_bytes: usize,
    pub r: usize,
}

impl SweepPoint {
    pub fn of(label: &str, evaluation: &Evaluation, bytes: usize) -> Self {
        Self {
            label: label.to_string(),
            mean_error: evaluation.mean_error(),
            script_errors: evaluation.results.iter().map(|r| r.relative_error).collect(),
            player_ns_per_frame: evaluation.timings.player_ns_per_frame,
            reconstruction_ns_per_frame: evaluation.timings.reconstruction_ns_per_frame,
            portrait_bytes: bytes,
            r: evaluation.r,
        }
    }
}

pub fn sweep_markdown(points: &[SweepPoint], simulator_ms_per_frame: f64) -> String {
    let mut s =
        String::from("| variant | r | mean rel. error | player ns/frame | reconstruction ns/frame | portrait bytes |\n| --- | --- | --- | --- | --- | --- |\n");
    for p in points {
        s += &format!(
            "| {} | {} | {:.1}% | {:.0} | {:.0} | {} |\n",
            p.label,
            p.r,
            100.0 * p.mean_error,
            p.player_ns_per_frame,
            p.reconstruction_ns_per_frame,
            p.portrait_bytes
        );
    }
    s += &format!("| full simulator | - | 0 (reference) | {:.0} | - | - |\n", simulator_ms_per_frame * 1e6);
    s
}

pub fn sweep_csv(points: &[SweepPoint], simulator_ms_per_frame: f64) -> String {
    let mut s = String::from("variant,r,mean_relative_error,player_ns_per_frame,reconstruction_ns_per_frame,portrait_bytes\n");
    for p in points {
        s += &format!("{},{},{:.6},{:.1},{:.1},{}\n", p.label, p.r, p.mean_error, p.player_ns_per_frame, p.reconstruction_ns_per_frame, p.portrait_bytes);
    }
    s + &format!("full simulator,,0,{:.1},,\n", simulator_ms_per_frame * 1e6)
}

/// Error against run time per frame (log scale), every variant and the simulator.
pub fn error_vs_runtime_svg(points: &[SweepPoint], simulator_ms_per_frame: f64) -> String {
    let (w, h, left, bottom) = (760.0, 400.0, 70.0, 45.0);
    let sim_ns = simulator_ms_per_frame * 1e6;
    let total = |p: &SweepPoint| (p.player_ns_per_frame + p.reconstruction_ns_per_frame).max(1.0);
    let lo = points.iter().map(total).fold(sim_ns, f64::min).log10().floor();
    let hi = sim_ns.max(10.0).log10().ceil().max(lo + 1.0);
    let top = points.iter().map(|p| p.mean_error).filter(|e| e.is_finite()).fold(0.05f64, f64::max) * 1.1;
    let x = |ns: f64| left + (w - left - 30.0) * (ns.log10() - lo) / (hi - lo);
    let y = |e: f64| (h - bottom) - (h - bottom - 20.0) * (e.min(top) / top);
    let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' fill='white'/>\n");
    svg += &format!(
        "<line x1='{left}' y1='{}' x2='{}' y2='{}' stroke='black'/><line x1='{left}' y1='20' x2='{left}' y2='{}' stroke='black'/>\n",
        h - bottom,
        w - 30.0,
        h - bottom,
        h - bottom
    );
    let mut decade = lo;
    while decade <= hi {
        let ns = 10f64.powf(decade);
        svg += &format!("<text x='{}' y='{}' text-anchor='middle'>1e{}</text>\n", x(ns), h - bottom + 15.0, decade as i32);
        decade += 1.0;
    }
    for k in 0..=4 {
        let e = top * k as f64 / 4.0;
        svg += &format!("<text x='{}' y='{}' text-anchor='end'>{:.0}%</text>\n", left - 5.0, y(e) + 4.0, 100.0 * e);
    }
    svg += &format!("<text x='{}' y='{}' text-anchor='middle'>run time per frame (ns, log scale)</text>\n", (w + left) / 2.0, h - 8.0);
    svg += &format!("<text x='18' y='{}' transform='rotate(-90 18 {})' text-anchor='middle'>mean relative error</text>\n", h / 2.0, h / 2.0);
    for p in points {
        let (px, py) = (x(total(p)), y(p.mean_error));
        svg += &format!("<circle cx='{px:.1}' cy='{py:.1}' r='4' fill='#1f77b4'/><text x='{:.1}' y='{:.1}'>{}</text>\n", px + 6.0, py - 4.0, p.label);
    }
    svg += &format!(
        "<circle cx='{:.1}' cy='{:.1}' r='5' fill='#d62728'/><text x='{:.1}' y='{:.1}' text-anchor='end'>full simulator</text>\n",
        x(sim_ns),
        y(0.0),
        x(sim_ns) - 6.0,
        y(0.0) - 6.0
    );
    svg + "</svg>\n"
}
