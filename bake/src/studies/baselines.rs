//! Run-time baselines on the same scripts as playback: the system linearised at rest in
//! r modes, stepped as the simulator steps; the FEM itself restricted to the portrait's
//! basis, every element; and the same with cubature (`sim::cubature`), alone or switched
//! on beside playback. All need the FEM (its modes and its reduced step). A hit strikes
//! with its own impulse (`eval::hit_impulse`: strengths and mixes included), projected
//! before the frame's clock starts, as a player would store it.

use std::time::Instant;

use glam::DVec3;

use super::sweep::SweepPoint;
use crate::error::{Error, Result};
use crate::eval::{hit_impulse, Hit, Truth};
use crate::scene::{Scene, Setup};
use crate::sim::cubature::{self, CubatureModel, ReducedState};
use crate::sim::{FemSimulator, Simulator};
use crate::transport::backward_euler_step;

/// Run-time baseline: r modes of the system linearised at rest R₀, each stepped as the
/// simulator steps (backward Euler at the scene's dt, modal Rayleigh damping; an impulse
/// is a modal velocity jump Φᵀ I; a force field a modal static offset), on the scripts of
/// `truth`. Integrated exactly instead, the modes a soft body's truth loses to backward
/// Euler's own damping at dt = 1/60 s ring on, and the baseline measures that instead of
/// what linearising costs (on the teapot 231% off a single hit from rest).
pub fn linear_modal_baseline(truth: &Truth, scene: &Scene, setup: &Setup<FemSimulator>, r: usize) -> Result<SweepPoint> {
    let mut sim = setup.simulator.clone();
    sim.solve_static().map_err(|e| Error::simulation("rest state", e))?;
    let rest0 = sim.positions().to_vec();
    let (omegas, modes) = sim.linear_modes(r, 40).map_err(|e| Error::simulation("linear modes", e))?;
    let (alpha, beta) = (scene.material.mass_damping_per_s, scene.material.stiffness_damping_s);
    let steps_per_frame = ((truth.frame_dt_s / sim.dt_s()).round() as usize).max(1);
    let propagators: Vec<_> = omegas.iter().map(|&w| backward_euler_step(w * w, alpha + beta * w * w, sim.dt_s())).collect();
    let masses = sim.masses().to_vec();
    let rest_shape = sim.rest_positions().to_vec();
    let n = rest0.len();
    // Modal projections of every excitation's impulse and every force field.
    let project = |field: &dyn Fn(usize) -> DVec3| -> Vec<f64> {
        modes.iter().map(|phi| (0..n).map(|v| masses[v] * (0..3).map(|a| phi[3 * v + a] * field(v)[a]).sum::<f64>()).sum()).collect()
    };
    // Φᵀ I of a hit's impulse I (a momentum per vertex).
    let modal_impulse = |hit: &Hit| -> Vec<f64> { CubatureModel::impulse(&modes, &hit_impulse(scene, hit, &rest_shape, &masses)) };
    let mut offsets: Vec<Vec<f64>> = vec![vec![0.0; modes.len()]];
    for f in &scene.forces {
        let region = f.region.region();
        let a = DVec3::new(f.acceleration_m_s2[0], f.acceleration_m_s2[1], f.acceleration_m_s2[2]);
        let force = project(&|v| if region.contains(&rest_shape[v]) { a } else { DVec3::ZERO });
        offsets.push(force.iter().zip(&omegas).map(|(f, w)| f / (w * w).max(1e-300)).collect());
    }
    let (mut eta, mut eta_dot, mut force) = (vec![0.0f64; modes.len()], vec![0.0f64; modes.len()], 0usize);
    let mut tet = rest0.clone();
    score_baseline(truth, &format!("linear modal r={}", modes.len()), modes.len(), |first, hits| {
        let jumps: Vec<Vec<f64>> = hits.iter().map(modal_impulse).collect();
        let t = Instant::now();
        if first {
            eta.fill(0.0);
            eta_dot.fill(0.0);
            force = 0;
        }
        for (hit, jump) in hits.iter().zip(&jumps) {
            eta_dot.iter_mut().zip(jump).for_each(|(v, j)| *v += j);
            force = setup.excitation_force[hit.excitation as usize];
        }
        for i in 0..modes.len() {
            let c = offsets[force][i];
            let (mut x, mut v) = (eta[i] - c, eta_dot[i]);
            let p = propagators[i];
            for _ in 0..steps_per_frame {
                (x, v) = (p[(0, 0)] * x + p[(0, 1)] * v, p[(1, 0)] * x + p[(1, 1)] * v);
            }
            eta[i] = c + x;
            eta_dot[i] = v;
        }
        let model_s = t.elapsed().as_secs_f64();
        for v in 0..n {
            let mut u = DVec3::ZERO;
            for (phi, &e) in modes.iter().zip(&eta) {
                u += DVec3::new(phi[3 * v], phi[3 * v + 1], phi[3 * v + 2]) * e;
            }
            tet[v] = rest0[v] + u;
        }
        Ok((setup.render_positions(&tet), model_s))
    })
}

