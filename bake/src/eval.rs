//! `quaver eval`: held-out interaction scripts run through the full simulator and through
//! the player, with the error measures of DESIGN.md (relative mass-weighted RMS error per
//! regime, the one-frame-late yardstick, pops) next to the run time of both.

use std::path::Path;
use std::time::Instant;

use nalgebra::Vector3;
use quaver::{Player, Portrait};

use crate::scene::Scene;
use crate::sim::{FemSimulator, Simulator};
use crate::synthetic::SplitMix;

/// How hits are spaced in a script.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// One hit from rest.
    Single,
    /// Hits with gaps ≥ T.
    Sparse,
    /// Hits with gaps ≪ T, rapid repeats included.
    Dense,
}

impl Regime {
    pub fn name(self) -> &'static str {
        match self {
            Regime::Single => "single hit from rest",
            Regime::Sparse => "sparse hits (gaps >= T)",
            Regime::Dense => "dense hits (gaps << T)",
        }
    }
}

/// A script: (frame, excitation) hits over `frames` frames.
#[derive(Clone, Debug)]
pub struct Script {
    pub regime: Regime,
    pub hits: Vec<(usize, u32)>,
    pub frames: usize,
}

/// Held-out scripts, seeded apart from the bake's walks.
pub fn scripts(scene: &Scene, frame_dt_s: f64, per_regime: usize, seed: u64) -> Vec<Script> {
    let mut rng = SplitMix(seed ^ 0xE7A1_0000_0000_0001);
    let e_count = scene.excitations.len() as u64;
    let t_max = scene.excitations.iter().map(|e| e.duration_s).fold(0.0, f64::max);
    let frames_of = |t: f64| (t / frame_dt_s).round() as usize;
    let mut out = Vec::new();
    for regime in [Regime::Single, Regime::Sparse, Regime::Dense] {
        for _ in 0..per_regime {
            let (count, gap_lo, gap_hi) = match regime {
                Regime::Single => (1, 0.0, 0.0),
                Regime::Sparse => (3, 1.0, 2.0),
                Regime::Dense => (6, 0.02, 0.25),
            };
            let mut hits = Vec::new();
            let mut frame = 1;
            for _ in 0..count {
                let e = (rng.next_u64() % e_count) as u32;
                hits.push((frame, e));
                frame += frames_of(t_max * rng.range(gap_lo, gap_hi)).max(if regime == Regime::Dense { 0 } else { 1 });
            }
            out.push(Script { regime, hits, frames: frame + frames_of(2.0 * t_max) });
        }
    }
    out
}

/// Per-script results.
#[derive(Clone, Debug)]
pub struct ScriptResult {
    pub regime: Regime,
    pub index: usize,
    /// Playback against the simulation: √(Σ‖Δp‖²_M / Σ‖p_sim − p_rest‖²_M).
    pub relative_error: f64,
    /// The same in metres: √(Σ‖Δp‖²_M / (frames · total mass)).
    pub rms_error_m: f64,
    /// The simulation against itself with every hit one frame (≥ 1/60 s) late.
    pub yardstick: f64,
    /// Largest frame-to-frame vertex jump of playback over that of the simulation.
    pub pop_ratio: f64,
    /// Mass-weighted RMS playback error of each frame, metres (for the plot).
    pub error_over_time: Vec<f64>,
    /// Mass-weighted RMS displacement of the simulation from rest at each frame, metres.
    pub displacement_over_time: Vec<f64>,
}

/// Timings measured in the same run.
#[derive(Clone, Debug, Default)]
pub struct Timings {
    pub player_ns_per_frame: f64,
    pub reconstruction_ns_per_frame: f64,
    pub simulator_ms_per_frame: f64,
}

pub struct Evaluation {
    pub results: Vec<ScriptResult>,
    pub timings: Timings,
    pub frame_dt_s: f64,
    pub vertices: usize,
    pub r: usize,
    /// The normal-basis study, when the caller ran one (`normal_basis_study`).
    pub normal_basis: Option<NormalBasisStudy>,
}

/// Positions of the render vertices of a simulator state (f64).
fn render_positions(sim: &FemSimulator, embedding: &Option<crate::sim::meshio::Embedding>) -> Vec<Vector3<f64>> {
    match embedding {
        Some(e) => e.apply(sim.mesh(), sim.positions()),
        None => sim.positions().to_vec(),
    }
}

