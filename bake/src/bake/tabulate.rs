//! Tabulation: every sampled IRF projected onto the basis, the render mesh carried,
//! τ_c and λ from the rules of thumb, each force linearised: the portrait's data.

use glam::DVec3;
use rayon::prelude::*;

use super::BakeReport;
use crate::pack::{Entry, ExcitationData, ForceData, IrfData, PortraitData};
use crate::reduce::Basis;
use crate::sample::{Checkpoints, Run};
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

#[allow(clippy::too_many_arguments)]
pub(super) fn tabulate<S: Simulator>(
    scene: &Scene,
    setup: &Setup<S>,
    basis: &Basis,
    mass: &[f64],
    checkpoints: &Checkpoints,
    runs: &[Run],
    rest_u: &[Vec<f32>],
    report: &mut BakeReport,
) -> PortraitData {
    let (sim, embedding) = (&setup.simulator, &setup.embedding);
    let r = basis.rank();
    let rest = sim.rest_positions();
    // Render vertices: the tet vertices, or the surface carried barycentrically.
    let (rest_positions, render_basis): (Vec<f32>, Vec<f32>) = match embedding {
        None => (
            rest.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
            (0..rest.len()).flat_map(|v| (0..r).flat_map(move |i| (0..3).map(move |a| basis.modes[i][3 * v + a] as f32))).collect(),
        ),
        Some(e) => {
            let carried = e.apply(rest);
            let positions = carried.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
            let mut u = Vec::with_capacity(e.corners.len() * r * 3);
            for vertex in 0..e.corners.len() {
                for mode in &basis.modes {
                    for a in 0..3 {
                        u.push(e.apply_field(mode, a, vertex) as f32);
                    }
                }
            }
            (positions, u)
        }
    };
    report.render_vertices = rest_positions.len() / 3;
    let dim = 3 * rest.len();
    let rest_q: Vec<Vec<f32>> = rest_u.iter().map(|u| basis.project(mass, u)).collect();
    let mut sum_q2 = 0.0f64;
    let mut sum_v2 = 0.0f64;
    let mut projected: Vec<IrfData> = Vec::new();
    for &run in runs {
        let irfs = checkpoints.load(run).map(|(irfs, _)| irfs).unwrap_or_default();
        projected.par_extend(irfs.par_iter().map(|irf| {
            let q: Vec<f32> = irf.u.chunks_exact(dim).flat_map(|u| basis.project(mass, u)).collect();
            let qdot: Vec<f32> = irf.v.chunks_exact(dim).flat_map(|v| basis.project(mass, v)).collect();
            let mut start = basis.project(mass, &irf.start_u);
            start.extend(basis.project(mass, &irf.start_v));
            IrfData { entry: irf.entry, start, q, qdot }
        }));
    }
    for irf in &projected {
        // Motion about the rest state of the force the IRF plays under.
        let force = match irf.entry {
            Entry::Excitation(e) => scene.force_index(e as usize),
            Entry::Continuation(k) => k as usize,
        };
        sum_q2 += irf.q.chunks_exact(r).flat_map(|row| row.iter().zip(&rest_q[force]).map(|(a, b)| ((a - b) as f64).powi(2))).sum::<f64>();
        sum_v2 += irf.qdot.iter().map(|x| (*x as f64).powi(2)).sum::<f64>();
    }
    // An IRF whose start is bit for bit an earlier one's of the same entry is never
    // played: the lookup breaks ties by the lowest index, and the packer keeps the bake's
    // order within an entry. Walks that draw the same excitations at the same moments
    // repeat each other until their draws part (and, in a library without hits from
    // rest, every walk opening with one excitation repeats the first). Dropped after
    // τ_c, so playback is bit for bit what it is with them.
    let mut seen = std::collections::BTreeSet::new();
    let simulated = projected.len();
    projected.retain(|irf| seen.insert((irf.entry, irf.start.iter().map(|x| x.to_bits()).collect::<Vec<u32>>())));
    report.repeated_irfs = simulated - projected.len();
    report.excitation_irfs = projected.iter().filter(|i| matches!(i.entry, Entry::Excitation(_))).count();
    report.continuation_irfs = projected.len() - report.excitation_irfs;
    // τ_c = RMS|q| / RMS|q̇| ≈ 1/ω of the dominant motion, so positions and velocities
    // weigh alike in the lookup; λ = 1/(π τ_c) halves a mismatch in about a third of
    // that motion's period, fast enough to stay on the IRF, slow enough not to pop.
    let tau_c = (sum_q2 / sum_v2.max(1e-300)).sqrt().clamp(1e-4, 1e3) as f32;
    let lambda = (1.0 / (std::f32::consts::PI * tau_c)).min(1e6);
    report.tau_c_s = tau_c;
    report.lambda_per_s = lambda;
    // The player comes to rest below a mass-RMS distance of a quarter of what the walks
    // call near rest (every vertex within rest_fraction × extent), or sooner when rest is
    // nearer than every continuation's start. Coarser, it stops motion the eye still
    // sees: at 2× (the rule before) the demo's single hits lost 60% of their squared
    // error to rest.
    let total_mass: f64 = mass.iter().sum::<f64>() / 3.0;
    let rest_tolerance = (0.25 * total_mass.sqrt() * scene.sampling.rest_fraction * sim.extent_m()) as f32;
    PortraitData {
        reduced_dim: r,
        rest_positions,
        basis: render_basis,
        sample_dt_s: (sim.dt_s() * scene.sampling.sample_every as f64) as f32,
        tau_c_s: tau_c,
        lambda_per_s: lambda,
        rest_tolerance,
        forces: rest_q.into_iter().zip(linear_transport(sim, basis, rest_u)).map(|(rest_q, transport)| ForceData { rest_q, transport }).collect(),
        excitations: scene
            .excitations
            .iter()
            .enumerate()
            .map(|(i, e)| ExcitationData {
                name: e.name.clone(),
                force: scene.force_index(i) as u32,
                duration_s: e.duration_s as f32,
                strength: scene.has_strength_families().then_some((e.family as u32, e.scale as f32)),
                mix: e.mix.as_ref().map(|m| (m.a as u32, m.b as u32, m.weight as f32)),
            })
            .collect(),
        irfs: projected,
        triangles: setup.triangles.iter().map(|t| t.map(|v| v as u32)).collect(),
        transfer: None,
        up: scene.up(),
        render: setup.asset.as_ref().map(|a| a.render_mesh().0),
        hits: Some(scene.excitations.iter().map(|e| crate::pack::hits::landing(rest, &e.impulse_at(1.0, rest, sim.masses()))).collect()),
    }
}

/// Per force, the simulator's dynamics linearised about its rest state (displacements
/// `rest_u`) in the basis, as `LTRN` stores them; empty where it cannot linearise.
fn linear_transport<S: Simulator>(sim: &S, basis: &Basis, rest_u: &[Vec<f32>]) -> Vec<Vec<f32>> {
    rest_u
        .iter()
        .map(|u| {
            let mut at_rest = sim.clone();
            let x: Vec<DVec3> =
                sim.rest_positions().iter().zip(u.chunks_exact(3)).map(|(p, d)| *p + DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64)).collect();
            at_rest.set_state(&x, &vec![DVec3::ZERO; x.len()]).ok()?;
            at_rest.linear_dynamics(&basis.modes).map(|d| crate::transport::modal_generators(&d))
        })
        .map(Option::unwrap_or_default)
        .collect()
}
