//! The simulator against physics: beam theory, analytic frequencies, energy behaviour,
//! the patch test, and resting contact.

use glam::DVec3;
use nalgebra::Matrix3;
use quaver_bake::sim::fem::Region;
use quaver_bake::sim::generate::beam;
use quaver_bake::sim::material::{Material, Model};
use quaver_bake::sim::mesh::{dv, na, Lattice, TetMesh};
use quaver_bake::sim::obstacle::Obstacle;
use quaver_bake::sim::{FemSimulator, SimConfig, Simulator};

const E: f64 = 3e8;
const RHO: f64 = 1000.0;
const G: f64 = 9.81;
const L: f64 = 1.0;
const H: f64 = 0.1;

fn cantilever(cells_through: usize, model: Model) -> FemSimulator {
    let mesh = beam(L, H, H, cells_through);
    let mut config = SimConfig::new(Material::new(model, E, 0.0).unwrap(), RHO, 1e-3);
    config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
    FemSimulator::new(mesh, config).unwrap()
}

fn tip_deflection(sim: &FemSimulator) -> f64 {
    // Mean z displacement of the vertices at the free end.
    let rest = sim.rest_positions();
    let tip: Vec<usize> = (0..rest.len()).filter(|&i| rest[i].x > L - 1e-9).collect();
    tip.iter().map(|&i| sim.positions()[i].z - rest[i].z).sum::<f64>() / tip.len() as f64
}

/// Euler–Bernoulli: δ = qL⁴ / 8EI with q = ρgA, I = h⁴/12.
fn euler_bernoulli_tip() -> f64 {
    let q = RHO * G * H * H;
    let i = H.powi(4) / 12.0;
    q * L.powi(4) / (8.0 * E * i)
}

#[test]
fn cantilever_tip_deflection_matches_euler_bernoulli() {
    let expected = euler_bernoulli_tip();
    let mut errors = Vec::new();
    for cells in [2, 4, 8] {
        let mut sim = cantilever(cells, Model::StableNeoHookean);
        sim.solve_static().unwrap();
        let tip = -tip_deflection(&sim);
        errors.push((tip - expected).abs() / expected);
        println!("{cells} cells through: tip {tip:.5e} m vs Euler–Bernoulli {expected:.5e} m ({:+.2}%)", 100.0 * (tip / expected - 1.0));
    }
    // Linear tets are too stiff in bending; refinement must approach the beam theory.
    assert!(errors[2] < errors[1] && errors[1] < errors[0], "no convergence under refinement: {errors:?}");
    assert!(errors[2] < 0.05, "refined mesh is {:.1}% off Euler–Bernoulli", 100.0 * errors[2]);
}

#[test]
fn cantilever_first_frequency_matches_the_analytic_value() {
    // f₁ = (1.8751²/2π) √(EI/ρA) / L².
    let i = H.powi(4) / 12.0;
    let analytic = 1.875_104_f64.powi(2) / (2.0 * std::f64::consts::PI) * (E * i / (RHO * H * H)).sqrt() / (L * L);
    let mut sim = cantilever(8, Model::StableNeoHookean);
    let f = sim.lowest_natural_frequency_hz(60).unwrap();
    println!("first natural frequency {f:.4} Hz vs analytic {analytic:.4} Hz ({:+.2}%)", 100.0 * (f / analytic - 1.0));
    assert!((f / analytic - 1.0).abs() < 0.04, "f1 = {f} Hz, analytic {analytic} Hz");
}

#[test]
fn without_damping_or_gravity_energy_after_an_impulse_never_grows() {
    for model in [Model::StableNeoHookean, Model::Corotational] {
        let mesh = beam(0.5, 0.1, 0.1, 2);
        let mut config = SimConfig::new(Material::new(model, 1e5, 0.3).unwrap(), RHO, 1.0 / 200.0);
        config.gravity_m_s2 = DVec3::ZERO;
        config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
        let mut sim = FemSimulator::new(mesh, config).unwrap();
        let impulse: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| DVec3::new(0.0, 0.0, 1.0) * (*m * p.x)).collect();
        sim.apply_impulse(&impulse).unwrap();
        let e0 = sim.mechanical_energy();
        let mut previous = e0;
        for step in 0..400 {
            sim.step().unwrap();
            let e = sim.mechanical_energy();
            assert!(e.is_finite());
            // Backward Euler dissipates: energy may only fall (within Newton's tolerance).
            assert!(e <= previous * (1.0 + 1e-6) + 1e-12, "{model:?}: energy rose at step {step}: {previous} → {e}");
            previous = e;
        }
        println!("{model:?}: energy after 400 steps of 5 ms: {:.1}% of the initial {e0:.4e} J", 100.0 * previous / e0);
        assert!(previous > 0.0);
    }
}