#[allow(clippy::too_many_arguments)]
fn simulate(
    sim: &FemSimulator,
    rest: &[Vector3<f64>],
    script: &Script,
    delay: usize,
    scene: &Scene,
    forces: &[usize],
    steps_per_frame: usize,
    embedding: &Option<crate::sim::meshio::Embedding>,
) -> Result<Vec<Vec<Vector3<f64>>>, String> {
    let mut s = sim.clone();
    s.set_state(rest, &vec![Vector3::zeros(); rest.len()]).map_err(|e| e.to_string())?;
    s.set_force(0).map_err(|e| e.to_string())?;
    let mut frames = Vec::with_capacity(script.frames);
    for f in 0..script.frames {
        for &(frame, e) in &script.hits {
            if frame + delay == f {
                let impulse = scene.excitations[e as usize].impulse(s.rest_positions(), s.masses());
                s.apply_impulse(&impulse).map_err(|e| e.to_string())?;
                s.set_force(forces[e as usize]).map_err(|e| e.to_string())?;
            }
        }
        for _ in 0..steps_per_frame {
            s.step().map_err(|e| e.to_string())?;
        }
        frames.push(render_positions(&s, embedding));
    }
    Ok(frames)
}

/// The simulator's side of an evaluation, computed once and scored against any number of
/// portraits of the scene (sweeps rerun only the player).
pub struct Truth {
    pub scripts: Vec<Script>,
    /// Render-vertex positions of every frame of every script.
    frames: Vec<Vec<Vec<Vector3<f64>>>>,
    /// Per script: the one-frame-late yardstick and the simulation's largest frame jump.
    yardstick: Vec<f64>,
    jump_sim: Vec<f64>,
    render_rest: Vec<Vector3<f64>>,
    weights: Vec<f64>,
    pub frame_dt_s: f64,
    pub simulator_ms_per_frame: f64,
}

impl Truth {
    /// The single-hit-from-rest scripts only.
    pub fn single_regime_only(&self) -> Truth {
        let keep: Vec<usize> = (0..self.scripts.len()).filter(|&i| self.scripts[i].regime == Regime::Single).collect();
        Truth {
            scripts: keep.iter().map(|&i| self.scripts[i].clone()).collect(),
            frames: keep.iter().map(|&i| self.frames[i].clone()).collect(),
            yardstick: keep.iter().map(|&i| self.yardstick[i]).collect(),
            jump_sim: keep.iter().map(|&i| self.jump_sim[i]).collect(),
            render_rest: self.render_rest.clone(),
            weights: self.weights.clone(),
            frame_dt_s: self.frame_dt_s,
            simulator_ms_per_frame: self.simulator_ms_per_frame,
        }
    }
}

/// Simulates `per_regime` held-out scripts of each regime at frame step `frame_dt_s`
/// (a multiple of the scene's dt), and each again with every hit one frame late.
pub fn prepare(scene: &Scene, base_dir: &Path, frame_dt_s: f64, per_regime: usize) -> Result<Truth, String> {
    let built = scene.build(base_dir)?;
    let sim = built.simulator;
    let mut rest = sim.clone();
    rest.solve_static().map_err(|e| format!("rest state: {e}"))?;
    let rest0 = rest.positions().to_vec();
    let steps_per_frame = ((frame_dt_s / sim.dt_s()).round() as usize).max(1);
    let render_rest = render_positions(&rest, &built.embedding);
    let n = render_rest.len();
    // Mass weights of render vertices: the tet masses, or uniform for embedded surfaces.
    let weights: Vec<f64> = match built.embedding {
        None => sim.masses().to_vec(),
        Some(_) => vec![sim.masses().iter().sum::<f64>() / n as f64; n],
    };
    let delay = ((1.0 / 60.0) / frame_dt_s - 1e-9).ceil().max(1.0) as usize;
    let scripts = scripts(scene, frame_dt_s, per_regime, scene.sampling.seed);
    let (mut frames, mut yardstick, mut jump_sim) = (Vec::new(), Vec::new(), Vec::new());
    let mut sim_s = 0.0;
    let mut frame_count = 0;
    for script in &scripts {
        let t = Instant::now();
        let truth = simulate(&sim, &rest0, script, 0, scene, &built.excitation_force, steps_per_frame, &built.embedding)?;
        sim_s += t.elapsed().as_secs_f64();
        frame_count += truth.len();
        let late = simulate(&sim, &rest0, script, delay, scene, &built.excitation_force, steps_per_frame, &built.embedding)?;
        let (mut late2, mut disp2, mut jump) = (0.0, 0.0, 0.0f64);
        for (f, frame) in truth.iter().enumerate() {
            for v in 0..n {
                late2 += weights[v] * (late[f][v] - frame[v]).norm_squared();
                disp2 += weights[v] * (frame[v] - render_rest[v]).norm_squared();
                if f > 0 {
                    jump = jump.max((frame[v] - truth[f - 1][v]).norm());
                }
            }
        }
        yardstick.push((late2 / disp2.max(1e-300)).sqrt());
        jump_sim.push(jump);
        frames.push(truth);
    }
    Ok(Truth { scripts, frames, yardstick, jump_sim, render_rest, weights, frame_dt_s, simulator_ms_per_frame: 1e3 * sim_s / frame_count.max(1) as f64 })
}

