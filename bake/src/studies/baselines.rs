//! Run-time baselines on the same scripts as playback: the system linearised at rest in
//! r modes, stepped as the simulator steps, and the FEM itself restricted to the portrait's basis.
//! Both need the FEM (its modes and its reduced step).

use std::time::Instant;

use glam::DVec3;

use super::sweep::SweepPoint;
use crate::error::{Error, Result};
use crate::eval::Truth;
use crate::scene::{Scene, Setup};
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
        for v in 0..n {
            let mut u = DVec3::ZERO;
            for (phi, &e) in modes.iter().zip(&eta) {
                u += DVec3::new(phi[3 * v], phi[3 * v + 1], phi[3 * v + 2]) * e;
            }
            tet[v] = rest0[v] + u;
        }
        Ok(setup.render_positions(&tet))
    })
}

/// Scores a run-time baseline on the scripts of `truth`. `frame(first, hits)` applies this
/// frame's hits and advances the model one frame (`first`: start the script from rest),
/// returning render positions; its time is the baseline's run time per frame.
fn score_baseline(truth: &Truth, label: &str, r: usize, mut frame: impl FnMut(bool, &[u32]) -> Result<Vec<DVec3>>) -> Result<SweepPoint> {
    let (mut script_errors, mut seconds, mut frames_total) = (Vec::new(), 0.0, 0usize);
    for (script, frames) in truth.scripts.iter().zip(&truth.frames) {
        let (mut err2, mut disp2) = (0.0, 0.0);
        for (f, sim_frame) in frames.iter().enumerate() {
            let hits: Vec<u32> = script.hits_at(f).collect();
            let t = Instant::now();
            let positions = frame(f == 0, &hits)?;
            seconds += t.elapsed().as_secs_f64();
            for (v, p) in positions.iter().enumerate() {
                err2 += truth.weights[v] * (p - sim_frame[v]).length_squared();
                disp2 += truth.weights[v] * (sim_frame[v] - truth.render_rest[v]).length_squared();
            }
        }
        frames_total += frames.len();
        script_errors.push((err2 / disp2.max(1e-300)).sqrt());
    }
    Ok(SweepPoint {
        label: label.to_string(),
        mean_error: script_errors.iter().sum::<f64>() / script_errors.len().max(1) as f64,
        script_errors,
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
pub fn reduced_simulation_baseline(truth: &Truth, scene: &Scene, setup: &Setup<FemSimulator>, modes: &[Vec<f64>]) -> Result<SweepPoint> {
    let mut rest = setup.simulator.clone();
    rest.solve_static().map_err(|e| Error::simulation("rest state", e))?;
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
            s.apply_impulse(&impulse).map_err(|e| Error::simulation(format!("hit {e_index}", e_index = e), e))?;
            s.restrict_state(&subspace);
            s.set_force(setup.excitation_force[e as usize]).map_err(|e| Error::simulation("force", e))?;
        }
        for _ in 0..steps_per_frame {
            s.step_reduced(&subspace).map_err(|e| Error::simulation("reduced simulation", e))?;
        }
        Ok(setup.render_positions(s.positions()))
    })
}
