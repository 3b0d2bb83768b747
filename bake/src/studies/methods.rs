//! `quaver eval`'s methods.md and methods.svg: the error each run-time method buys per
//! microsecond, regime by regime, on the same held-out scripts. Playback with the
//! mismatch only faded (the portrait without `LTRN`), with it transported and the
//! entry's own IRFs (`excite_own`), as shipped (the neighbours' IRFs too); the system
//! linearised at rest in r modes, stepped as the simulator steps; the FEM itself
//! restricted to the portrait's basis, every element every Newton iteration (the most a
//! reduced nonlinear model in this basis can give); the same model with its forces from
//! a few cubature tets (`sim::cubature`, trained on the library's samples), alone and
//! switched on by a hit on a moving body until the body is back at rest (what a player
//! section would run: playback at rest and for hits from rest, the model in bursts); and
//! the full simulator, on time (error 0) and one frame late (the yardstick). The models'
//! µs per frame add the portrait's reconstruction to their own step.

use std::path::Path;

use quaver::Blend;

use super::baselines::{cubature_baseline, linear_modal_baseline, reduced_simulation_baseline, Models, Switch};
use crate::aligned::AlignedBytes;
use crate::error::{Error, Result};
use crate::eval::{score_with, Evaluation, Regime, Truth};
use crate::scene::{Scene, Setup};
use crate::sim::FemSimulator;

/// One run-time method: its mean relative error per regime (in `Regime::ALL` order, NaN
/// where the truth has no script of it) and its time per frame, hits included.
#[derive(Clone, Debug)]
pub struct Method {
    pub label: String,
    pub errors: [f64; 3],
    pub us_per_frame: f64,
}

impl Method {
    fn new(label: impl Into<String>, truth: &Truth, script_errors: &[f64], us_per_frame: f64) -> Self {
        let errors = Regime::ALL.map(|regime| truth.regime_mean(regime, |i| script_errors[i]));
        Self { label: label.into(), errors, us_per_frame }
    }

    fn played(label: &str, truth: &Truth, evaluation: &Evaluation) -> Self {
        let errors: Vec<f64> = evaluation.results.iter().map(|r| r.relative_error).collect();
        let t = &evaluation.timings;
        Self::new(label, truth, &errors, 1e-3 * (t.player_ns_per_frame + t.reconstruction_ns_per_frame))
    }
}

/// The reduced models of the portrait at `portrait_path`, trained once for the studies of
/// one `quaver eval`: they need the basis over the simulation mesh, made again from the
/// bake's checkpoints beside the portrait; without them `None`, and `log` says why.
pub fn train_models(
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    portrait_path: &Path,
    portrait_bytes: &[u8],
    log: &mut dyn FnMut(&str),
) -> Result<Option<Models>> {
    let portrait = quaver::Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let sweep = match crate::bake::variants(scene, setup.clone(), portrait_path, &[]) {
        Ok(sweep) => sweep,
        Err(e @ Error::MissingWalks { .. }) => {
            log(&format!("methods: the reduced models left out ({e})"));
            return Ok(None);
        }
        Err(e) => return Err(e),
    };
    let poses = library_poses(&portrait, CUBATURE_POSES);
    let models = Models::train(&setup.simulator, sweep.basis.modes, &poses, &rest_states(&portrait), &CUBATURE_TETS_PER_MODE);
    for c in &models.cubatures {
        log(&format!(
            "cubature: {} tets (at most {}) miss {:.2}% of the reduced forces on {} library poses ({:.1} s to choose), {} contact vertices",
            c.model.tet_count(),
            c.max_tets,
            100.0 * c.training_error,
            models.poses,
            c.training_s,
            c.model.contact_count()
        ));
    }
    Ok(Some(models))
}