/// Plays every script of `truth` through the portrait and compares, frame by frame.
pub fn score(truth: &Truth, portrait_bytes: &[u8]) -> Result<Evaluation, String> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| format!("portrait: {s}"))?;
    let n = truth.render_rest.len();
    if n != portrait.meta().vertex_count as usize {
        return Err(format!("portrait has {} vertices, the scene {n}: not this scene's portrait", portrait.meta().vertex_count));
    }
    let frame_dt = truth.frame_dt_s as f32;
    let total_mass: f64 = truth.weights.iter().sum();
    let mut results = Vec::new();
    let (mut player_ns, mut recon_ns, mut frames_total) = (0.0, 0.0, 0usize);
    for (index, (script, frames)) in truth.scripts.iter().zip(&truth.frames).enumerate() {
        let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
        let mut player = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?;
        let mut xyz = vec![0.0f32; 3 * n];
        let mut previous = vec![0.0f32; 3 * n];
        let (mut err2, mut disp2, mut jump_play) = (0.0, 0.0, 0.0f64);
        let mut over_time = Vec::with_capacity(frames.len());
        let mut displacement = Vec::with_capacity(frames.len());
        for (f, sim_frame) in frames.iter().enumerate() {
            let t = Instant::now();
            for &(frame, e) in &script.hits {
                if frame == f {
                    player.excite(e).map_err(|s| s.to_string())?;
                }
            }
            player.advance(frame_dt).map_err(|s| s.to_string())?;
            let t_recon = Instant::now();
            player.positions(0, n as u32, &mut xyz).map_err(|s| s.to_string())?;
            recon_ns += t_recon.elapsed().as_nanos() as f64;
            player_ns += (t_recon - t).as_nanos() as f64;
            let (mut fe, mut fd) = (0.0, 0.0);
            for v in 0..n {
                let p = Vector3::new(xyz[3 * v] as f64, xyz[3 * v + 1] as f64, xyz[3 * v + 2] as f64);
                fe += truth.weights[v] * (p - sim_frame[v]).norm_squared();
                fd += truth.weights[v] * (sim_frame[v] - truth.render_rest[v]).norm_squared();
                if f > 0 {
                    let q = Vector3::new(previous[3 * v] as f64, previous[3 * v + 1] as f64, previous[3 * v + 2] as f64);
                    jump_play = jump_play.max((p - q).norm());
                }
            }
            err2 += fe;
            disp2 += fd;
            over_time.push((fe / total_mass).sqrt());
            displacement.push((fd / total_mass).sqrt());
            previous.copy_from_slice(&xyz);
        }
        frames_total += frames.len();
        results.push(ScriptResult {
            regime: script.regime,
            index,
            relative_error: (err2 / disp2.max(1e-300)).sqrt(),
            rms_error_m: (err2 / (frames.len() as f64 * total_mass)).sqrt(),
            yardstick: truth.yardstick[index],
            pop_ratio: jump_play / truth.jump_sim[index].max(1e-300),
            error_over_time: over_time,
            displacement_over_time: displacement,
        });
    }
    let timings = Timings {
        player_ns_per_frame: player_ns / frames_total.max(1) as f64,
        reconstruction_ns_per_frame: recon_ns / frames_total.max(1) as f64,
        simulator_ms_per_frame: truth.simulator_ms_per_frame,
    };
    Ok(Evaluation { results, timings, frame_dt_s: truth.frame_dt_s, vertices: n, r: portrait.reduced_dim(), normal_basis: None })
}

/// `prepare` at the portrait's sample step, then `score`.
pub fn evaluate(scene: &Scene, base_dir: &Path, portrait_bytes: &[u8], per_regime: usize) -> Result<Evaluation, String> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| format!("portrait: {s}"))?;
    let truth = prepare(scene, base_dir, portrait.meta().sample_dt_s as f64, per_regime)?;
    score(&truth, portrait_bytes)
}

/// Mean relative error over all scripts.
impl Evaluation {
    pub fn mean_error(&self) -> f64 {
        self.results.iter().map(|r| r.relative_error).sum::<f64>() / self.results.len().max(1) as f64
    }
}

fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(|a, b| a.total_cmp(b));
    let i = ((values.len() as f64 - 1.0) * p).round() as usize;
    values.get(i).copied().unwrap_or(f64::NAN)
}