#[test]
fn patch_test_uniform_stretch_gives_uniform_stress_and_no_interior_force() {
    // An irregular mesh: a lattice with interior vertices displaced.
    let lattice = Lattice { origin: DVec3::ZERO, cell: 0.25, dims: [4, 4, 4] };
    let mut mesh: TetMesh = lattice.tetrahedralize(|_| true);
    let interior = |p: &DVec3| (0..3).all(|a| p[a] > 1e-9 && p[a] < 1.0 - 1e-9);
    for (i, p) in mesh.positions.iter_mut().enumerate() {
        if interior(p) {
            *p += DVec3::new(((i * 7) % 5) as f64 - 2.0, ((i * 3) % 5) as f64 - 2.0, ((i * 11) % 5) as f64 - 2.0) * 0.015;
        }
    }
    mesh.validate().unwrap();
    for model in [Model::StableNeoHookean, Model::Corotational] {
        let material = Material::new(model, 1e6, 0.3).unwrap();
        let sim = FemSimulator::new(mesh.clone(), SimConfig::new(material, RHO, 0.01)).unwrap();
        let a = Matrix3::new(1.2, 0.1, 0.0, 0.0, 0.9, 0.05, 0.0, 0.0, 1.1);
        let x: Vec<DVec3> = mesh.positions.iter().map(|p| dv(&(a * na(*p)))).collect();
        let stresses: Vec<Matrix3<f64>> = sim.elements().iter().map(|e| e.stress(&material, &x)).collect();
        let reference = stresses[0];
        assert!(stresses.iter().all(|s| (s - reference).norm() <= 1e-9 * reference.norm()), "{model:?}: stress not uniform");
        // Interior vertices feel no net elastic force.
        let mut force = vec![DVec3::ZERO; x.len()];
        for e in sim.elements() {
            let t = e.terms(&material, &x, false);
            for (k, &v) in e.vertices.iter().enumerate() {
                force[v] += DVec3::new(t.gradient[3 * k], t.gradient[3 * k + 1], t.gradient[3 * k + 2]);
            }
        }
        let scale = reference.norm() * 0.25 * 0.25;
        for (p, f) in mesh.positions.iter().zip(&force) {
            if interior(p) {
                assert!(f.length() <= 1e-9 * scale, "{model:?}: interior force {f}");
            }
        }
    }
}

#[test]
fn a_dropped_cube_comes_to_rest_outside_the_plane() {
    let lattice = Lattice { origin: DVec3::new(-0.1, -0.1, 0.05), cell: 0.2 / 3.0, dims: [3, 3, 3] };
    let mesh = lattice.tetrahedralize(|_| true);
    let mut config = SimConfig::new(Material::new(Model::StableNeoHookean, 1e5, 0.3).unwrap(), RHO, 1.0 / 100.0);
    config.obstacles = vec![Obstacle::Plane { point: DVec3::ZERO, normal: DVec3::Z }];
    config.mass_damping_per_s = 2.0;
    let mut sim = FemSimulator::new(mesh, config).unwrap();
    let d_hat = sim.barrier().d_hat_m;
    let mut lowest = f64::INFINITY;
    for _ in 0..300 {
        sim.step().unwrap();
        let z = sim.positions().iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        lowest = lowest.min(z);
        assert!(z > 0.0, "a vertex went through the plane: z = {z}");
    }
    let z = sim.positions().iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let speed = sim.velocities().iter().map(|v| v.length()).fold(0.0, f64::max);
    println!("cube at rest: lowest vertex {z:.3e} m above the plane (d̂ = {d_hat:.3e} m), max speed {speed:.2e} m/s, deepest {lowest:.3e} m");
    assert!(z > 0.0 && z < d_hat, "resting gap {z} m is not within the barrier band (0, {d_hat})");
    assert!(speed < 1e-2, "still moving at {speed} m/s");
}

#[test]
fn the_same_input_gives_the_same_trajectory_bit_for_bit() {
    let run = || {
        let mut sim = cantilever(3, Model::StableNeoHookean);
        let kick: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| DVec3::new(0.0, 0.5, 1.0) * (m * p.x)).collect();
        sim.apply_impulse(&kick).unwrap();
        for _ in 0..20 {
            sim.step().unwrap();
        }
        sim.positions().iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect::<Vec<u64>>()
    };
    // Parallel assembly gathers element terms in element order: thread timing cannot
    // change the sums.
    assert!(run() == run(), "two identical runs diverged");
}