/// Every method on the scripts of `truth`; `evaluation` is the portrait's own (as
/// shipped). Without `models` the reduced models are left out.
pub fn methods_study(
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    truth: &Truth,
    evaluation: &Evaluation,
    portrait_bytes: &[u8],
    models: Option<&Models>,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<Method>> {
    let portrait = quaver::Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let mut methods = Vec::new();
    if portrait.transport(0).is_some() {
        let faded = AlignedBytes::new(&crate::pack::without_section(portrait_bytes, quaver::sections::transport::TAG));
        methods.push(Method::played("playback, mismatch faded (no LTRN)", truth, &score_with(truth, &faded, Some(Blend::Nearest))?));
    }
    if scene.has_neighbours() {
        methods.push(Method::played("playback, own IRFs, transported (excite_own)", truth, &score_with(truth, portrait_bytes, Some(Blend::Nearest))?));
    }
    methods.push(Method::played("playback as shipped (excite)", truth, evaluation));
    let r = portrait.reduced_dim();
    let reconstruction_us = 1e-3 * evaluation.timings.reconstruction_ns_per_frame;
    let point = linear_modal_baseline(truth, scene, setup, r)?;
    methods.push(Method::new(format!("linear modes at rest, r = {r}"), truth, &point.script_errors, 1e-3 * point.player_ns_per_frame + reconstruction_us));
    if let Some(models) = models {
        log(&format!("running the reduced nonlinear simulation (r = {}, every element) on the same scripts ...", models.modes.len()));
        let point = reduced_simulation_baseline(truth, scene, setup, &models.modes)?;
        let label = format!("FEM in the portrait's basis, r = {}, every element", models.modes.len());
        methods.push(Method::new(label, truth, &point.script_errors, 1e-3 * point.player_ns_per_frame + reconstruction_us));
        methods.extend(model_methods(scene, setup, truth, portrait_bytes, models, reconstruction_us, log)?);
    }
    let simulator_us = 1e3 * truth.simulator_ms_per_frame;
    methods.push(Method::new("full simulator one frame late (yardstick)", truth, &truth.yardstick, simulator_us));
    methods.push(Method::new("full simulator", truth, &vec![0.0; truth.scripts.len()], simulator_us));
    Ok(methods)
}

/// The same table for hits with no IRF of their own (strengths or mixes between the baked
/// ones, `truth` simulated with their impulses): `playbacks` (the blends, each labelled),
/// then the cubature models alone and switched, then the yardstick.
pub fn between_study(
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    truth: &Truth,
    playbacks: &[(&str, &Evaluation)],
    portrait_bytes: &[u8],
    models: &Models,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<Method>> {
    let mut methods: Vec<Method> = playbacks.iter().map(|(label, evaluation)| Method::played(label, truth, evaluation)).collect();
    let reconstruction_us = playbacks.first().map_or(0.0, |(_, e)| 1e-3 * e.timings.reconstruction_ns_per_frame);
    methods.extend(model_methods(scene, setup, truth, portrait_bytes, models, reconstruction_us, log)?);
    methods.push(Method::new("full simulator one frame late (yardstick)", truth, &truth.yardstick, 1e3 * truth.simulator_ms_per_frame));
    Ok(methods)
}

/// Each cubature model of `models` on `truth`, alone and switched beside playback.
fn model_methods(
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    truth: &Truth,
    portrait_bytes: &[u8],
    models: &Models,
    reconstruction_us: f64,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<Method>> {
    let mut methods = Vec::new();
    for cubature in &models.cubatures {
        let tets = cubature.model.tet_count();
        for switch in [Switch::Always, Switch::Switched] {
            // A model that fails a step (its matrix indefinite, its state not finite) is a
            // measured result, not the end of the evaluation.
            let run = match cubature_baseline(truth, scene, setup, portrait_bytes, models, cubature, switch) {
                Ok(run) => run,
                Err(e @ Error::Simulation { .. }) => {
                    log(&format!("cubature, {tets} tets, {switch:?}: left out, it failed: {e}"));
                    continue;
                }
                Err(e) => return Err(e),
            };
            log(&format!("cubature, {tets} tets, {switch:?}: {:.1} iterations a step", run.iterations_per_step));
            let label = match switch {
                Switch::Always => format!("FEM in the basis, {tets} cubature tets"),
                Switch::Switched => format!(
                    "playback, that model from a hit it has no IRF for or on a moving body until rest ({:.0} µs a frame while on, {:.0}% of frames)",
                    run.while_on_us,
                    100.0 * run.share_on
                ),
            };
            methods.push(Method::new(label, truth, &run.point.script_errors, 1e-3 * run.point.player_ns_per_frame + reconstruction_us));
        }
    }
    Ok(methods)
}

/// Training poses of the cubature: the library's own samples (every IRF's, evenly strided
/// over the whole library), never the held-out scripts.
const CUBATURE_POSES: usize = 240;

/// The cubature models measured: at most this many tets per reduced coordinate.
const CUBATURE_TETS_PER_MODE: [usize; 2] = [4, 16];

/// About `count` states of the portrait's library in q, evenly strided over its samples.
fn library_poses(portrait: &quaver::Portrait<'_>, count: usize) -> Vec<Vec<f64>> {
    let r = portrait.reduced_dim();
    let irfs = portrait.meta().irf_count;
    let samples: Vec<(u32, u32)> = (0..irfs).flat_map(|j| (0..portrait.irf(j).map_or(0, |irf| irf.sample_count)).map(move |s| (j, s))).collect();
    let stride = samples.len().div_ceil(count.max(1)).max(1);
    let mut q = vec![0.0f32; r];
    let mut poses = Vec::new();
    for &(j, s) in samples.iter().step_by(stride) {
        if portrait.sample(j, s, false, &mut q) {
            poses.push(q.iter().map(|&x| f64::from(x)).collect());
        }
    }
    poses
}

/// Each force's rest state in q.
fn rest_states(portrait: &quaver::Portrait<'_>) -> Vec<Vec<f64>> {
    (0..portrait.meta().force_count).filter_map(|k| portrait.force_rest(k)).map(|q| q.iter().map(|&x| f64::from(x)).collect()).collect()
}

/// The study as Markdown: a row per method, a column per regime, then µs per frame and
/// the dense error each µs buys next to the shipped playback's.
pub fn markdown(methods: &[Method]) -> String {
    let mut s = String::from("| method | µs / frame |");
    for regime in Regime::ALL {
        s += &format!(" {} |", regime.name());
    }
    s += "\n| --- | --- | --- | --- | --- |\n";
    for m in methods {
        s += &format!("| {} | {} |", m.label, us(m.us_per_frame));
        for e in m.errors {
            s += &if e.is_finite() { format!(" {:.1}% |", 100.0 * e) } else { " - |".into() };
        }
        s += "\n";
    }
    s
}

fn us(value: f64) -> String {
    if value >= 100.0 {
        format!("{value:.0}")
    } else {
        format!("{value:.2}")
    }
}

/// Error against run time per frame (log scale), one panel per regime, every method a
/// labelled point.
pub fn svg(methods: &[Method]) -> String {
    let (panel_w, h, left, bottom, top_margin) = (330.0, 380.0, 55.0, 45.0, 30.0);
    let w = 3.0 * panel_w;
    let legend_h = 20.0 + 14.0 * methods.len() as f64;
    let lo = methods.iter().map(|m| m.us_per_frame.max(1e-3)).fold(f64::INFINITY, f64::min).log10().floor();
    let hi = methods.iter().map(|m| m.us_per_frame.max(1e-3)).fold(0.0, f64::max).log10().ceil().max(lo + 1.0);
    let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{}' font-family='sans-serif' font-size='10'>\n<rect width='100%' height='100%' fill='white'/>\n", h + legend_h);
    for (k, regime) in Regime::ALL.into_iter().enumerate() {
        let x0 = k as f64 * panel_w + left;
        let x1 = (k + 1) as f64 * panel_w - 15.0;
        // Up to the largest error under 100% (a method off by more than the motion itself
        // sits on the top edge, its error written beside it).
        let top = methods.iter().map(|m| m.errors[k]).filter(|e| e.is_finite() && *e <= 1.0).fold(0.01f64, f64::max) * 1.15;
        let x = |value: f64| x0 + (x1 - x0) * (value.max(1e-3).log10() - lo) / (hi - lo);
        let y = |e: f64| (h - bottom) - (h - bottom - top_margin) * (e.min(top) / top);
        svg += &format!("<text x='{}' y='16' text-anchor='middle' font-size='12'>{}</text>\n", (x0 + x1) / 2.0, escape(regime.name()));
        svg += &format!(
            "<line x1='{x0}' y1='{b}' x2='{x1}' y2='{b}' stroke='black'/><line x1='{x0}' y1='{top_margin}' x2='{x0}' y2='{b}' stroke='black'/>\n",
            b = h - bottom
        );
        let mut decade = lo;
        while decade <= hi {
            svg += &format!("<text x='{:.1}' y='{}' text-anchor='middle'>1e{}</text>\n", x(10f64.powf(decade)), h - bottom + 14.0, decade as i32);
            decade += 1.0;
        }
        for tick in 0..=4 {
            let e = top * f64::from(tick) / 4.0;
            svg += &format!("<text x='{}' y='{:.1}' text-anchor='end'>{:.0}%</text>\n", x0 - 4.0, y(e) + 3.0, 100.0 * e);
        }
        svg += &format!("<text x='{}' y='{}' text-anchor='middle'>µs per frame (log scale)</text>\n", (x0 + x1) / 2.0, h - 12.0);
        for (i, m) in methods.iter().enumerate() {
            let e = m.errors[k];
            if !e.is_finite() {
                continue;
            }
            let (px, py) = (x(m.us_per_frame), y(e));
            svg += &format!(
                "<circle cx='{px:.1}' cy='{py:.1}' r='4' fill='{}'/><text x='{:.1}' y='{:.1}' text-anchor='{}'>{}</text>\n",
                COLOURS[i % COLOURS.len()],
                if px > x1 - 60.0 { px - 6.0 } else { px + 6.0 },
                py - 5.0,
                if px > x1 - 60.0 { "end" } else { "start" },
                if e > top { format!("{} ({:.0}%)", i + 1, 100.0 * e) } else { (i + 1).to_string() }
            );
        }
    }
    for (i, m) in methods.iter().enumerate() {
        // One a line: the labels of the switched models run long.
        let (lx, ly) = (left, h + 16.0 + 14.0 * i as f64);
        svg += &format!(
            "<circle cx='{lx}' cy='{}' r='4' fill='{}'/><text x='{}' y='{ly}'>{}: {}</text>\n",
            ly - 3.5,
            COLOURS[i % COLOURS.len()],
            lx + 8.0,
            i + 1,
            escape(&m.label)
        );
    }
    svg + "</svg>\n"
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

const COLOURS: [&str; 12] =
    ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#d62728", "#17becf", "#bcbd22", "#393b79", "#637939"];

#[cfg(test)]
mod tests {
    use super::*;

    /// The plot is well-formed XML however the labels read (the regimes' names hold
    /// "<<"): every '<' opens a tag.
    #[test]
    fn the_plot_escapes_its_labels() {
        let methods = [
            Method { label: "a < b & c".into(), errors: [0.01, 0.02, 0.3], us_per_frame: 2.0 },
            Method { label: "far off".into(), errors: [1.6, f64::NAN, 0.5], us_per_frame: 7000.0 },
        ];
        let svg = svg(&methods);
        for (at, _) in svg.match_indices('<') {
            let next = svg[at + 1..].chars().next().unwrap();
            assert!(next.is_ascii_alphabetic() || next == '/', "a bare '<' at {at}: {}", &svg[at..(at + 30).min(svg.len())]);
        }
        assert!(svg.contains("2 (160%)") && svg.contains("a &lt; b &amp; c"));
    }
}