/// Scores a run-time baseline on the scripts of `truth`. `frame(first, hits)` applies this
/// frame's hits and advances the model one frame (`first`: start the script from rest),
/// returning render positions and the seconds its model took without making them: the
/// baseline's run time per frame, the rest its reconstruction.
fn score_baseline(truth: &Truth, label: &str, r: usize, mut frame: impl FnMut(bool, &[Hit]) -> Result<(Vec<DVec3>, f64)>) -> Result<SweepPoint> {
    let (mut script_errors, mut seconds, mut model_seconds, mut frames_total) = (Vec::new(), 0.0, 0.0, 0usize);
    for (script, frames) in truth.scripts.iter().zip(&truth.frames) {
        let (mut err2, mut disp2) = (0.0, 0.0);
        for (f, sim_frame) in frames.iter().enumerate() {
            let hits: Vec<Hit> = script.struck_at(f).collect();
            let t = Instant::now();
            let (positions, model_s) = frame(f == 0, &hits)?;
            seconds += t.elapsed().as_secs_f64();
            model_seconds += model_s;
            for (v, p) in positions.iter().enumerate() {
                err2 += truth.weights[v] * (p - sim_frame[v]).length_squared();
                disp2 += truth.weights[v] * (sim_frame[v] - truth.render_rest[v]).length_squared();
            }
        }
        frames_total += frames.len();
        script_errors.push((err2 / disp2.max(1e-300)).sqrt());
    }
    let per_frame_ns = |s: f64| 1e9 * s / frames_total.max(1) as f64;
    Ok(SweepPoint {
        label: label.to_string(),
        mean_error: script_errors.iter().sum::<f64>() / script_errors.len().max(1) as f64,
        script_errors,
        player_ns_per_frame: per_frame_ns(model_seconds),
        reconstruction_ns_per_frame: per_frame_ns((seconds - model_seconds).max(0.0)),
        portrait_bytes: 0,
        r,
    })
}

/// Run-time baseline: the full FEM restricted to the portrait's own basis (x = X + Φ q,
/// Newton on the r × r projected system; impulses and the start state projected into the
/// basis), on the scripts of `truth`. It evaluates every element each iteration (no
/// cubature), so it shows what the basis alone buys without the precomputed library.
pub fn reduced_simulation_baseline(truth: &Truth, scene: &Scene, setup: &Setup<FemSimulator>, modes: &[Vec<f64>]) -> Result<SweepPoint> {
    let mut rest = setup.simulator.clone();
    rest.solve_static().map_err(|e| Error::simulation("rest state", e))?;
    let subspace = rest.subspace(modes);
    rest.restrict_state(&subspace);
    let steps_per_frame = ((truth.frame_dt_s / rest.dt_s()).round() as usize).max(1);
    let mut s = rest.clone();
    score_baseline(truth, &format!("reduced simulation r={}", subspace.rank()), subspace.rank(), |first, hits| {
        let impulses: Vec<Vec<DVec3>> = hits.iter().map(|hit| hit_impulse(scene, hit, rest.rest_positions(), rest.masses())).collect();
        let t = Instant::now();
        if first {
            s = rest.clone();
        }
        for (hit, impulse) in hits.iter().zip(&impulses) {
            let e = hit.excitation;
            s.apply_impulse(impulse).map_err(|err| Error::simulation(format!("hit {e}"), err))?;
            s.restrict_state(&subspace);
            s.set_force(setup.excitation_force[e as usize]).map_err(|err| Error::simulation("force", err))?;
        }
        for _ in 0..steps_per_frame {
            s.step_reduced(&subspace).map_err(|e| Error::simulation("reduced simulation", e))?;
        }
        let model_s = t.elapsed().as_secs_f64();
        Ok((setup.render_positions(s.positions()), model_s))
    })
}