impl Evaluation {
    /// The Markdown report: one row per regime, then the run times.
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| regime | scripts | rel. RMS error (mean) | p95 | max | RMS error (m) | 1-frame-late yardstick | error / yardstick | pop ratio (max) |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for regime in [Regime::Single, Regime::Sparse, Regime::Dense] {
            let rows: Vec<&ScriptResult> = self.results.iter().filter(|r| r.regime == regime).collect();
            if rows.is_empty() {
                continue;
            }
            let mut errors: Vec<f64> = rows.iter().map(|r| r.relative_error).collect();
            let mean = errors.iter().sum::<f64>() / errors.len() as f64;
            let yard = rows.iter().map(|r| r.yardstick).sum::<f64>() / rows.len() as f64;
            let metres = rows.iter().map(|r| r.rms_error_m).sum::<f64>() / rows.len() as f64;
            let pops = rows.iter().map(|r| r.pop_ratio).fold(0.0, f64::max);
            let p95 = percentile(&mut errors, 0.95);
            let max = errors.iter().copied().fold(0.0, f64::max);
            let _ = writeln!(
                s,
                "| {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.2e} | {:.1}% | {:.2} | {:.2} |",
                regime.name(),
                rows.len(),
                100.0 * mean,
                100.0 * p95,
                100.0 * max,
                metres,
                100.0 * yard,
                mean / yard.max(1e-300),
                pops
            );
        }
        let t = &self.timings;
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "run time per frame ({} vertices, r = {}, frame dt {:.4} s): player {:.0} ns (advance and lookups), reconstruction {:.0} ns, full simulator {:.2} ms; the player is {:.0}x faster",
            self.vertices,
            self.r,
            self.frame_dt_s,
            t.player_ns_per_frame,
            t.reconstruction_ns_per_frame,
            t.simulator_ms_per_frame,
            1e6 * t.simulator_ms_per_frame / (t.player_ns_per_frame + t.reconstruction_ns_per_frame).max(1e-9)
        );
        if let Some(n) = self.normal_basis {
            let _ = writeln!(
                s,
                "\nnormals: the linear normal basis ([output] normal_basis, for GPU shading) is off the triangle normals by {:.1} deg mean, {:.1} deg p95, {:.1} deg max on the first dense script",
                n.mean_deg, n.p95_deg, n.max_deg
            );
        }
        s
    }

    pub fn csv(&self) -> String {
        let mut s = String::from("regime,script,relative_error,rms_error_m,yardstick,pop_ratio\n");
        for r in &self.results {
            s += &format!("{:?},{},{:.6},{:.6e},{:.6},{:.4}\n", r.regime, r.index, r.relative_error, r.rms_error_m, r.yardstick, r.pop_ratio);
        }
        s
    }

    /// SVG plot, for the first script of each regime, of the playback error over time
    /// (solid) next to the simulation's own displacement from rest (dashed), in mm.
    pub fn error_over_time_svg(&self) -> String {
        let colours = ["#1f77b4", "#2ca02c", "#d62728"];
        let series: Vec<(&str, &str, &ScriptResult)> = [Regime::Single, Regime::Sparse, Regime::Dense]
            .iter()
            .zip(colours)
            .filter_map(|(&regime, colour)| self.results.iter().find(|r| r.regime == regime).map(|r| (regime.name(), colour, r)))
            .collect();
        let frames = series.iter().map(|s| s.2.error_over_time.len()).max().unwrap_or(1).max(2);
        let top_m = series
            .iter()
            .flat_map(|s| s.2.error_over_time.iter().chain(&s.2.displacement_over_time).copied())
            .filter(|x| x.is_finite())
            .fold(1e-6f64, f64::max);
        let (w, h, left, bottom) = (760.0, 380.0, 70.0, 45.0);
        let seconds = (frames - 1) as f64 * self.frame_dt_s;
        let x = |f: usize| left + (w - left - 20.0) * f as f64 / (frames - 1) as f64;
        let y = |m: f64| (h - bottom) - (h - bottom - 20.0) * (m.min(top_m) / top_m);
        let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n");
        svg += &format!(
            "<line x1='{left}' y1='{}' x2='{}' y2='{}' stroke='black'/><line x1='{left}' y1='20' x2='{left}' y2='{}' stroke='black'/>\n",
            h - bottom,
            w - 20.0,
            h - bottom,
            h - bottom
        );
        for k in 0..=4 {
            let m = top_m * k as f64 / 4.0;
            svg += &format!("<text x='{}' y='{}' text-anchor='end'>{:.1}</text>\n", left - 5.0, y(m) + 4.0, 1e3 * m);
            let t = seconds * k as f64 / 4.0;
            let fx = left + (w - left - 20.0) * k as f64 / 4.0;
            svg += &format!("<text x='{fx}' y='{}' text-anchor='middle'>{t:.1}</text>\n", h - bottom + 15.0);
        }
        svg += &format!("<text x='{}' y='{}' text-anchor='middle'>time (s)</text>\n", (w + left) / 2.0, h - 8.0);
        svg += &format!("<text x='18' y='{}' transform='rotate(-90 18 {})' text-anchor='middle'>mass-weighted RMS (mm)</text>\n", h / 2.0, h / 2.0);
        for (i, (name, colour, r)) in series.iter().enumerate() {
            let line = |values: &[f64]| values.iter().enumerate().map(|(f, &m)| format!("{:.1},{:.1}", x(f), y(m))).collect::<Vec<_>>().join(" ");
            svg += &format!("<polyline fill='none' stroke='{colour}' stroke-width='1' stroke-dasharray='4 3' points='{}'/>\n", line(&r.displacement_over_time));
            svg += &format!("<polyline fill='none' stroke='{colour}' stroke-width='2' points='{}'/>\n", line(&r.error_over_time));
            let label = name.replace('<', "&lt;").replace('>', "&gt;");
            svg += &format!("<text x='{}' y='{}' fill='{colour}'>{label}</text>\n", w - 230.0, 35.0 + 15.0 * i as f64);
        }
        svg += &format!("<text x='{}' y='{}' fill='#444'>solid: playback error; dashed: motion</text>\n", w - 230.0, 35.0 + 15.0 * series.len() as f64);
        svg + "</svg>\n"
    }

    /// Writes report.md, results.csv and error_over_time.svg into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for (name, text) in [("report.md", self.markdown()), ("results.csv", self.csv()), ("error_over_time.svg", self.error_over_time_svg())] {
            std::fs::write(dir.join(name), text).map_err(|e| format!("{}: {e}", dir.join(name).display()))?;
        }
        Ok(())
    }
}

