//! Run-time baselines on the same scripts as playback: the system linearised at rest in
//! r modes, stepped as the simulator steps, and the FEM itself restricted to the portrait's basis.
//! Both need the FEM (its modes and its reduced step).

use std::time::Instant;

use glam::DVec3;

use super::sweep::SweepPoint;
use crate::error::{Error, Result};
use crate::eval::Truth;
use crate::scene::{Scene, Setup};
use crate::sim::cubature::{self, CubatureModel};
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
    let impulses: Vec<Vec<f64>> = scene
        .excitations
        .iter()
        .map(|e| {
            let region = e.region.region();
            let dv = DVec3::new(e.delta_velocity_m_s[0], e.delta_velocity_m_s[1], e.delta_velocity_m_s[2]);
            project(&|v| if region.contains(&rest_shape[v]) { dv } else { DVec3::ZERO })
        })
        .collect();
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
        let t = Instant::now();
        if first {
            eta.fill(0.0);
            eta_dot.fill(0.0);
            force = 0;
        }
        for &e in hits {
            eta_dot.iter_mut().zip(&impulses[e as usize]).for_each(|(v, j)| *v += j);
            force = setup.excitation_force[e as usize];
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
fn score_baseline(truth: &Truth, label: &str, r: usize, mut frame: impl FnMut(bool, &[u32]) -> Result<(Vec<DVec3>, f64)>) -> Result<SweepPoint> {
    let (mut script_errors, mut seconds, mut model_seconds, mut frames_total) = (Vec::new(), 0.0, 0.0, 0usize);
    for (script, frames) in truth.scripts.iter().zip(&truth.frames) {
        let (mut err2, mut disp2) = (0.0, 0.0);
        for (f, sim_frame) in frames.iter().enumerate() {
            let hits: Vec<u32> = script.hits_at(f).collect();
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
        let t = Instant::now();
        if first {
            s = rest.clone();
        }
        for &e in hits {
            let impulse = scene.excitations[e as usize].impulse(s.rest_positions(), s.masses());
            s.apply_impulse(&impulse).map_err(|e| Error::simulation(format!("hit {e_index}", e_index = e), e))?;
            s.restrict_state(&subspace);
            s.set_force(setup.excitation_force[e as usize]).map_err(|e| Error::simulation("force", e))?;
        }
        for _ in 0..steps_per_frame {
            s.step_reduced(&subspace).map_err(|e| Error::simulation("reduced simulation", e))?;
        }
        let model_s = t.elapsed().as_secs_f64();
        Ok((setup.render_positions(s.positions()), model_s))
    })
}

/// What the cubature baseline was built from: its tets, their fit on the training poses,
/// the contact vertices, and the seconds training took.
#[derive(Clone, Debug)]
pub struct CubatureFit {
    pub tets: usize,
    pub training_error: f64,
    pub contacts: usize,
    pub training_s: f64,
    pub iterations_per_step: f64,
}

/// The cubature model of `sim` in `modes`, trained on `poses` with at most `max_tets`
/// tets (or until they miss 0.1% of the reduced forces); contact vertices within 2% of
/// the body's size of an obstacle in some pose.
fn cubature_model(sim: &FemSimulator, modes: &[Vec<f64>], poses: &[Vec<f64>], rest_states: &[Vec<f64>], max_tets: usize) -> CubatureModel {
    let cubature = cubature::train(sim, modes, poses, max_tets, 1e-3);
    CubatureModel::new(sim, modes, &cubature, rest_states, poses, 0.02 * sim.mesh().bounding_box_diagonal())
}

/// Run-time baseline: the reduced model with cubature (`sim::cubature`), trained on
/// `poses` (states of the bake's own library, in the portrait's coordinates, never the
/// held-out scripts), with at most `max_tets` tets; `rest_states` in q per force.
pub fn cubature_baseline(
    truth: &Truth,
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    modes: &[Vec<f64>],
    poses: &[Vec<f64>],
    rest_states: &[Vec<f64>],
    max_tets: usize,
) -> Result<(SweepPoint, CubatureFit)> {
    let sim = &setup.simulator;
    let t = Instant::now();
    let model = cubature_model(sim, modes, poses, rest_states, max_tets);
    let mut fit = CubatureFit {
        tets: model.tet_count(),
        training_error: model.training_error,
        contacts: model.contact_count(),
        training_s: t.elapsed().as_secs_f64(),
        iterations_per_step: 0.0,
    };
    let steps_per_frame = ((truth.frame_dt_s / sim.dt_s()).round() as usize).max(1);
    let impulses: Vec<Vec<f64>> = scene.excitations.iter().map(|e| CubatureModel::impulse(modes, &e.impulse(sim.rest_positions(), sim.masses()))).collect();
    let mut state = model.rest(0);
    let label = format!("cubature r={} tets={}", modes.len(), fit.tets);
    let point = score_baseline(truth, &label, modes.len(), |first, hits| {
        let t = Instant::now();
        if first {
            state = model.rest(0);
        }
        for &e in hits {
            state.v.iter_mut().zip(&impulses[e as usize]).for_each(|(v, j)| *v += j);
            state.force = setup.excitation_force[e as usize];
        }
        for _ in 0..steps_per_frame {
            model.step(&mut state).map_err(|e| Error::simulation("cubature model", e))?;
        }
        let model_s = t.elapsed().as_secs_f64();
        Ok((setup.render_positions(&CubatureModel::positions(sim.rest_positions(), modes, &state.q)), model_s))
    })?;
    let (iterations, steps) = model.iterations_taken.get();
    fit.iterations_per_step = iterations as f64 / steps.max(1) as f64;
    Ok((point, fit))
}

/// Run-time method: the portrait's playback, and the cubature model from the first hit
/// that lands on a moving body until the body is back at force 0's rest (within the
/// portrait's rest tolerance, in the lookup's metric): a body at rest and a single hit
/// from rest cost what playback costs, a burst what the model costs. Returns the point
/// and the model's mean µs per frame while it runs, with the fraction of frames it ran.
#[allow(clippy::too_many_arguments)]
pub fn switched_baseline(
    truth: &Truth,
    scene: &Scene,
    setup: &Setup<FemSimulator>,
    portrait_bytes: &[u8],
    modes: &[Vec<f64>],
    poses: &[Vec<f64>],
    rest_states: &[Vec<f64>],
    max_tets: usize,
) -> Result<(SweepPoint, f64, f64)> {
    let portrait = quaver::Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let sim = &setup.simulator;
    let model = cubature_model(sim, modes, poses, rest_states, max_tets);
    let meta = portrait.meta();
    let (tau_c, tolerance, frame_dt) = (f64::from(meta.tau_c_s), f64::from(meta.rest_tolerance), truth.frame_dt_s as f32);
    let steps_per_frame = ((truth.frame_dt_s / sim.dt_s()).round() as usize).max(1);
    let impulses: Vec<Vec<f64>> = scene.excitations.iter().map(|e| CubatureModel::impulse(modes, &e.impulse(sim.rest_positions(), sim.masses()))).collect();
    let n = meta.vertex_count;
    let mut buffer = vec![0.0; quaver::Player::buffer_len(&portrait)];
    let mut player = quaver::Player::new(portrait, &mut buffer).map_err(|s| Error::player("player", s))?;
    let mut modelled: Option<cubature::ReducedState> = None;
    let (mut model_seconds, mut model_frames, mut frames) = (0.0, 0usize, 0usize);
    let mut xyz = vec![0.0f32; 3 * n as usize];
    let label = format!("switched r={} tets={}", modes.len(), model.tet_count());
    let point = score_baseline(truth, &label, modes.len(), |first, hits| {
        let t = Instant::now();
        if first {
            player.reset().map_err(|s| Error::player("reset", s))?;
            modelled = None;
        }
        for &e in hits {
            if modelled.is_none() && !player.is_at_rest() {
                let to_f64 = |x: &[f32]| x.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
                let mut state = model.rest(player.state().force() as usize);
                state.q = to_f64(player.reduced_state());
                state.v = to_f64(player.reduced_velocity());
                modelled = Some(state);
            }
            match modelled.as_mut() {
                Some(state) => {
                    state.v.iter_mut().zip(&impulses[e as usize]).for_each(|(v, j)| *v += j);
                    state.force = setup.excitation_force[e as usize];
                }
                None => player.excite(e).map_err(|s| Error::player(format!("excite {e}"), s))?,
            }
        }
        frames += 1;
        let positions = match modelled.as_mut() {
            Some(state) => {
                for _ in 0..steps_per_frame {
                    model.step(state).map_err(|e| Error::simulation("cubature model", e))?;
                }
                let rest = model.rest(state.force);
                let d2: f64 =
                    state.q.iter().zip(&rest.q).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() + tau_c * tau_c * state.v.iter().map(|v| v * v).sum::<f64>();
                let positions = CubatureModel::positions(sim.rest_positions(), modes, &state.q);
                if state.force == 0 && d2.sqrt() <= tolerance {
                    modelled = None;
                    player.reset().map_err(|s| Error::player("reset", s))?;
                }
                let seconds = t.elapsed().as_secs_f64();
                model_seconds += seconds;
                model_frames += 1;
                return Ok((setup.render_positions(&positions), seconds));
            }
            None => {
                player.advance(frame_dt).map_err(|s| Error::player("advance", s))?;
                let seconds = t.elapsed().as_secs_f64();
                player.positions(0, n, &mut xyz).map_err(|s| Error::player("positions", s))?;
                (xyz.chunks_exact(3).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect(), seconds)
            }
        };
        Ok(positions)
    })?;
    Ok((point, 1e6 * model_seconds / model_frames.max(1) as f64, model_frames as f64 / frames.max(1) as f64))
}