#[test]
fn subspace_iteration_finds_the_same_lowest_mode_as_inverse_iteration() {
    let mut sim = cantilever(3, Model::StableNeoHookean);
    let f_inverse = sim.lowest_natural_frequency_hz(60).unwrap();
    let (omegas, modes) = sim.linear_modes(4, 30).unwrap();
    let f_subspace = omegas[0] / (2.0 * std::f64::consts::PI);
    assert!((f_subspace / f_inverse - 1.0).abs() < 1e-3, "{f_subspace} vs {f_inverse} Hz");
    // Square section: the first two bending modes are degenerate in the continuum; the
    // Kuhn lattice's diagonals make y and z bending differ by less than the coarse mesh's
    // own discretisation error (tens of percent at 3 cells, see the deflection test).
    assert!((omegas[1] / omegas[0] - 1.0).abs() < 0.15, "{omegas:?}");
    assert!(omegas.windows(2).all(|w| w[0] <= w[1] * (1.0 + 1e-9)), "not ascending: {omegas:?}");
    // M-orthonormal shapes.
    let m: Vec<f64> = sim.masses().iter().flat_map(|&m| [m, m, m]).collect();
    for i in 0..4 {
        for j in 0..4 {
            let dot: f64 = modes[i].iter().zip(&modes[j]).zip(&m).map(|((a, b), m)| a * b * m).sum();
            assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-6);
        }
    }
}

/// A 1 mm/s tap on a stiff clamped beam: a linear problem.
const TAP: &str = r#"
[mesh]
kind = "beam"
length_m = 0.4
width_m = 0.08
height_m = 0.08
cells_through = 1
[material]
youngs_modulus_pa = 3.0e6
poisson_ratio = 0.3
density_kg_m3 = 500.0
[simulation]
dt_s = 1e-4
gravity_m_s2 = [0.0, 0.0, 0.0]
[[fixed]]
shape = "box"
min = [-1.0, -1.0, -1.0]
max = [0.001, 1.0, 1.0]
[[excitations]]
name = "tip"
region = { shape = "box", min = [0.3, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
delta_velocity_m_s = [0.0, 0.0, 0.001]
duration_s = 0.05
"#;

fn tap_truth() -> (quaver_bake::scene::Scene, quaver_bake::eval::Truth) {
    let scene = quaver_bake::scene::Scene::parse(TAP, std::path::Path::new("tap.toml")).unwrap();
    let truth = quaver_bake::eval::prepare(&scene, &scene.build(std::path::Path::new(".")).unwrap(), 1e-3, 1).unwrap();
    (scene, truth.regime_only(quaver_bake::eval::Regime::Single))
}

#[test]
fn small_vibrations_follow_the_linearised_modes() {
    // A linear body's motion is its modes': 6 of them, stepped as the simulator steps,
    // must stay within 10 % relative RMS of the simulation (what the modes left out and
    // the linearisation of a tap of 1 mm/s miss).
    let (scene, single) = tap_truth();
    let modal = quaver_bake::studies::baselines::linear_modal_baseline(&single, &scene, &scene.build(std::path::Path::new(".")).unwrap(), 6).unwrap();
    println!("linear modal baseline on a linear tap: {:.2}%", 100.0 * modal.mean_error);
    assert!(modal.mean_error < 0.10, "modal baseline {:.1}% off a linear simulation", 100.0 * modal.mean_error);
}

#[test]
fn the_reduced_simulation_is_the_full_one_in_a_complete_basis_and_modal_in_a_modal_one() {
    let (scene, single) = tap_truth();
    let here = std::path::Path::new(".");
    let mut sim = scene.build(here).unwrap().simulator;
    // Every free DOF as its own mass-orthonormal column: the subspace is the whole space,
    // so the reduced Newton must reproduce the full simulation to its tolerance (here the
    // two Newton directions differ by 1e-15 of their size, below an ulp of the positions).
    let n = sim.vertex_count();
    let complete: Vec<Vec<f64>> = (0..n)
        .filter(|&v| sim.rest_positions()[v].x > 0.001)
        .flat_map(|v| (0..3).map(move |a| (v, a)))
        .map(|(v, a)| {
            let mut c = vec![0.0; 3 * n];
            c[3 * v + a] = 1.0 / sim.masses()[v].sqrt();
            c
        })
        .collect();
    let full = quaver_bake::studies::baselines::reduced_simulation_baseline(&single, &scene, &scene.build(here).unwrap(), &complete).unwrap();
    println!("reduced simulation, complete basis ({} columns): {:.3e}", complete.len(), full.mean_error);
    assert!(full.mean_error < 1e-3, "complete-basis reduced simulation is {:.2e} off the full one", full.mean_error);
    // In the 6 lowest linear modes a linear problem is the modal model (up to time
    // stepping), so it must be as close to the simulation as the modal baseline is.
    sim.solve_static().unwrap();
    let (_, modes) = sim.linear_modes(6, 40).unwrap();
    let reduced = quaver_bake::studies::baselines::reduced_simulation_baseline(&single, &scene, &scene.build(here).unwrap(), &modes).unwrap();
    println!("reduced simulation, 6 linear modes: {:.2}%", 100.0 * reduced.mean_error);
    assert!(reduced.mean_error < 0.10, "6-mode reduced simulation {:.1}% off a linear simulation", 100.0 * reduced.mean_error);
}
