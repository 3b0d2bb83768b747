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
}

/// Positions of the render vertices of a simulator state (f64).
fn render_positions(sim: &FemSimulator, embedding: &Option<crate::sim::meshio::Embedding>) -> Vec<Vector3<f64>> {
    match embedding {
        Some(e) => e.apply(sim.mesh(), sim.positions()),
        None => sim.positions().to_vec(),
    }
}

#[allow(clippy::too_many_arguments)]
fn simulate(sim: &FemSimulator, rest: &[Vector3<f64>], script: &Script, delay: usize, scene: &Scene, forces: &[usize], steps_per_frame: usize, embedding: &Option<crate::sim::meshio::Embedding>) -> Result<Vec<Vec<Vector3<f64>>>, String> {
    let mut s = sim.clone();
    s.set_state(rest, &vec![Vector3::zeros(); rest.len()]).map_err(|e| e.to_string())?;
    s.set_force(0).map_err(|e| e.to_string())?;
    let mut frames = Vec::with_capacity(script.frames);
    for f in 0..script.frames {
        for &(frame, e) in &script.hits {
            if frame + delay == f {
                let spec = &scene.excitations[e as usize];
                let region = spec.region.region();
                let dv = Vector3::new(spec.delta_velocity_m_s[0], spec.delta_velocity_m_s[1], spec.delta_velocity_m_s[2]);
                let impulse: Vec<Vector3<f64>> = s.rest_positions().iter().zip(s.masses()).map(|(p, &m)| if region.contains(p) { dv * m } else { Vector3::zeros() }).collect();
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

/// Evaluates `portrait_bytes` (an opened, aligned portrait) against `scene`'s simulator.
pub fn evaluate(scene: &Scene, base_dir: &Path, portrait_bytes: &[u8], per_regime: usize) -> Result<Evaluation, String> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| format!("portrait: {s}"))?;
    let built = scene.build(base_dir)?;
    let sim = built.simulator;
    let mut rest = sim.clone();
    rest.solve_static().map_err(|e| format!("rest state: {e}"))?;
    let rest0 = rest.positions().to_vec();
    let frame_dt = portrait.meta().sample_dt_s as f64;
    let steps_per_frame = ((frame_dt / sim.dt_s()).round() as usize).max(1);
    let render_rest = render_positions(&rest, &built.embedding);
    let n = render_rest.len();
    if n != portrait.meta().vertex_count as usize {
        return Err(format!("portrait has {} vertices, the scene {n}: not this scene's portrait", portrait.meta().vertex_count));
    }
    // Mass weights of render vertices: the tet masses, or uniform for embedded surfaces.
    let weights: Vec<f64> = match built.embedding {
        None => sim.masses().to_vec(),
        Some(_) => vec![sim.masses().iter().sum::<f64>() / n as f64; n],
    };
    let total_mass: f64 = weights.iter().sum();
    let delay = ((1.0 / 60.0) / frame_dt).ceil().max(1.0) as usize;
    let scripts = scripts(scene, frame_dt, per_regime, scene.sampling.seed);
    let mut results = Vec::new();
    let mut timings = Timings::default();
    let (mut player_ns, mut recon_ns, mut sim_s, mut frames_total) = (0.0, 0.0, 0.0, 0usize);
    for (index, script) in scripts.iter().enumerate() {
        let t = Instant::now();
        let truth = simulate(&sim, &rest0, script, 0, scene, &built.excitation_force, steps_per_frame, &built.embedding)?;
        sim_s += t.elapsed().as_secs_f64();
        let late = simulate(&sim, &rest0, script, delay, scene, &built.excitation_force, steps_per_frame, &built.embedding)?;
        let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
        let mut player = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?;
        let mut xyz = vec![0.0f32; 3 * n];
        let (mut err2, mut late2, mut disp2) = (0.0, 0.0, 0.0);
        let (mut jump_play, mut jump_sim) = (0.0f64, 0.0f64);
        let mut previous: Option<Vec<f32>> = None;
        let mut over_time = Vec::with_capacity(script.frames);
        let mut displacement = Vec::with_capacity(script.frames);
        for (f, sim_frame) in truth.iter().enumerate() {
            let t = Instant::now();
            for &(frame, e) in &script.hits {
                if frame == f {
                    player.excite(e).map_err(|s| s.to_string())?;
                }
            }
            player.advance(frame_dt as f32).map_err(|s| s.to_string())?;
            let t_recon = Instant::now();
            player.positions(0, n as u32, &mut xyz).map_err(|s| s.to_string())?;
            recon_ns += t_recon.elapsed().as_nanos() as f64;
            player_ns += (t_recon - t).as_nanos() as f64;
            let (mut fe, mut fd) = (0.0, 0.0);
            for v in 0..n {
                let p = Vector3::new(xyz[3 * v] as f64, xyz[3 * v + 1] as f64, xyz[3 * v + 2] as f64);
                let w = weights[v];
                fe += w * (p - sim_frame[v]).norm_squared();
                fd += w * (sim_frame[v] - render_rest[v]).norm_squared();
                late2 += w * (late[f][v] - sim_frame[v]).norm_squared();
                if let Some(prev) = &previous {
                    let q = Vector3::new(prev[3 * v] as f64, prev[3 * v + 1] as f64, prev[3 * v + 2] as f64);
                    jump_play = jump_play.max((p - q).norm());
                }
                if f > 0 {
                    jump_sim = jump_sim.max((sim_frame[v] - truth[f - 1][v]).norm());
                }
            }
            err2 += fe;
            disp2 += fd;
            over_time.push((fe / total_mass).sqrt());
            displacement.push((fd / total_mass).sqrt());
            previous = Some(xyz.clone());
        }
        frames_total += script.frames;
        results.push(ScriptResult {
            regime: script.regime,
            index,
            relative_error: (err2 / disp2.max(1e-300)).sqrt(),
            rms_error_m: (err2 / (script.frames as f64 * total_mass)).sqrt(),
            yardstick: (late2 / disp2.max(1e-300)).sqrt(),
            pop_ratio: jump_play / jump_sim.max(1e-300),
            error_over_time: over_time,
            displacement_over_time: displacement,
        });
    }
    timings.player_ns_per_frame = player_ns / frames_total.max(1) as f64;
    timings.reconstruction_ns_per_frame = recon_ns / frames_total.max(1) as f64;
    timings.simulator_ms_per_frame = 1e3 * sim_s / frames_total.max(1) as f64;
    Ok(Evaluation { results, timings, frame_dt_s: frame_dt, vertices: n, r: portrait.reduced_dim() })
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
        let _ = writeln!(s, "| regime | scripts | rel. RMS error (mean) | p95 | max | RMS error (m) | 1-frame-late yardstick | error / yardstick | pop ratio (max) |");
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
            let _ = writeln!(s, "| {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.2e} | {:.1}% | {:.2} | {:.2} |", regime.name(), rows.len(), 100.0 * mean, 100.0 * p95, 100.0 * max, metres, 100.0 * yard, mean / yard.max(1e-300), pops);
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
        svg += &format!("<line x1='{left}' y1='{}' x2='{}' y2='{}' stroke='black'/><line x1='{left}' y1='20' x2='{left}' y2='{}' stroke='black'/>\n", h - bottom, w - 20.0, h - bottom, h - bottom);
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