/// A cubature model trained for a portrait, and what it was made from.
pub struct Cubature {
    pub model: CubatureModel,
    /// The tets' miss of the reduced forces on the training poses.
    pub training_error: f64,
    pub training_s: f64,
    /// The most tets it was allowed.
    pub max_tets: usize,
}

/// The models `quaver eval` measures, trained once for all its studies: the portrait's
/// basis over the simulation mesh, its training poses (states of the bake's own
/// library, never the held-out scripts) and one cubature per allowance of tets.
pub struct Models {
    pub modes: Vec<Vec<f64>>,
    pub poses: usize,
    pub cubatures: Vec<Cubature>,
}

impl Models {
    /// At most `tets_per_mode × r` tets each (or until they miss 0.1% of the reduced
    /// forces); contact vertices as `CONTACT_REACH` says. `rest_states` in q per force.
    pub fn train(sim: &FemSimulator, modes: Vec<Vec<f64>>, poses: &[Vec<f64>], rest_states: &[Vec<f64>], tets_per_mode: &[usize]) -> Self {
        let cubatures = tets_per_mode
            .iter()
            .map(|&per_mode| {
                let (t, max_tets) = (Instant::now(), per_mode * modes.len());
                let cubature = cubature::train(sim, &modes, poses, max_tets, 1e-3);
                let model = CubatureModel::new(sim, &modes, &cubature, rest_states, poses, CONTACT_REACH);
                Cubature { model, training_error: cubature.relative_error, training_s: t.elapsed().as_secs_f64(), max_tets }
            })
            .collect();
        Self { modes, poses: poses.len(), cubatures }
    }
}

/// Contact vertices: those an obstacle is within this many times the farthest they move in
/// the training poses.
const CONTACT_REACH: f64 = 1.5;

/// When a switched player hands a hit to the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Switch {
    /// Never: the model plays every frame from rest.
    Always,
    /// When the hit lands on a moving body, or has no IRF of its own (a strength or a
    /// mix between the baked ones); until the body is back at force 0's rest: the last
    /// hit's IRF over and the state within a tenth of the rest tolerance.
    Switched,
}

/// What one run of a cubature model gave: its point, its mean µs per frame while it ran,
/// the fraction of frames it ran, and its iterations a step.
pub struct ModelRun {
    pub point: SweepPoint,
    pub while_on_us: f64,
    pub share_on: f64,
    pub iterations_per_step: f64,
}