/// One point of a sweep: a portrait variant's error next to its run time.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub label: String,
    pub mean_error: f64,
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

/// What `stress` saw.
#[derive(Clone, Copy, Debug)]
pub struct StressReport {
    pub advances: u64,
    pub excitations: u64,
    /// Largest |q| component seen.
    pub max_abs_q: f32,
    pub all_finite: bool,
    pub seconds: f64,
}

/// `advances` advances with random dt in [0, 0.1] s and a random excitation before one
/// in ten of them.
pub fn stress(portrait_bytes: &[u8], advances: u64, seed: u64) -> Result<StressReport, String> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| format!("portrait: {s}"))?;
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?;
    let mut rng = SplitMix(seed);
    let e_count = portrait.meta().excitation_count as u64;
    let mut report = StressReport { advances, excitations: 0, max_abs_q: 0.0, all_finite: true, seconds: 0.0 };
    let start = Instant::now();
    for _ in 0..advances {
        let bits = rng.next_u64();
        if bits % 10 == 0 {
            player.excite(((bits >> 8) % e_count) as u32).map_err(|s| s.to_string())?;
            report.excitations += 1;
        }
        player.advance(((bits >> 32) as f64 / u32::MAX as f64 * 0.1) as f32).map_err(|s| s.to_string())?;
        for &q in player.reduced_state() {
            report.all_finite &= q.is_finite();
            report.max_abs_q = report.max_abs_q.max(q.abs());
        }
    }
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// exp(A h) for the modal oscillator A = [[0, 1], [−ω², −c]] (c = 2ζω), by scaling and
/// squaring of its Taylor series; row-major [a, b; c, d].
fn oscillator_propagator(omega: f64, c: f64, h: f64) -> [f64; 4] {
    let a = [0.0, 1.0, -omega * omega, -c];
    let mul = |x: [f64; 4], y: [f64; 4]| [x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3], x[2] * y[0] + x[3] * y[2], x[2] * y[1] + x[3] * y[3]];
    let squarings = 12;
    let s = h / f64::from(1u32 << squarings);
    let mut term = [1.0, 0.0, 0.0, 1.0];
    let mut e = term;
    for k in 1..14 {
        term = mul(term, a.map(|v| v * s / k as f64));
        e = [e[0] + term[0], e[1] + term[1], e[2] + term[2], e[3] + term[3]];
    }
    for _ in 0..squarings {
        e = mul(e, e);
    }
    e
}

