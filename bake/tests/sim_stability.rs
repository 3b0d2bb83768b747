//! Stiff and extreme cases: each either converges to a finite, plausible state or fails
//! with an error that names the cause. Prints the table (run with --nocapture).

use glam::DVec3;
use quaver_bake::sim::fem::Region;
use quaver_bake::sim::generate::beam;
use quaver_bake::sim::material::{Material, Model};
use quaver_bake::sim::{FemSimulator, SimConfig, Simulator};

struct Case {
    model: Model,
    youngs_pa: f64,
    poisson: f64,
    dt_s: f64,
    /// Speed given to the free half of the beam at t = 0 (m/s).
    kick_m_s: f64,
    /// Instead, drive the top layer down into the bottom one at `kick_m_s` (crushing).
    crush: bool,
}

/// Runs 0.25 s of a clamped 0.5 m beam under gravity. Ok((max displacement, smallest
/// det F seen)) or Err(text).
fn run(case: &Case) -> Result<(f64, f64), String> {
    let mesh = beam(0.5, 0.1, 0.1, 2);
    let material = Material::new(case.model, case.youngs_pa, case.poisson)?;
    let mut config = SimConfig::new(material, 1000.0, case.dt_s);
    config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
    config.mass_damping_per_s = 0.5;
    let mut sim = FemSimulator::new(mesh, config)?;
    let impulse: Vec<DVec3> = sim
        .rest_positions()
        .iter()
        .zip(sim.masses())
        .map(|(p, m)| {
            if case.crush {
                if p.z > 0.0 {
                    DVec3::new(0.0, 0.0, -case.kick_m_s * m)
                } else {
                    DVec3::ZERO
                }
            } else if p.x > 0.25 {
                DVec3::new(0.0, 0.3, -1.0).normalize() * (case.kick_m_s * m)
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    sim.apply_impulse(&impulse).map_err(|e| e.to_string())?;
    let steps = ((0.25 / case.dt_s).round() as usize).clamp(1, 400);
    let mut min_j = f64::INFINITY;
    for _ in 0..steps {
        sim.step().map_err(|e| e.to_string())?;
        let j = sim.elements().iter().map(|e| e.deformation_gradient(sim.positions()).determinant()).fold(f64::INFINITY, f64::min);
        min_j = min_j.min(j);
    }
    let rest = sim.rest_positions();
    let max = sim.positions().iter().zip(rest).map(|(x, r)| (x - r).length()).fold(0.0, f64::max);
    let t = steps as f64 * case.dt_s;
    // Plausible: nothing travels farther than free flight from the kick and gravity allow
    // (it is clamped, so far less), plus the beam's length for rotation about the clamp.
    let bound = case.kick_m_s * t + 0.5 * 9.81 * t * t + 0.5;
    if !max.is_finite() {
        return Err("non-finite state".into());
    }
    if max > bound {
        return Err(format!("implausible: moved {max:.3} m, more than {bound:.3} m"));
    }
    Ok((max, min_j))
}

#[test]
fn stiff_and_extreme_cases_converge_or_fail_clearly() {
    let mut cases = Vec::new();
    for model in [Model::StableNeoHookean, Model::Corotational] {
        for youngs_pa in [1e3, 1e5, 1e7, 1e10] {
            for poisson in [0.0, 0.3, 0.45, 0.499] {
                cases.push(Case { model, youngs_pa, poisson, dt_s: 1.0 / 60.0, kick_m_s: 0.0, crush: false });
            }
        }
        for dt_s in [1e-4, 1e-3, 1.0 / 30.0] {
            cases.push(Case { model, youngs_pa: 1e5, poisson: 0.3, dt_s, kick_m_s: 1.0, crush: false });
        }
        // Impulses large enough to invert elements.
        for kick_m_s in [10.0, 100.0] {
            cases.push(Case { model, youngs_pa: 1e4, poisson: 0.45, dt_s: 1.0 / 60.0, kick_m_s, crush: false });
        }
        cases.push(Case { model, youngs_pa: 1e4, poisson: 0.3, dt_s: 1.0 / 60.0, kick_m_s: 20.0, crush: true });
    }
    println!("| model | E (Pa) | ν | dt (s) | kick (m/s) | crush | result |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let mut converged = 0;
    for c in &cases {
        let result = run(c);
        let text = match &result {
            Ok((max, min_j)) => {
                converged += 1;
                format!("converged, max displacement {max:.4} m, min det F {min_j:.3}")
            }
            Err(e) => format!("error: {e}"),
        };
        println!("| {:?} | {:.0e} | {} | {:.2e} | {} | {} | {} |", c.model, c.youngs_pa, c.poisson, c.dt_s, c.kick_m_s, c.crush, text);
        if let Err(e) = result {
            // A failure must say why, in words a user can act on.
            assert!(e.len() > 20 && (e.contains("converge") || e.contains("finite") || e.contains("implausible")), "unclear error: {e}");
        }
    }
    // Stable Neo-Hookean handles every case short of a 100 m/s whip of a half-metre beam,
    // including an impulse that inverts elements (det F < 0) on the way.
    for c in cases.iter().filter(|c| c.model == Model::StableNeoHookean && c.kick_m_s < 50.0) {
        let result = run(c);
        assert!(result.is_ok(), "stable Neo-Hookean failed E = {:e}, ν = {}, dt = {}: {result:?}", c.youngs_pa, c.poisson, c.dt_s);
    }
    let inverting = Case { model: Model::StableNeoHookean, youngs_pa: 1e4, poisson: 0.3, dt_s: 1.0 / 60.0, kick_m_s: 20.0, crush: true };
    let (_, min_j) = run(&inverting).unwrap();
    assert!(min_j < 0.0, "the strong impulse did not invert any element (min det F = {min_j})");
    assert!(converged * 10 >= cases.len() * 9, "only {converged} of {} cases converged", cases.len());
}

/// The stability matrix's 10⁵ Pa plant: too soft to hold itself up, so Newton alone
/// stalls on its static rest problem. The simulator relaxes it dynamically and Newton
/// finishes there: what it returns is a rest state (a step from it, at rest, hardly
/// moves) that sags far below the rest shape.
#[test]
fn a_plant_too_soft_to_stand_still_finds_its_rest_state() {
    use std::path::Path;
    let text = quaver_bake::demo::SCENE.replace("youngs_modulus_pa = 1.5e6", "youngs_modulus_pa = 1.0e5").replace("cell_m = 0.03", "cell_m = 0.05");
    assert!(text.contains("1.0e5") && text.contains("cell_m = 0.05"), "the demo scene's keys moved");
    let scene = quaver_bake::scene::Scene::parse(&text, Path::new("demo.toml")).unwrap();
    let mut sim = scene.build(Path::new(".")).unwrap().simulator;
    let report = sim.solve_static().expect("the soft plant has a rest state");
    let rest = sim.positions().to_vec();
    let sag = rest.iter().zip(sim.rest_positions()).map(|(x, r)| (x - r).length()).fold(0.0, f64::max);
    sim.step().unwrap();
    let moved = sim.positions().iter().zip(&rest).map(|(x, r)| (x - r).length()).fold(0.0, f64::max);
    println!("soft plant: {} Newton iterations in all, sag {sag:.3} m, one step from rest moves {moved:.2e} m", report.newton_iterations);
    assert!(sag > 0.01, "it sags {sag} m: not the floppy case");
    assert!(moved < 1e-4 * sag, "a step from the rest state moves {moved:.2e} m (sag {sag:.3} m): not at rest");
}
