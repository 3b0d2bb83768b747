//! The stability matrix: small variants of the demo scene across stiff and extreme
//! settings, each baked and evaluated, with what converged, the error, and the failures
//! (`quaver stability`, docs/STABILITY.md).

use std::path::Path;

use crate::aligned::AlignedBytes;
use crate::bake::{bake, BakeOptions};
use crate::error::Result;
use crate::eval;
use crate::sample::Effort;
use crate::scene::{MeshSpec, Scene};

/// One row of the matrix.
pub struct Row {
    pub name: String,
    pub outcome: Result<Outcome>,
}

/// A variant that baked: its basis size, mean error, yardstick and largest pop ratio over
/// the scripts, and the solver's work over the steps the bake simulated (none when every
/// run was resumed from an earlier `quaver stability`).
pub struct Outcome {
    pub r: usize,
    pub error: f64,
    pub yardstick: f64,
    pub pops: f64,
    pub effort: Effort,
}

fn variants(base: &Scene) -> Vec<(String, Scene)> {
    let mut small = base.clone();
    small.mesh = MeshSpec::Plant { height_m: 0.6, branches: 3, cell_m: 0.05 };
    small.sampling.walks = 2;
    small.sampling.hits_per_walk = 3;
    small.sampling.max_chain = 4;
    small.sampling.tuning_scripts = 0;
    let mut out = vec![("baseline (E 1.5 MPa, ν 0.4, dt 1/40 s)".to_string(), small.clone())];
    for e in [1.0e5, 1.0e8, 1.0e10] {
        let mut s = small.clone();
        s.material.youngs_modulus_pa = e;
        out.push((format!("E = {e:.0e} Pa"), s));
    }
    for nu in [0.0, 0.49, 0.499] {
        let mut s = small.clone();
        s.material.poisson_ratio = nu;
        out.push((format!("ν = {nu}"), s));
    }
    for scale in [10.0, 50.0] {
        let mut s = small.clone();
        for e in &mut s.excitations {
            e.delta_velocity_m_s = e.delta_velocity_m_s.map(|v| v * scale);
        }
        out.push((format!("impulses × {scale}"), s));
    }
    for dt in [1.0 / 15.0, 1.0 / 240.0] {
        let mut s = small.clone();
        s.simulation.dt_s = dt;
        out.push((format!("dt = 1/{:.0} s", 1.0 / dt), s));
    }
    let mut dense = small.clone();
    dense.sampling.walks = 6;
    out.push(("dense sampling (6 walks)".into(), dense));
    let mut sparse = small.clone();
    sparse.sampling.walks = 1;
    sparse.sampling.hits_per_walk = 3;
    out.push(("sparse sampling (1 walk)".into(), sparse));
    out
}

/// Bakes and evaluates every variant in `work_dir`; a failure is a row, not an abort.
pub fn run(base: &Scene, work_dir: &Path) -> Vec<Row> {
    let mut rows = Vec::new();
    for (i, (name, scene)) in variants(base).into_iter().enumerate() {
        let out = work_dir.join(format!("variant-{i}.qvp"));
        let outcome = bake(&scene, work_dir, &out, BakeOptions { shard: None, quiet: true }).and_then(|report| {
            let bytes = AlignedBytes::new(&crate::error::read(&out)?);
            let evaluation = eval::evaluate(&scene, work_dir, &bytes, 1)?;
            let yardstick = evaluation.results.iter().map(|r| r.yardstick).sum::<f64>() / evaluation.results.len().max(1) as f64;
            let pops = evaluation.results.iter().map(|r| r.pop_ratio).fold(0.0, f64::max);
            Ok(Outcome { r: report.r, error: evaluation.mean_error(), yardstick, pops, effort: report.effort_now })
        });
        rows.push(Row { name, outcome });
    }
    rows
}

pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| variant | result | r | mean rel. error | yardstick | pop ratio | Newton iterations / step | line-search halvings | regularised factorisations | gradient fallbacks |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for row in rows {
        match &row.outcome {
            Ok(o) => {
                let (e, steps) = (&o.effort.work, o.effort.steps);
                let solver = if steps == 0 {
                    "resumed | | |".to_string()
                } else {
                    format!(
                        "{:.2} | {} | {} | {}",
                        e.newton_iterations as f64 / steps as f64,
                        e.line_search_halvings,
                        e.regularised_factorizations,
                        e.gradient_fallbacks
                    )
                };
                s += &format!(
                    "| {} | baked and evaluated | {} | {:.1}% | {:.1}% | {:.2} | {solver} |\n",
                    row.name,
                    o.r,
                    100.0 * o.error,
                    100.0 * o.yardstick,
                    o.pops
                )
            }
            Err(e) => s += &format!("| {} | failed: {} | | | | | | | | |\n", row.name, e.to_string().replace('|', "/")),
        }
    }
    s
}