/// Run-time baseline: r modes of the system linearised at rest R₀, integrated exactly
/// (modal Rayleigh damping; an impulse is a modal velocity jump Φᵀ I; a force field a
/// modal static offset), on the scripts of `truth`.
pub fn linear_modal_baseline(truth: &Truth, scene: &Scene, base_dir: &Path, r: usize) -> Result<SweepPoint, String> {
    let built = scene.build(base_dir)?;
    let mut sim = built.simulator;
    sim.solve_static().map_err(|e| format!("rest state: {e}"))?;
    let rest0 = sim.positions().to_vec();
    let (omegas, modes) = sim.linear_modes(r, 40).map_err(|e| e.to_string())?;
    let (alpha, beta) = (scene.material.mass_damping_per_s, scene.material.stiffness_damping_s);
    let propagators: Vec<[f64; 4]> = omegas.iter().map(|&w| oscillator_propagator(w, alpha + beta * w * w, truth.frame_dt_s)).collect();
    let masses = sim.masses().to_vec();
    let rest_shape = sim.rest_positions().to_vec();
    let n = rest0.len();
    // Modal projections of every excitation's impulse and every force field.
    let project = |field: &dyn Fn(usize) -> Vector3<f64>| -> Vec<f64> {
        modes.iter().map(|phi| (0..n).map(|v| masses[v] * (0..3).map(|a| phi[3 * v + a] * field(v)[a]).sum::<f64>()).sum()).collect()
    };
    let impulses: Vec<Vec<f64>> = scene
        .excitations
        .iter()
        .map(|e| {
            let region = e.region.region();
            let dv = Vector3::new(e.delta_velocity_m_s[0], e.delta_velocity_m_s[1], e.delta_velocity_m_s[2]);
            project(&|v| if region.contains(&rest_shape[v]) { dv } else { Vector3::zeros() })
        })
        .collect();
    let mut offsets: Vec<Vec<f64>> = vec![vec![0.0; modes.len()]];
    for f in &scene.forces {
        let region = f.region.region();
        let a = Vector3::new(f.acceleration_m_s2[0], f.acceleration_m_s2[1], f.acceleration_m_s2[2]);
        let force = project(&|v| if region.contains(&rest_shape[v]) { a } else { Vector3::zeros() });
        offsets.push(force.iter().zip(&omegas).map(|(f, w)| f / (w * w).max(1e-300)).collect());
    }
    let (mut eta, mut eta_dot, mut force) = (vec![0.0f64; modes.len()], vec![0.0f64; modes.len()], 0usize);
    let mut tet = rest0.clone();
    score_baseline(truth, &format!("linear modal r={}", modes.len()), modes.len(), |first, hits| {
        if first {
            eta.fill(0.0);
            eta_dot.fill(0.0);
            force = 0;
        }
        for &e in hits {
            eta_dot.iter_mut().zip(&impulses[e as usize]).for_each(|(v, j)| *v += j);
            force = built.excitation_force[e as usize];
        }
        for i in 0..modes.len() {
            let c = offsets[force][i];
            let (x, v) = (eta[i] - c, eta_dot[i]);
            let p = propagators[i];
            eta[i] = c + p[0] * x + p[1] * v;
            eta_dot[i] = p[2] * x + p[3] * v;
        }
        for v in 0..n {
            let mut u = Vector3::zeros();
            for (phi, &e) in modes.iter().zip(&eta) {
                u += Vector3::new(phi[3 * v], phi[3 * v + 1], phi[3 * v + 2]) * e;
            }
            tet[v] = rest0[v] + u;
        }
        Ok(match &built.embedding {
            Some(e) => e.apply(sim.mesh(), &tet),
            None => tet.clone(),
        })
    })
}

/// Scores a run-time baseline on the scripts of `truth`. `frame(first, hits)` applies this
/// frame's hits and advances the model one frame (`first`: start the script from rest),
/// returning render positions; its time is the baseline's run time per frame.
fn score_baseline(
    truth: &Truth,
    label: &str,
    r: usize,
    mut frame: impl FnMut(bool, &[u32]) -> Result<Vec<Vector3<f64>>, String>,
) -> Result<SweepPoint, String> {
    let (mut error_sum, mut seconds, mut frames_total) = (0.0, 0.0, 0usize);
    for (script, frames) in truth.scripts.iter().zip(&truth.frames) {
        let (mut err2, mut disp2) = (0.0, 0.0);
        for (f, sim_frame) in frames.iter().enumerate() {
            let hits: Vec<u32> = script.hits.iter().filter(|&&(at, _)| at == f).map(|&(_, e)| e).collect();
            let t = Instant::now();
            let positions = frame(f == 0, &hits)?;
            seconds += t.elapsed().as_secs_f64();
            for (v, p) in positions.iter().enumerate() {
                err2 += truth.weights[v] * (p - sim_frame[v]).norm_squared();
                disp2 += truth.weights[v] * (sim_frame[v] - truth.render_rest[v]).norm_squared();
            }
        }
        frames_total += frames.len();
        error_sum += (err2 / disp2.max(1e-300)).sqrt();
    }
    Ok(SweepPoint {
        label: label.to_string(),
        mean_error: error_sum / truth.scripts.len().max(1) as f64,
        player_ns_per_frame: 1e9 * seconds / frames_total.max(1) as f64,
        reconstruction_ns_per_frame: 0.0,
        portrait_bytes: 0,
        r,
    })
}

/// Run-time baseline: the full FEM restricted to the portrait's own basis (x = X + Φ q,
/// Newton on the r × r projected system; impulses and the start state projected into the
/// basis), on the scripts of `truth`. It evaluates every element each iteration (no
/// cubature), so it shows what the basis alone buys without the precomputed library.
pub fn reduced_simulation_baseline(truth: &Truth, scene: &Scene, base_dir: &Path, modes: &[Vec<f64>]) -> Result<SweepPoint, String> {
    let built = scene.build(base_dir)?;
    let mut rest = built.simulator.clone();
    rest.solve_static().map_err(|e| format!("rest state: {e}"))?;
    let subspace = rest.subspace(modes);
    rest.restrict_state(&subspace);
    let steps_per_frame = ((truth.frame_dt_s / rest.dt_s()).round() as usize).max(1);
    let mut s = rest.clone();
    score_baseline(truth, &format!("reduced simulation r={}", subspace.rank()), subspace.rank(), |first, hits| {
        if first {
            s = rest.clone();
        }
        for &e in hits {
            let impulse = scene.excitations[e as usize].impulse(s.rest_positions(), s.masses());
            s.apply_impulse(&impulse).map_err(|e| e.to_string())?;
            s.restrict_state(&subspace);
            s.set_force(built.excitation_force[e as usize]).map_err(|e| e.to_string())?;
        }
        for _ in 0..steps_per_frame {
            s.step_reduced(&subspace).map_err(|e| format!("reduced simulation: {e}"))?;
        }
        Ok(render_positions(&s, &built.embedding))
    })
}

