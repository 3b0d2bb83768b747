//! Simulator cost for about 1k, 10k and 50k tets: time per backward-Euler step and per
//! Newton iteration, next to faer's numeric Cholesky of the same matrix alone (the floor
//! of this method), all measured in one run.
//!
//!     cargo bench -p quaver-bake --bench sim_step

use std::time::Instant;

use glam::DVec3;
use quaver_bake::sim::fem::Region;
use quaver_bake::sim::generate::beam;
use quaver_bake::sim::material::{Material, Model};
use quaver_bake::sim::{FemSimulator, SimConfig, Simulator};

fn main() {
    println!("| tets | free DOFs | nonzeros (lower) | ms / step | Newton its / step | ms / iteration | ms / factorisation | factorisation share |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for cells in [3usize, 7, 12] {
        let mesh = beam(0.5, 0.1, 0.1, cells);
        let tets = mesh.tets.len();
        let mut config = SimConfig::new(Material::new(Model::StableNeoHookean, 1e5, 0.4).unwrap(), 1000.0, 1.0 / 60.0);
        config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
        let mut sim = FemSimulator::new(mesh, config).unwrap();
        let kick: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| DVec3::new(0.0, 1.0, 0.0) * (m * p.x * 2.0)).collect();
        sim.apply_impulse(&kick).unwrap();
        let steps = if tets > 20_000 { 3 } else { 10 };
        let start = Instant::now();
        let mut iterations = 0;
        for _ in 0..steps {
            iterations += sim.step().unwrap().newton_iterations;
        }
        let step_s = start.elapsed().as_secs_f64() / steps as f64;
        let per_iteration_s = start.elapsed().as_secs_f64() / iterations as f64;
        let factor_s = sim.time_factorization(3).unwrap();
        println!(
            "| {tets} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0}% |",
            sim.free_dofs(),
            sim.pattern_nonzeros(),
            step_s * 1e3,
            iterations as f64 / steps as f64,
            per_iteration_s * 1e3,
            factor_s * 1e3,
            100.0 * factor_s / per_iteration_s
        );
    }
}