/// Run-time method: `cubature`'s model, alone (`Switch::Always`) or beside the portrait's
/// playback (`Switch::Switched`: the model from a hit that lands on a moving body or
/// has no IRF of its own until the body is back at force 0's rest: the last hit's IRF
/// duration past and the state within a tenth of the portrait's rest tolerance in the
/// lookup's metric (the player drops up to a whole tolerance at an IRF's end: handed
/// back there, the teapot's mixes from rest played 4.3% off against the model's 1.5%
/// alone; at a tenth, 2.2%); playback plays every other frame, so a body at rest and a
/// palette hit from rest cost what playback costs). `cubature` is one of
/// `models`'.
pub fn cubature_baseline(
    truth: &Truth,
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    portrait_bytes: &[u8],
    models: &Models,
    cubature: &Cubature,
    switch: Switch,
) -> Result<ModelRun> {
    let modes = &models.modes;
    let portrait = quaver::Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let (sim, model) = (&setup.simulator, &cubature.model);
    let taken_before = model.iterations_taken.get();
    let meta = portrait.meta();
    let (tau_c, tolerance, frame_dt) = (f64::from(meta.tau_c_s), f64::from(meta.rest_tolerance), truth.frame_dt_s as f32);
    let steps_per_frame = ((truth.frame_dt_s / sim.dt_s()).round() as usize).max(1);
    let n = meta.vertex_count;
    let mut buffer = vec![0.0; quaver::Player::buffer_len(&portrait)];
    let mut player = quaver::Player::new(portrait, &mut buffer).map_err(|s| Error::player("player", s))?;
    let mut modelled: Option<ReducedState> = None;
    // Seconds the model has still to run before it may hand back: the last hit's IRF.
    let mut playing_s = 0.0f64;
    let (mut model_seconds, mut model_frames, mut frames) = (0.0, 0usize, 0usize);
    let mut xyz = vec![0.0f32; 3 * n as usize];
    let label = format!("cubature r={} tets={} {switch:?}", modes.len(), model.tet_count());
    let point = score_baseline(truth, &label, modes.len(), |first, hits| {
        let jumps: Vec<Vec<f64>> = hits.iter().map(|hit| CubatureModel::impulse(modes, &hit_impulse(scene, hit, sim.rest_positions(), sim.masses()))).collect();
        let t = Instant::now();
        if first {
            player.reset().map_err(|s| Error::player("reset", s))?;
            modelled = (switch == Switch::Always).then(|| model.rest(0));
        }
        for (hit, jump) in hits.iter().zip(&jumps) {
            let own_irf = hit.strength.is_none() && hit.mix.is_none();
            if modelled.is_none() && !(player.is_at_rest() && own_irf) {
                let to_f64 = |x: &[f32]| x.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
                let mut state = model.rest(player.state().force() as usize);
                state.q = to_f64(player.reduced_state());
                state.v = to_f64(player.reduced_velocity());
                modelled = Some(state);
            }
            match modelled.as_mut() {
                Some(state) => {
                    state.v.iter_mut().zip(jump).for_each(|(v, j)| *v += j);
                    state.force = setup.excitation_force[hit.excitation as usize];
                    playing_s = f64::from(portrait.excitation_duration_s(hit.excitation).unwrap_or(0.0));
                }
                None => player.excite(hit.excitation).map_err(|s| Error::player(format!("excite {}", hit.excitation), s))?,
            }
        }
        frames += 1;
        if let Some(state) = modelled.as_mut() {
            for _ in 0..steps_per_frame {
                model.step(state).map_err(|e| Error::simulation("cubature model", e))?;
            }
            let rest = model.rest(state.force);
            let d2 = state.q.iter().zip(&rest.q).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() + tau_c * tau_c * state.v.iter().map(|v| v * v).sum::<f64>();
            let positions = CubatureModel::positions(sim.rest_positions(), modes, &state.q);
            playing_s -= truth.frame_dt_s;
            if switch == Switch::Switched && playing_s <= 0.0 && state.force == 0 && d2.sqrt() <= 0.1 * tolerance {
                modelled = None;
                player.reset().map_err(|s| Error::player("reset", s))?;
            }
            let seconds = t.elapsed().as_secs_f64();
            model_seconds += seconds;
            model_frames += 1;
            return Ok((setup.render_positions(&positions), seconds));
        }
        player.advance(frame_dt).map_err(|s| Error::player("advance", s))?;
        let seconds = t.elapsed().as_secs_f64();
        player.positions(0, n, &mut xyz).map_err(|s| Error::player("positions", s))?;
        Ok((xyz.chunks_exact(3).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect(), seconds))
    })?;
    let taken = model.iterations_taken.get();
    Ok(ModelRun {
        point,
        while_on_us: 1e6 * model_seconds / model_frames.max(1) as f64,
        share_on: model_frames as f64 / frames.max(1) as f64,
        iterations_per_step: (taken.0 - taken_before.0) as f64 / (taken.1 - taken_before.1).max(1) as f64,
    })
}
