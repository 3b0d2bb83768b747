//! The simulator's side of an evaluation: every held-out script simulated (and again
//! with every hit one frame late, the yardstick), once, to score any number of portraits
//! of the scene against.

use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::script::{scripts, Hit, Regime, Script};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// Render-vertex positions of every frame of each script, with what scoring needs.
pub struct Truth {
    pub scripts: Vec<Script>,
    /// Render-vertex positions of every frame of every script.
    pub frames: Vec<Vec<Vec<DVec3>>>,
    /// Per script: the one-frame-late yardstick and the simulation's largest frame jump.
    pub yardstick: Vec<f64>,
    pub jump_sim: Vec<f64>,
    /// Per script, each hit's excitation and the simulator's state just before it:
    /// displacement from the rest shape and velocity, 3 per simulator vertex.
    pub hit_states: Vec<HitStates>,
    pub render_rest: Vec<DVec3>,
    /// Mass of each render vertex (the simulation's, or uniform for embedded surfaces).
    pub weights: Vec<f64>,
    pub frame_dt_s: f64,
    pub simulator_ms_per_frame: f64,
}

impl Truth {
    /// The indices of the scripts of one regime, in order.
    pub fn scripts_of(&self, regime: Regime) -> Vec<usize> {
        (0..self.scripts.len()).filter(|&i| self.scripts[i].regime == regime).collect()
    }

    /// The mean of `value(i)` over the scripts i of one regime, in order (NaN when the
    /// regime has none).
    pub fn regime_mean(&self, regime: Regime, value: impl Fn(usize) -> f64) -> f64 {
        let of_regime = self.scripts_of(regime);
        of_regime.iter().map(|&i| value(i)).sum::<f64>() / of_regime.len() as f64
    }

    /// The scripts of one regime only.
    pub fn regime_only(&self, regime: Regime) -> Truth {
        let keep = self.scripts_of(regime);
        Truth {
            scripts: keep.iter().map(|&i| self.scripts[i].clone()).collect(),
            frames: keep.iter().map(|&i| self.frames[i].clone()).collect(),
            hit_states: keep.iter().map(|&i| self.hit_states[i].clone()).collect(),
            yardstick: keep.iter().map(|&i| self.yardstick[i]).collect(),
            jump_sim: keep.iter().map(|&i| self.jump_sim[i]).collect(),
            render_rest: self.render_rest.clone(),
            weights: self.weights.clone(),
            frame_dt_s: self.frame_dt_s,
            simulator_ms_per_frame: self.simulator_ms_per_frame,
        }
    }

    /// Total mass of the render vertices.
    pub fn total_mass(&self) -> f64 {
        self.weights.iter().sum()
    }
}

/// Per hit: its excitation, and the displacement and velocity just before it.
pub type HitStates = Vec<(u32, Vec<f32>, Vec<f32>)>;

/// A simulated script: its frames, its hit states, seconds simulating, and the frames
/// with every hit late (when asked for).
type Simulated = (Vec<Vec<DVec3>>, HitStates, f64, Option<Vec<Vec<DVec3>>>);

/// Render positions of every frame of `script` from the rest state `rest`, each hit
/// `delay` frames late, and the state before each hit.
fn simulate<S: Simulator>(
    setup: &Setup<S>,
    rest: &[DVec3],
    script: &Script,
    delay: usize,
    scene: &Scene,
    steps_per_frame: usize,
    progress: &Progress,
) -> Result<(Vec<Vec<DVec3>>, HitStates)> {
    let mut s = setup.simulator.clone();
    s.set_state(rest, &vec![DVec3::ZERO; rest.len()]).map_err(|e| Error::simulation("script start", e))?;
    s.set_force(0).map_err(|e| Error::simulation("script start", e))?;
    let mut frames = Vec::with_capacity(script.frames);
    let mut hit_states = Vec::new();
    let flat = |v: &mut dyn Iterator<Item = DVec3>| -> Vec<f32> { v.flat_map(|d| [d.x as f32, d.y as f32, d.z as f32]).collect() };
    for f in 0..script.frames {
        for hit in f.checked_sub(delay).map(|at| script.struck_at(at).collect::<Vec<_>>()).unwrap_or_default() {
            let e = hit.excitation;
            let u = flat(&mut s.positions().iter().zip(s.rest_positions()).map(|(x, r)| x - r));
            hit_states.push((e, u, flat(&mut s.velocities().iter().copied())));
            let impulse = hit_impulse(scene, &hit, s.rest_positions(), s.masses());
            s.apply_impulse(&impulse).map_err(|e| Error::simulation(format!("hit {e_index}", e_index = e), e))?;
            s.set_force(setup.excitation_force[e as usize]).map_err(|e| Error::simulation("force", e))?;
        }
        for _ in 0..steps_per_frame {
            s.step().map_err(|e| Error::simulation(format!("script frame {f}"), e))?;
        }
        frames.push(setup.render_positions(s.positions()));
        progress.inc(1);
    }
    Ok((frames, hit_states))
}