/// One played-back frame: positions (xyz per render vertex) and the reduced state.
struct Played {
    xyz: Vec<f32>,
    q: Vec<f32>,
}

/// Playback of every frame of one script of `truth`.
fn played_frames(truth: &Truth, portrait_bytes: &[u8], script: usize) -> Result<Vec<Played>, String> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| format!("portrait: {s}"))?;
    let (Some(frames), Some(plan)) = (truth.frames.get(script), truth.scripts.get(script)) else {
        return Err(format!("no script {script}"));
    };
    let n = truth.render_rest.len();
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?;
    let mut played = Vec::with_capacity(frames.len());
    for f in 0..frames.len() {
        for &(frame, e) in &plan.hits {
            if frame == f {
                player.excite(e).map_err(|s| s.to_string())?;
            }
        }
        player.advance(truth.frame_dt_s as f32).map_err(|s| s.to_string())?;
        let mut xyz = vec![0.0f32; 3 * n];
        player.positions(0, n as u32, &mut xyz).map_err(|s| s.to_string())?;
        played.push(Played { xyz, q: player.reduced_state().to_vec() });
    }
    Ok(played)
}

/// Front-view box (x right, z up) around every simulated position of `frames`.
fn front_extent(frames: &[&Vec<Vector3<f64>>]) -> (Vector3<f64>, f64) {
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for p in frames.iter().flat_map(|f| f.iter()) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, (hi.x - lo.x).max(hi.z - lo.z).max(1e-9))
}

/// A strip of `panels` moments of one script, front view (x right, z up): the simulation
/// in blue and the playback in orange, drawn over each other, so a person can see where
/// they part.
pub fn preview_svg(truth: &Truth, portrait_bytes: &[u8], script: usize, panels: usize) -> Result<String, String> {
    let played = played_frames(truth, portrait_bytes, script)?;
    let frames = &truth.frames[script];
    let n = truth.render_rest.len();
    let picks: Vec<usize> = (0..panels).map(|k| (k * (frames.len() - 1)) / panels.max(2).saturating_sub(1).max(1)).collect();
    // One scale for every panel, from the extent of all shown positions.
    let (lo, extent) = front_extent(&picks.iter().map(|&f| &frames[f]).collect::<Vec<_>>());
    let size = 180.0;
    let (w, h) = (size * panels as f64 + 10.0, size + 40.0);
    let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' fill='white'/>\n");
    for (k, &f) in picks.iter().enumerate() {
        let play = &played[f].xyz;
        let ox = 5.0 + k as f64 * size;
        let map = |x: f64, z: f64| (ox + 10.0 + (size - 20.0) * (x - lo.x) / extent, 10.0 + (size - 20.0) * (1.0 - (z - lo.z) / extent));
        svg += &format!("<rect x='{ox}' y='5' width='{}' height='{}' fill='none' stroke='#ccc'/>\n", size - 4.0, size);
        for p in &frames[f] {
            let (x, y) = map(p.x, p.z);
            svg += &format!("<circle cx='{x:.1}' cy='{y:.1}' r='1.6' fill='#1f77b4' fill-opacity='0.6'/>");
        }
        for v in 0..n {
            let (x, y) = map(play[3 * v] as f64, play[3 * v + 2] as f64);
            svg += &format!("<circle cx='{x:.1}' cy='{y:.1}' r='1.0' fill='#ff7f0e' fill-opacity='0.8'/>");
        }
        svg += &format!("\n<text x='{}' y='{}' text-anchor='middle'>t = {:.2} s</text>\n", ox + size / 2.0, size + 22.0, f as f64 * truth.frame_dt_s);
    }
    svg += &format!("<text x='10' y='{}' fill='#1f77b4'>simulation</text><text x='90' y='{}' fill='#ff7f0e'>playback</text>\n", h - 4.0, h - 4.0);
    Ok(svg + "</svg>\n")
}

