//! Simulator cost for about 800 to 50k tets: time per backward-Euler step and per
//! Newton iteration, next to faer's numeric Cholesky of the same matrix alone (the floor
//! of a method that factorises every iteration), with the closed-form PSD projection of
//! the element Hessians and, in the same run, the numerical 9×9 eigen-decomposition it
//! replaced; and each of those with the factor reused (directions by conjugate gradients
//! preconditioned with the last factorisation) and without (a factorisation every
//! Newton iteration), so the rows of one size compare in one run. "ms / iteration" is
//! a step's time over its Newton iterations, so it carries the step's chord steps (a
//! gradient and a triangular solve each, counted in their own column) and its setup.
//! The second table splits a step's time into its parts (the simulator's `Timings`) and
//! gives the ratio again without the assembly: the part of an iteration that no faster
//! element code can remove.
//!
//!     cargo bench -p quaver-bake --bench sim_step

use std::time::Instant;

use glam::DVec3;
use quaver_bake::sim::fem::Region;
use quaver_bake::sim::generate::beam;
use quaver_bake::sim::material::{Material, Model, Projection};
use quaver_bake::sim::{FemSimulator, SimConfig, Simulator};

fn main() {
    println!(
        "| projection | factor reused | tets | free DOFs | nonzeros (lower) | ms / step | steps / s | Newton its / step | factorisations / step | CG its / step | chord steps / step | ms / iteration | ms / factorisation | iteration / factorisation |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut parts = Vec::new();
    // QUAVER_SIM_CELLS=4 picks sizes (cells through the beam), e.g. to profile one.
    let sizes: Vec<usize> = std::env::var("QUAVER_SIM_CELLS").map_or(vec![3, 4, 7, 12], |v| v.split(',').filter_map(|s| s.trim().parse().ok()).collect());
    let only_analytic = std::env::var_os("QUAVER_SIM_ANALYTIC_ONLY").is_some();
    let variants: &[(Projection, bool)] = if only_analytic {
        &[(Projection::Analytic, false), (Projection::Analytic, true)]
    } else {
        &[(Projection::Analytic, false), (Projection::Analytic, true), (Projection::Numerical, false), (Projection::Numerical, true)]
    };
    for (cells, projection, reuse) in sizes.into_iter().flat_map(|c| variants.iter().map(move |&(p, r)| (c, p, r))) {
        let mesh = beam(0.5, 0.1, 0.1, cells);
        let tets = mesh.tets.len();
        let mut material = Material::new(Model::StableNeoHookean, 1e5, 0.4).unwrap();
        material.projection = projection;
        let mut config = SimConfig::new(material, 1000.0, 1.0 / 60.0);
        config.reuse_factor = reuse;
        config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
        let mut sim = FemSimulator::new(mesh, config).unwrap();
        let kick: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| DVec3::new(0.0, 1.0, 0.0) * (m * p.x * 2.0)).collect();
        sim.apply_impulse(&kick).unwrap();
        // The symbolic analysis, once per mesh (a bake's walks share it), before the clock.
        sim.time_factorization(1).unwrap();
        let steps = if tets > 40_000 { 3 } else { 10 };
        let start = Instant::now();
        let (mut iterations, mut chords, mut factorizations, mut inner) = (0, 0, 0, 0);
        for _ in 0..steps {
            let report = sim.step().unwrap();
            iterations += report.newton_iterations;
            chords += report.chord_steps;
            factorizations += report.factorizations;
            inner += report.inner_iterations;
        }
        let step_s = start.elapsed().as_secs_f64() / steps as f64;
        let timings = sim.take_timings();
        let per_iteration_s = start.elapsed().as_secs_f64() / iterations as f64;
        // As many factorisations as steps (ten; three at 50k tets, half a second each):
        // with three, the 1,920-tet ratio read 1.5-2.8 in five runs of one binary on a
        // shared machine.
        let factor_s = sim.time_factorization(steps).unwrap();
        println!(
            "| {projection:?} | {reuse} | {tets} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} |",
            sim.free_dofs(),
            sim.pattern_nonzeros(),
            step_s * 1e3,
            1.0 / step_s,
            iterations as f64 / steps as f64,
            factorizations as f64 / steps as f64,
            inner as f64 / steps as f64,
            chords as f64 / steps as f64,
            per_iteration_s * 1e3,
            factor_s * 1e3,
            per_iteration_s / factor_s
        );
        let per_step = |s: f64| s / steps as f64 * 1e3;
        let outside_s = step_s - timings.assembly_s / steps as f64;
        parts.push(format!(
            "| {projection:?} | {reuse} | {tets} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            step_s * 1e3,
            per_step(timings.assembly_s),
            per_step(timings.factorization_s),
            per_step(timings.solve_s),
            per_step(timings.inner_s),
            per_step(timings.line_search_s),
            per_step(timings.chord_s),
            outside_s * steps as f64 / iterations as f64 / factor_s
        ));
    }
    println!(
        "\n| projection | factor reused | tets | ms / step | assembly | factorisations | solves | conjugate gradients | line search | chord steps | iteration without the assembly / factorisation |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    parts.iter().for_each(|row| println!("{row}"));
}