/// The impulse of one hit on the mesh at `rest_positions`: its excitation's, at the hit's
/// strength, or mixed (1 − w) I_a + w I_b with the other excitation of its mix.
pub fn hit_impulse(scene: &Scene, hit: &Hit, rest_positions: &[DVec3], masses: &[f64]) -> Vec<DVec3> {
    let excitation = &scene.excitations[hit.excitation as usize];
    match (hit.mix, hit.strength) {
        (Some((other, w)), _) => {
            let (a, b) = (excitation.impulse(rest_positions, masses), scene.excitations[other as usize].impulse(rest_positions, masses));
            a.iter().zip(&b).map(|(a, b)| *a * (1.0 - w as f64) + *b * w as f64).collect()
        }
        (None, None) => excitation.impulse(rest_positions, masses),
        (None, Some(strength)) => excitation.impulse_at(strength as f64, rest_positions, masses),
    }
}

/// Simulates `per_regime` held-out scripts of each regime at frame step `frame_dt_s`
/// (a multiple of the scene's dt), and each again with every hit one frame late.
pub fn prepare<S: Simulator>(scene: &Scene, setup: &Setup<S>, frame_dt_s: f64, per_regime: usize) -> Result<Truth> {
    prepare_scripts(scene, setup, frame_dt_s, scripts(scene, frame_dt_s, per_regime, scene.sampling.seed), Simulate::Timed)
}

/// How `prepare_scripts` simulates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simulate {
    /// Every script and its one-frame-late twin, one at a time, timing the simulator
    /// (an evaluation's main table).
    Timed,
    /// Every script and its late twin, on every core (a study).
    Parallel,
    /// The scripts only, on every core: the yardstick is NaN (the bake's tuning, its
    /// progress shown unless quiet).
    NoYardstick { quiet: bool },
}

/// `prepare` for given scripts.
pub fn prepare_scripts<S: Simulator>(scene: &Scene, setup: &Setup<S>, frame_dt_s: f64, scripts: Vec<Script>, how: Simulate) -> Result<Truth> {
    let sim = &setup.simulator;
    let mut rest = sim.clone();
    rest.solve_static().map_err(|e| Error::simulation("rest state", e))?;
    let rest0 = rest.positions().to_vec();
    let steps_per_frame = ((frame_dt_s / sim.dt_s()).round() as usize).max(1);
    let render_rest = setup.render_positions(&rest0);
    let n = render_rest.len();
    let weights: Vec<f64> = match setup.embedding {
        None => sim.masses().to_vec(),
        Some(_) => vec![sim.masses().iter().sum::<f64>() / n as f64; n],
    };
    let delay = ((1.0 / 60.0) / frame_dt_s - 1e-9).ceil().max(1.0) as usize;
    let (mut frames, mut yardstick, mut jump_sim, mut hit_states) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let with_late = !matches!(how, Simulate::NoYardstick { .. });
    // Frames to simulate, shown as the stage's progress (the bake's tuning names itself
    // and is silent when the bake is quiet).
    let frames_in_all = scripts.iter().map(|s| s.frames as u64).sum::<u64>() * if with_late { 2 } else { 1 };
    let progress = match how {
        Simulate::NoYardstick { quiet } => crate::progress::bar(quiet, frames_in_all, "tuning: held-out scripts simulated, frames"),
        _ => crate::progress::bar(false, frames_in_all, "truth frames"),
    };
    let one = |script: &Script| -> Result<Simulated> {
        let t = Instant::now();
        let (truth, hits) = simulate(setup, &rest0, script, 0, scene, steps_per_frame, &progress)?;
        let seconds = t.elapsed().as_secs_f64();
        let late = if with_late { Some(simulate(setup, &rest0, script, delay, scene, steps_per_frame, &progress)?.0) } else { None };
        Ok((truth, hits, seconds, late))
    };
    let simulated: Vec<_> = match how {
        Simulate::Timed => scripts.iter().map(one).collect::<Result<_>>()?,
        Simulate::Parallel | Simulate::NoYardstick { .. } => scripts.par_iter().map(one).collect::<Result<_>>()?,
    };
    progress.finish_and_clear();
    let mut sim_s = 0.0;
    let mut frame_count = 0;
    for (truth, hits, seconds, late) in simulated {
        hit_states.push(hits);
        sim_s += seconds;
        frame_count += truth.len();
        let (mut late2, mut disp2, mut jump) = (0.0, 0.0, 0.0f64);
        for (f, frame) in truth.iter().enumerate() {
            for v in 0..n {
                late2 += late.as_ref().map_or(f64::NAN, |late| weights[v] * (late[f][v] - frame[v]).length_squared());
                disp2 += weights[v] * (frame[v] - render_rest[v]).length_squared();
                if f > 0 {
                    jump = jump.max((frame[v] - truth[f - 1][v]).length());
                }
            }
        }
        yardstick.push((late2 / disp2.max(1e-300)).sqrt());
        jump_sim.push(jump);
        frames.push(truth);
    }
    Ok(Truth {
        scripts,
        frames,
        yardstick,
        jump_sim,
        hit_states,
        render_rest,
        weights,
        frame_dt_s,
        simulator_ms_per_frame: 1e3 * sim_s / frame_count.max(1) as f64,
    })
}