/// An animated GIF of one script in real time, front view: the simulation (blue, left)
/// beside the playback (orange, right, over the simulation in grey), with a bar under
/// each frame marking time and the hits.
pub fn preview_gif(truth: &Truth, portrait_bytes: &[u8], script: usize) -> Result<Vec<u8>, String> {
    const SIZE: usize = 220;
    // Palette indices.
    const WHITE: u8 = 0;
    const GREY: u8 = 1;
    const BLUE: u8 = 2;
    const ORANGE: u8 = 3;
    const BLACK: u8 = 4;
    let palette = [255, 255, 255, 200, 200, 200, 31, 119, 180, 255, 127, 14, 60, 60, 60];
    let played = played_frames(truth, portrait_bytes, script)?;
    let frames = &truth.frames[script];
    let hits: Vec<usize> = truth.scripts[script].hits.iter().map(|&(f, _)| f).collect();
    let (lo, extent) = front_extent(&frames.iter().collect::<Vec<_>>());
    let (w, h) = (2 * SIZE + 30, SIZE + 30);
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w as u16, h as u16, &palette).map_err(|e| e.to_string())?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| e.to_string())?;
        let delay = ((truth.frame_dt_s * 100.0).round() as u16).max(2);
        for (f, (sim, play)) in frames.iter().zip(played.iter().map(|p| &p.xyz)).enumerate() {
            let mut pixels = vec![WHITE; w * h];
            let mut dot = |ox: usize, x: f64, z: f64, color: u8| {
                let px = ox as f64 + 5.0 + (SIZE as f64 - 10.0) * (x - lo.x) / extent;
                let py = 5.0 + (SIZE as f64 - 10.0) * (1.0 - (z - lo.z) / extent);
                let (cx, cy) = (px.round() as i64, py.round() as i64);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (x, y) = (cx + dx, cy + dy);
                    if (0..w as i64).contains(&x) && (0..h as i64).contains(&y) {
                        pixels[y as usize * w + x as usize] = color;
                    }
                }
            };
            let right = SIZE + 20;
            for p in sim {
                dot(10, p.x, p.z, BLUE);
                dot(right, p.x, p.z, GREY);
            }
            for xyz in play.chunks_exact(3) {
                dot(right, xyz[0] as f64, xyz[2] as f64, ORANGE);
            }
            // Time bar: elapsed in black, hits as orange ticks.
            let bar_y = h - 12;
            let at = |frame: usize| 10 + (w - 20) * frame / frames.len().max(1);
            for x in 10..at(f + 1) {
                pixels[bar_y * w + x] = BLACK;
                pixels[(bar_y + 1) * w + x] = BLACK;
            }
            for &hit in &hits {
                for y in bar_y - 3..bar_y + 5 {
                    pixels[y * w + at(hit).min(w - 1)] = ORANGE;
                }
            }
            let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, pixels, None);
            frame.delay = delay;
            encoder.write_frame(&frame).map_err(|e| e.to_string())?;
        }
    }
    Ok(out)
}

/// How far the linear normal basis (`NBAS`, `[output] normal_basis`) is from the exact
/// triangle normals: the angle, in degrees, between `qv_player_normals` from the
/// triangles and normalise(n_rest + Σᵢ qᵢ Nᵢ), over every vertex on a triangle and every
/// frame of `script` played back.
#[derive(Clone, Copy, Debug)]
pub struct NormalBasisStudy {
    pub mean_deg: f64,
    pub p95_deg: f64,
    pub max_deg: f64,
}

pub fn normal_basis_study(truth: &Truth, portrait_bytes: &[u8], script: usize) -> Result<NormalBasisStudy, String> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| format!("portrait: {s}"))?;
    let Some(triangles) = portrait.triangles() else { return Err("the portrait stores no triangles".into()) };
    let (n, r) = (portrait.meta().vertex_count, portrait.reduced_dim());
    let corners: Vec<[u32; 3]> = triangles.indices().chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let (n0, derivatives) = crate::pack::normal_basis(portrait.rest_positions(), portrait.basis(), r, &corners);
    let mut exact = vec![0.0f32; 3 * n as usize];
    let mut angles = Vec::new();
    for frame in played_frames(truth, portrait_bytes, script)? {
        quaver::surface::normals(&portrait, &frame.q, Some(&frame.xyz), 0, n, &mut exact).map_err(|s| s.to_string())?;
        let q = &frame.q;
        for v in 0..n as usize {
            let e = Vector3::new(exact[3 * v] as f64, exact[3 * v + 1] as f64, exact[3 * v + 2] as f64);
            if e.norm() == 0.0 {
                continue; // on no triangle
            }
            let mut linear = Vector3::new(n0[3 * v] as f64, n0[3 * v + 1] as f64, n0[3 * v + 2] as f64);
            for (i, &qi) in q.iter().enumerate() {
                let d = &derivatives[(v * r + i) * 3..(v * r + i) * 3 + 3];
                linear += Vector3::new(d[0] as f64, d[1] as f64, d[2] as f64) * qi as f64;
            }
            let linear = linear.normalize();
            angles.push(linear.cross(&e).norm().atan2(linear.dot(&e)).to_degrees());
        }
    }
    let mean = angles.iter().sum::<f64>() / angles.len().max(1) as f64;
    let max = angles.iter().copied().fold(0.0, f64::max);
    Ok(NormalBasisStudy { mean_deg: mean, p95_deg: percentile(&mut angles, 0.95), max_deg: max })
}
