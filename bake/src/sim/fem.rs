//! Backward Euler on the incremental potential, solved by Newton with a backtracking
//! line search (Armijo, plus exact ray casts so no vertex crosses an obstacle):
//!
//!   E(x) = |x − x̃|²_M / 2h² + Ψ(x) + B(x) − fᵀx + |x − xₙ|²_D / 2h,   x̃ = xₙ + h vₙ,
//!
//! with Rayleigh damping D = αM + βK(xₙ) frozen over the step. Its minimiser satisfies
//! M(vₙ₊₁ − vₙ)/h = f − ∇Ψ − ∇B − D vₙ₊₁, with vₙ₊₁ = (x − xₙ)/h.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;

use super::elements::{elastic_energy, elements, lumped_mass, Element, ElementTerms, TermsBuffer};
use super::material::Material;
use super::mesh::TetMesh;
use super::obstacle::{Barrier, Obstacle};
use super::sparse::{Factor, Pattern};
use super::subspace::Subspace;
use super::{Integrator, LinearDynamics, SimError, Simulator, StepReport, Timings};

/// A region of the rest shape (for fixed vertices, impulses and force fields).
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    All,
    Box {
        min: DVec3,
        max: DVec3,
    },
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// Within `radius` of any of the points (a painted vertex group, say).
    Points {
        points: Vec<DVec3>,
        radius: f64,
    },
}

impl Region {
    pub fn contains(&self, p: &DVec3) -> bool {
        match self {
            Region::All => true,
            Region::Box { min, max } => (0..3).all(|a| p[a] >= min[a] && p[a] <= max[a]),
            Region::Sphere { center, radius } => (p - center).length() <= *radius,
            Region::Points { points, radius } => points.iter().any(|q| (p - q).length_squared() <= radius * radius),
        }
    }
}

/// A persistent force field: an acceleration (N/kg) on the vertices of a region.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceField {
    pub region: Region,
    pub acceleration_m_s2: DVec3,
}

/// Everything about a simulation except the mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    pub material: Material,
    pub density_kg_m3: f64,
    pub dt_s: f64,
    pub gravity_m_s2: DVec3,
    /// Rayleigh damping: α (1/s) on mass, β (s) on stiffness.
    pub mass_damping_per_s: f64,
    pub stiffness_damping_s: f64,
    /// Vertices in any of these regions (of the rest shape) do not move.
    pub fixed: Vec<Region>,
    pub obstacles: Vec<Obstacle>,
    /// Barrier activation distance d̂; 0 picks 1e-3 of the bounding-box diagonal.
    pub contact_distance_m: f64,
    /// Force fields 1..=n (index 0 means none).
    pub forces: Vec<ForceField>,
    /// Newton stops when no vertex moves more than this in an iteration (or more than
    /// 1e-5 of the step's own motion); 0 picks 1e-10 of the bounding-box diagonal.
    pub tolerance_m: f64,
    pub max_newton_iterations: usize,
    /// Newton directions solved by conjugate gradients preconditioned with the last
    /// factorisation while that converges in a few iterations, factorising again only
    /// when it does not (see `FemSimulator::direction`); false factorises every iteration.
    pub reuse_factor: bool,
}

impl SimConfig {
    pub fn new(material: Material, density_kg_m3: f64, dt_s: f64) -> Self {
        Self {
            material,
            density_kg_m3,
            dt_s,
            gravity_m_s2: DVec3::new(0.0, 0.0, -9.81),
            mass_damping_per_s: 0.0,
            stiffness_damping_s: 0.0,
            fixed: Vec::new(),
            obstacles: Vec::new(),
            contact_distance_m: 0.0,
            forces: Vec::new(),
            tolerance_m: 0.0,
            max_newton_iterations: 100,
            reuse_factor: true,
        }
    }
}

/// The FEM simulator. Cloning shares the symbolic factorisation.
#[derive(Clone)]
pub struct FemSimulator {
    pub config: SimConfig,
    mesh: TetMesh,
    elements: Vec<Element>,
    mass: Vec<f64>,
    dof_of: Vec<Option<usize>>,
    pattern: Pattern,
    barrier: Barrier,
    tolerance_m: f64,
    force: usize,
    x: Vec<DVec3>,
    v: Vec<DVec3>,
    /// The last step's time step and velocities before and after it: while `v` is still
    /// that step's result, the next step starts Newton from the velocity extrapolated
    /// linearly (see `advance`).
    last_step: Option<(f64, Vec<DVec3>, Vec<DVec3>)>,
    /// The elastic Hessian's values at these positions, kept from the Newton iteration
    /// that found the last step converged there: the next step's stiffness damping needs
    /// exactly this matrix.
    stiffness_at: Option<(Vec<DVec3>, Vec<f64>)>,
    /// The last factorisation of a Newton matrix and the time step it was made at: the
    /// preconditioner of the next directions while it serves. A new state drops it, so a
    /// run's result depends on the run alone (shards and resumed bakes stay identical).
    last_factor: Option<(f64, Arc<Factor>)>,
    terms: TermsBuffer,
    timings: Timings,
}

/// Objective pieces that stay fixed during one step.
struct StepTerms {
    inertia_weight: f64,
    target: Vec<DVec3>,
    start: Vec<DVec3>,
    external: Vec<DVec3>,
    /// β K(xₙ)/h values on the pattern (empty without stiffness damping).
    damping_stiffness: Vec<f64>,
    damping_mass_weight: f64,
}

impl FemSimulator {
    pub fn new(mesh: TetMesh, config: SimConfig) -> Result<Self, String> {
        mesh.validate()?;
        if !(config.dt_s > 0.0 && config.dt_s.is_finite()) {
            return Err(format!("time step must be positive and finite, got {} s", config.dt_s));
        }
        if !(config.density_kg_m3 > 0.0 && config.density_kg_m3.is_finite()) {
            return Err(format!("density must be positive, got {} kg/m³", config.density_kg_m3));
        }
        let elements = elements(&mesh);
        let mass = lumped_mass(&mesh, &elements, config.density_kg_m3);
        let mut dofs = 0;
        let dof_of: Vec<Option<usize>> = mesh
            .positions
            .iter()
            .map(|p| {
                if config.fixed.iter().any(|r| r.contains(p)) {
                    None
                } else {
                    dofs += 3;
                    Some(dofs - 3)
                }
            })
            .collect();
        if dofs == 0 {
            return Err("every vertex is fixed: nothing can move".into());
        }
        for (i, o) in config.obstacles.iter().enumerate() {
            if let Some(p) = mesh.positions.iter().find(|p| o.distance(p).0 <= 0.0) {
                return Err(format!("obstacle {i} contains rest vertex at ({:.3}, {:.3}, {:.3}); the body must start outside", p.x, p.y, p.z));
            }
        }
        let diagonal = mesh.bounding_box_diagonal();
        let d_hat = if config.contact_distance_m > 0.0 { config.contact_distance_m } else { 1e-3 * diagonal };
        // Resting equilibrium d ≈ κ d̂²/g: κ = 0.1 g/d̂ settles at a tenth of d̂.
        let g = config.gravity_m_s2.length().max(9.81);
        let barrier = Barrier { d_hat_m: d_hat, stiffness_per_s2: 0.1 * g / d_hat };
        let tolerance_m = if config.tolerance_m > 0.0 { config.tolerance_m } else { 1e-10 * diagonal };
        let pattern = Pattern::new(&mesh.tets, &dof_of, dofs);
        let x = mesh.positions.clone();
        let v = vec![DVec3::ZERO; x.len()];
        Ok(Self {
            config,
            mesh,
            elements,
            mass,
            dof_of,
            pattern,
            barrier,
            tolerance_m,
            force: 0,
            x,
            v,
            last_step: None,
            stiffness_at: None,
            last_factor: None,
            terms: TermsBuffer::default(),
            timings: Timings::default(),
        })
    }

    pub fn mesh(&self) -> &TetMesh {
        &self.mesh
    }

    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    pub fn free_dofs(&self) -> usize {
        self.pattern.dofs
    }

    pub fn pattern_nonzeros(&self) -> usize {
        self.pattern.nonzeros()
    }

    pub fn barrier(&self) -> Barrier {
        self.barrier
    }

    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Kinetic plus elastic energy (J), without gravity or barrier.
    pub fn mechanical_energy(&self) -> f64 {
        let kinetic: f64 = self.v.iter().zip(&self.mass).map(|(v, m)| 0.5 * m * v.length_squared()).sum();
        kinetic + elastic_energy(&self.elements, &self.config.material, &self.x)
    }

    fn external_forces(&self) -> Vec<DVec3> {
        let field = self.force.checked_sub(1).and_then(|k| self.config.forces.get(k));
        self.mesh
            .positions
            .iter()
            .zip(&self.mass)
            .map(|(p, &m)| {
                let mut a = self.config.gravity_m_s2;
                if let Some(f) = field {
                    if f.region.contains(p) {
                        a += f.acceleration_m_s2;
                    }
                }
                a * m
            })
            .collect()
    }

    /// Stiffness of the system linearised at the current state (pattern values, lower
    /// triangle, free DOFs), its Cholesky factor, and the lumped mass per free DOF.
    fn linearized(&mut self) -> Result<(Vec<f64>, Factor, Vec<f64>), SimError> {
        let (_, values, _) = self.assemble(&self.x.clone(), &self.still_terms());
        let factor = self.pattern.factorize(&values).map_err(SimError::Solver)?;
        let mut mass = vec![0.0; self.pattern.dofs];
        for (v, d) in self.dof_of.iter().enumerate() {
            if let Some(d) = d {
                mass[*d..*d + 3].fill(self.mass[v]);
            }
        }
        Ok((values, factor, mass))
    }

    /// Lowest natural frequency (Hz) of the system linearised at the current state, by
    /// inverse iteration on K u = ω² M u (fixed vertices removed).
    pub fn lowest_natural_frequency_hz(&mut self, iterations: usize) -> Result<f64, SimError> {
        let (_, factor, mass) = self.linearized()?;
        // Start from a smooth, deterministic vector (not orthogonal to the lowest mode).
        let mut u: Vec<f64> = (0..self.pattern.dofs).map(|i| 1.0 + (i % 7) as f64 * 0.1).collect();
        let mut omega2 = 0.0;
        for _ in 0..iterations {
            let mut y: Vec<f64> = u.iter().zip(&mass).map(|(u, m)| u * m).collect();
            factor.solve_in_place(&mut y);
            let norm = y.iter().zip(&mass).map(|(y, m)| y * y * m).sum::<f64>().sqrt();
            // Rayleigh quotient uᵀMu / uᵀM y  =  ω² for the iterate.
            let num: f64 = u.iter().zip(&mass).map(|(u, m)| u * u * m).sum();
            let den: f64 = u.iter().zip(&y).zip(&mass).map(|((u, y), m)| u * y * m).sum();
            omega2 = num / den;
            u = y.iter().map(|y| y / norm).collect();
        }
        Ok(omega2.sqrt() / (2.0 * std::f64::consts::PI))
    }

    /// The `count` lowest modes of the system linearised at the current state: ω (rad/s)
    /// and M-orthonormal mode shapes (3 per vertex, zero on fixed vertices), by subspace
    /// iteration on K⁻¹M with Rayleigh–Ritz (faer Cholesky, symmetric eigen).
    pub fn linear_modes(&mut self, count: usize, iterations: usize) -> Result<(Vec<f64>, Vec<Vec<f64>>), SimError> {
        let (values, factor, mass) = self.linearized()?;
        let n = self.pattern.dofs;
        let p = (count + 4).min(n);
        let m_dot = |a: &[f64], b: &[f64]| a.iter().zip(b).zip(&mass).map(|((x, y), m)| x * y * m).sum::<f64>();
        let mut basis: Vec<Vec<f64>> = (0..p).map(|j| (0..n).map(|i| ((i * (j + 3) + j) % 11) as f64 - 5.0).collect()).collect();
        let mut omegas = Vec::new();
        for _ in 0..iterations.max(1) {
            // Y = K⁻¹ M X, then M-orthonormalise (modified Gram–Schmidt, twice).
            for x in basis.iter_mut() {
                let mut y: Vec<f64> = x.iter().zip(&mass).map(|(a, m)| a * m).collect();
                factor.solve_in_place(&mut y);
                *x = y;
            }
            for _ in 0..2 {
                for j in 0..p {
                    for k in 0..j {
                        let c = m_dot(&basis[j], &basis[k]);
                        let (head, tail) = basis.split_at_mut(j);
                        tail[0].iter_mut().zip(&head[k]).for_each(|(a, b)| *a -= c * b);
                    }
                    let norm = m_dot(&basis[j], &basis[j]).sqrt().max(1e-300);
                    basis[j].iter_mut().for_each(|a| *a /= norm);
                }
            }
            // Rayleigh–Ritz on span(Y): Kr = Yᵀ K Y.
            let ky: Vec<Vec<f64>> = basis.iter().map(|y| self.pattern.symmetric_times(&values, y)).collect();
            let mut kr = faer::Mat::<f64>::zeros(p, p);
            for a in 0..p {
                for b in 0..p {
                    kr[(a, b)] = basis[a].iter().zip(&ky[b]).map(|(x, y)| x * y).sum();
                }
            }
            let eig = kr.self_adjoint_eigen(faer::Side::Lower).map_err(|e| SimError::Solver(format!("{e:?}")))?;
            let (w, s) = (eig.U(), eig.S());
            basis = (0..p).map(|j| (0..n).map(|i| (0..p).map(|k| basis[k][i] * w[(k, j)]).sum()).collect()).collect();
            omegas = (0..p).map(|j| s[j].max(0.0).sqrt()).collect();
        }
        let modes = basis[..count.min(p)]
            .iter()
            .map(|b| {
                let mut full = vec![0.0; 3 * self.x.len()];
                for (v, d) in self.dof_of.iter().enumerate() {
                    if let Some(d) = d {
                        full[3 * v..3 * v + 3].copy_from_slice(&b[*d..*d + 3]);
                    }
                }
                full
            })
            .collect();
        omegas.truncate(count.min(p));
        Ok((omegas, modes))
    }

    /// Seconds one numeric Cholesky factorisation of this step's Newton matrix takes
    /// (symbolic analysis excluded, as in every step): the floor of a Newton iteration.
    pub fn time_factorization(&mut self, repeats: usize) -> Result<f64, SimError> {
        let terms = self.step_terms();
        let (_, values, _) = self.assemble(&self.x.clone(), &terms);
        self.pattern.factorize(&values).map_err(SimError::Solver)?; // symbolic, once
        let start = Instant::now();
        for _ in 0..repeats.max(1) {
            self.pattern.factorize(&values).map_err(SimError::Solver)?;
        }
        Ok(start.elapsed().as_secs_f64() / repeats.max(1) as f64)
    }

    /// w times the elastic Hessian at the current positions, on the pattern: the one the
    /// last step's final Newton iteration assembled, where that iteration's positions are
    /// within `DAMPING_NEAR` of the step's motion of the step's end (or are its end), else
    /// anew. The last iteration is one Newton or a few chord steps from the end, each a
    /// few tolerances (1e-5 of the motion); K moves with the strain, so at 1e-3 of one
    /// step's motion the damping force changes by about 1e-3 of that step's strain change,
    /// far under what the tolerance lets through, for an assembly of every element less a
    /// step (on the teapot bake it was most of what the report called "the rest").
    fn elastic_hessian(&self, w: f64) -> Vec<f64> {
        let motion_m = match &self.last_step {
            Some((dt, _, after)) if *after == self.v => dt * after.iter().map(|v| v.length()).fold(0.0, f64::max),
            _ => 0.0,
        };
        let near = |at: &[DVec3]| at.iter().zip(&self.x).all(|(a, x)| (a - x).length() <= DAMPING_NEAR * motion_m || a == x);
        let mut values = match &self.stiffness_at {
            Some((at, values)) if near(at) => values.clone(),
            _ => self.elastic_values(&self.x),
        };
        values.iter_mut().for_each(|v| *v *= w);
        values
    }

    /// The elastic Hessian at x, on the pattern.
    fn elastic_values(&self, x: &[DVec3]) -> Vec<f64> {
        let mut values = vec![0.0; self.pattern.nonzeros()];
        self.terms.with(&self.elements, &self.config.material, x, true, |terms| {
            for (term, scatter) in terms.iter().zip(&self.pattern.scatter) {
                add_hessian(term, scatter, &mut values);
            }
        });
        values
    }

    /// The terms of E with no inertia, load or damping: what is left is the stiffness.
    fn still_terms(&self) -> StepTerms {
        StepTerms {
            inertia_weight: 0.0,
            target: self.x.clone(),
            start: self.x.clone(),
            external: vec![DVec3::ZERO; self.x.len()],
            damping_stiffness: Vec::new(),
            damping_mass_weight: 0.0,
        }
    }

    fn step_terms(&mut self) -> StepTerms {
        let h = self.config.dt_s;
        let target = self.x.iter().zip(&self.v).map(|(x, v)| x + v * h).collect();
        let start = Instant::now();
        let damping_stiffness = if self.config.stiffness_damping_s > 0.0 { self.elastic_hessian(self.config.stiffness_damping_s / h) } else { Vec::new() };
        self.timings.damping_s += start.elapsed().as_secs_f64();
        StepTerms {
            inertia_weight: 1.0 / (h * h),
            target,
            start: self.x.clone(),
            external: self.external_forces(),
            damping_stiffness,
            damping_mass_weight: self.config.mass_damping_per_s / h,
        }
    }

    /// E(x); infinite when a vertex is inside an obstacle.
    fn objective(&self, x: &[DVec3], t: &StepTerms) -> f64 {
        let mut e = elastic_energy(&self.elements, &self.config.material, x);
        for (i, xi) in x.iter().enumerate() {
            let m = self.mass[i];
            e += 0.5 * t.inertia_weight * m * (xi - t.target[i]).length_squared();
            e += 0.5 * t.damping_mass_weight * m * (xi - t.start[i]).length_squared();
            e -= t.external[i].dot(*xi);
            for o in &self.config.obstacles {
                let (d, _) = o.distance(xi);
                if d < self.barrier.d_hat_m {
                    e += m * self.barrier.stiffness_per_s2 * self.barrier.value(d);
                }
            }
        }
        if !t.damping_stiffness.is_empty() {
            let dx = self.free_vector(&x.iter().zip(&t.start).map(|(a, b)| a - b).collect::<Vec<_>>());
            e += 0.5 * self.symmetric_product(&t.damping_stiffness, &dx);
        }
        e
    }

    /// Gathers per-vertex vectors into a free-DOF vector.
    fn free_vector(&self, per_vertex: &[DVec3]) -> Vec<f64> {
        let mut out = vec![0.0; self.pattern.dofs];
        for (v, d) in self.dof_of.iter().enumerate() {
            if let Some(d) = d {
                out[*d..*d + 3].copy_from_slice(&per_vertex[v].to_array());
            }
        }
        out
    }

    /// yᵀ A y for the lower-triangle-stored symmetric A.
    fn symmetric_product(&self, values: &[f64], y: &[f64]) -> f64 {
        let mut sum = 0.0;
        for col in 0..self.pattern.dofs {
            for at in self.pattern.col_ptr[col]..self.pattern.col_ptr[col + 1] {
                let row = self.pattern.row_idx[at];
                let w = if row == col { 1.0 } else { 2.0 };
                sum += w * values[at] * y[row] * y[col];
            }
        }
        sum
    }

    /// Gradient (free DOFs) and Hessian values of E at x, and with stiffness damping the
    /// elastic Hessian's values alone (empty without).
    fn assemble(&self, x: &[DVec3], t: &StepTerms) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        self.assemble_with(x, t, true)
    }

    /// The gradient of E at x (free DOFs).
    fn gradient(&self, x: &[DVec3], t: &StepTerms) -> Vec<f64> {
        self.assemble_with(x, t, false).0
    }

    fn assemble_with(&self, x: &[DVec3], t: &StepTerms, with_hessian: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut gradient = vec![0.0; self.pattern.dofs];
        let mut values = if with_hessian { vec![0.0; self.pattern.nonzeros()] } else { Vec::new() };
        self.terms.with(&self.elements, &self.config.material, x, with_hessian, |terms| {
            for ((e, term), scatter) in self.elements.iter().zip(terms).zip(&self.pattern.scatter) {
                for (k, &v) in e.vertices.iter().enumerate() {
                    if let Some(d) = self.dof_of[v] {
                        for i in 0..3 {
                            gradient[d + i] += term.gradient[3 * k + i];
                        }
                    }
                }
                if with_hessian {
                    add_hessian(term, scatter, &mut values);
                }
            }
        });
        let mut elastic = Vec::new();
        if !t.damping_stiffness.is_empty() {
            if with_hessian {
                elastic = values.clone();
                values.iter_mut().zip(&t.damping_stiffness).for_each(|(v, d)| *v += d);
            }
            // + β K(xₙ)/h (x − xₙ), using the stored lower triangle.
            let dx = self.free_vector(&x.iter().zip(&t.start).map(|(a, b)| a - b).collect::<Vec<_>>());
            for col in 0..self.pattern.dofs {
                for at in self.pattern.col_ptr[col]..self.pattern.col_ptr[col + 1] {
                    let row = self.pattern.row_idx[at];
                    gradient[row] += t.damping_stiffness[at] * dx[col];
                    if row != col {
                        gradient[col] += t.damping_stiffness[at] * dx[row];
                    }
                }
            }
        }
        for (v, d) in self.dof_of.iter().enumerate() {
            let Some(d) = *d else { continue };
            let m = self.mass[v];
            let w = t.inertia_weight + t.damping_mass_weight;
            let mut g = (x[v] - t.target[v]) * (m * t.inertia_weight) + (x[v] - t.start[v]) * (m * t.damping_mass_weight) - t.external[v];
            let mut h = glam::DMat3::IDENTITY * (m * w);
            for o in &self.config.obstacles {
                if let Some((_, bg, bh)) = self.barrier.vertex_terms(o, &x[v], m) {
                    g += bg;
                    h += bh;
                }
            }
            for i in 0..3 {
                gradient[d + i] += g[i];
                if !with_hessian {
                    continue;
                }
                for j in 0..=i {
                    // Lower triangle of the diagonal block: row d+i ≥ column d+j.
                    let at = self.pattern.col_ptr[d + j] + (i - j);
                    values[at] += h.col(j)[i];
                }
            }
        }
        (gradient, values, elastic)
    }

    /// Newton direction −H⁻¹g and the factor that gave it (none for the gradient
    /// fallback). With `reuse_factor`, first by conjugate gradients preconditioned with the
    /// last factorisation at this time step: between steps and iterations the matrix
    /// moves little (the inertia M/h² dominates it), so a stale factor brings the residual
    /// to `INNER_TOLERANCE` in a few solves, each far cheaper than a factorisation. When
    /// it does not within `INNER_ITERATIONS` (contact switched on, a large rotation), the
    /// matrix is factorised again, with regularisation and the gradient fallback.
    fn direction(&mut self, gradient: &[f64], values: &mut [f64], report: &mut StepReport) -> (Vec<f64>, Option<Arc<Factor>>) {
        let rhs: Vec<f64> = gradient.iter().map(|g| -g).collect();
        let dt = self.config.dt_s;
        if let Some(factor) = self.last_factor.as_ref().filter(|(at, _)| self.config.reuse_factor && *at == dt).map(|(_, f)| Arc::clone(f)) {
            let start = Instant::now();
            let solved = self.pattern.preconditioned_cg(values, &rhs, &factor, INNER_TOLERANCE, INNER_ITERATIONS);
            self.timings.inner_s += start.elapsed().as_secs_f64();
            match solved {
                Ok((d, iterations)) => {
                    report.inner_iterations += iterations;
                    if iterations > REFRESH_AFTER {
                        self.last_factor = None;
                    }
                    return (d, Some(factor));
                }
                Err(iterations) => report.inner_iterations += iterations,
            }
        }
        let scale = self.pattern.diagonal.iter().map(|&at| values[at].abs()).fold(0.0, f64::max).max(1e-300);
        let mut shift = 0.0;
        for attempt in 0..6 {
            if attempt > 0 {
                let next = scale * 1e-10 * 100f64.powi(attempt - 1);
                for &at in &self.pattern.diagonal {
                    values[at] += next - shift;
                }
                shift = next;
                report.regularised_factorizations += 1;
            }
            let start = Instant::now();
            let factor = self.pattern.factorize(values);
            self.timings.factorization_s += start.elapsed().as_secs_f64();
            report.factorizations += 1;
            if let Ok(factor) = factor {
                let start = Instant::now();
                let mut d = rhs.clone();
                factor.solve_in_place(&mut d);
                self.timings.solve_s += start.elapsed().as_secs_f64();
                if d.iter().all(|x| x.is_finite()) {
                    let factor = Arc::new(factor);
                    self.last_factor = Some((dt, Arc::clone(&factor)));
                    return (d, Some(factor));
                }
            }
        }
        report.gradient_fallbacks += 1;
        (gradient.iter().zip(&self.pattern.diagonal).map(|(g, &at)| -g / values[at].abs().max(1e-300)).collect(), None)
    }

    /// Chord steps x ← x − F⁻¹ g(x) with the factor F of the last Newton iteration's
    /// matrix, from where that iteration left x near the solution: true when one finds
    /// its step within the tolerance (x converged, as a Newton iteration would decide, at
    /// the cost of a gradient and a triangular solve instead of a Hessian and a
    /// factorisation); false when a step is too long to take without a line search, would
    /// enter an obstacle, or `CHORD_STEPS` did not get there. On the sim_step beams a
    /// chord step at x equals the Newton step there to four digits (so the matrix barely
    /// changes within the tolerance); on the demo's bake, of 6,463 steps that a chord
    /// step ended away from obstacles, the next Newton step would have moved no vertex
    /// farther than the tolerance (at most 0.9999 of it). In contact the barrier's Hessian
    /// changes faster (3 of 68 would have moved up to 2.2 tolerances), so there the
    /// iteration goes on with Newton.
    fn chord_steps(&self, x: &mut [DVec3], t: &StepTerms, factor: &Factor, absolute_tolerance_m: f64, report: &mut StepReport) -> bool {
        if self.touches(x) {
            return false;
        }
        for _ in 0..CHORD_STEPS {
            let mut d: Vec<f64> = self.gradient(x, t).iter().map(|g| -g).collect();
            factor.solve_in_place(&mut d);
            let step_m = self.largest_vertex_step(&d);
            let tolerance_m = self.tolerance_m(x, t, absolute_tolerance_m);
            if !step_m.is_finite() || step_m > CHORD_FROM * tolerance_m {
                return false;
            }
            if step_m <= tolerance_m {
                return true;
            }
            let dx = self.per_vertex(&d);
            if self.feasible_fraction(x, &dx) < 1.0 {
                return false;
            }
            x.iter_mut().zip(&dx).for_each(|(x, d)| *x += *d);
            report.chord_steps += 1;
            if self.touches(x) {
                return false;
            }
        }
        false
    }

    /// Converged when no vertex would move more than the absolute tolerance, or more than
    /// 1e-5 of how far the body moves in this step (a relative velocity error of 1e-5).
    /// Both are relative to motion that is really there: an absolute threshold on energy
    /// or on a coarse length would accept the inertial prediction of a small vibration and
    /// drop its elastic forces.
    fn tolerance_m(&self, x: &[DVec3], t: &StepTerms, absolute_tolerance_m: f64) -> f64 {
        let motion_m = if t.inertia_weight > 0.0 { x.iter().zip(&t.start).map(|(a, b)| (a - b).length()).fold(0.0, f64::max) } else { 0.0 };
        absolute_tolerance_m.max(1e-5 * motion_m)
    }

    /// True when some vertex of x is within the barrier's activation distance of an
    /// obstacle.
    fn touches(&self, x: &[DVec3]) -> bool {
        x.iter().any(|x| self.config.obstacles.iter().any(|o| o.distance(x).0 < self.barrier.d_hat_m))
    }

    /// A free-DOF vector as one vector per vertex (zero on fixed ones).
    fn per_vertex(&self, d: &[f64]) -> Vec<DVec3> {
        self.dof_of.iter().map(|dof| dof.map_or(DVec3::ZERO, |k| DVec3::new(d[k], d[k + 1], d[k + 2]))).collect()
    }

    /// The longest vertex displacement of a free-DOF vector.
    fn largest_vertex_step(&self, d: &[f64]) -> f64 {
        d.chunks_exact(3).map(|v| DVec3::new(v[0], v[1], v[2]).length()).fold(0.0, f64::max)
    }

    /// Largest step fraction (≤ 1) that keeps every vertex outside every obstacle.
    fn feasible_fraction(&self, x: &[DVec3], dx: &[DVec3]) -> f64 {
        let mut alpha: f64 = 1.0;
        for (xi, di) in x.iter().zip(dx) {
            for o in &self.config.obstacles {
                if let Some(t) = o.first_contact(xi, di) {
                    alpha = alpha.min(0.8 * t);
                }
            }
        }
        alpha
    }

    /// Newton on E from `start` (positions, and E there when known), over all free DOFs
    /// or, with `subspace`, within it, on a worker of rayon's pool. Called from a thread outside it (a single simulation, not
    /// the bake's walks, which already run on the pool), every parallel loop over the
    /// elements would wake both workers and then the caller, three thread switches between
    /// serial factorisations; on a worker it wakes one. The element terms of the 810-tet
    /// bench beam took 0.48 ms per iteration from outside and 0.30 ms on the pool.
    fn minimize(
        &mut self,
        start: (Vec<DVec3>, Option<f64>),
        t: &StepTerms,
        max_iterations: usize,
        absolute_tolerance_m: f64,
        subspace: Option<&Subspace>,
    ) -> Result<(Vec<DVec3>, StepReport), SimError> {
        if rayon::current_thread_index().is_some() {
            self.newton(start, t, max_iterations, absolute_tolerance_m, subspace)
        } else {
            rayon::scope(|_| self.newton(start, t, max_iterations, absolute_tolerance_m, subspace))
        }
    }

    fn newton(
        &mut self,
        (mut x, energy): (Vec<DVec3>, Option<f64>),
        t: &StepTerms,
        max_iterations: usize,
        absolute_tolerance_m: f64,
        subspace: Option<&Subspace>,
    ) -> Result<(Vec<DVec3>, StepReport), SimError> {
        let mut report = StepReport::default();
        let mut energy = energy.unwrap_or_else(|| self.objective(&x, t));
        if !energy.is_finite() {
            return Err(SimError::NotFinite("the starting state (a vertex inside an obstacle?)"));
        }
        let mut last_step = f64::INFINITY;
        let mut previous_full_step_m = None;
        for iteration in 1..=max_iterations {
            report.newton_iterations = iteration;
            let start = Instant::now();
            let (gradient, mut values, elastic) = self.assemble(&x, t);
            self.timings.assembly_s += start.elapsed().as_secs_f64();
            if gradient.iter().chain(&values).any(|g| !g.is_finite()) {
                return Err(SimError::NotFinite("forces or stiffness"));
            }
            let (d, factor) = match subspace {
                Some(s) => (
                    s.newton_direction(&self.pattern, &values, &gradient).ok_or(SimError::Solver("the reduced Newton system has no Cholesky factor".into()))?,
                    None,
                ),
                None => self.direction(&gradient, &mut values, &mut report),
            };
            let dx = self.per_vertex(&d);
            let step_m = self.largest_vertex_step(&d);
            let slope: f64 = gradient.iter().zip(&d).map(|(g, d)| g * d).sum();
            let tolerance_m = self.tolerance_m(&x, t, absolute_tolerance_m);
            if !elastic.is_empty() {
                self.stiffness_at = Some((x.clone(), elastic));
            }
            if step_m <= tolerance_m {
                return Ok((x, report));
            }
            let mut alpha = self.feasible_fraction(&x, &dx);
            let mut accepted = None;
            let start = Instant::now();
            for _ in 0..40 {
                let trial: Vec<DVec3> = x.iter().zip(&dx).map(|(a, b)| a + b * alpha).collect();
                let e = self.objective(&trial, t);
                if e.is_finite() && e <= energy + 1e-4 * alpha * slope.min(0.0) + 1e-12 * energy.abs() {
                    accepted = Some((trial, e));
                    break;
                }
                alpha *= 0.5;
                report.line_search_halvings += 1;
            }
            self.timings.line_search_s += start.elapsed().as_secs_f64();
            let Some((trial, e)) = accepted else {
                // No decrease possible at this precision: converged as far as f64 allows.
                if step_m * alpha <= 1e3 * absolute_tolerance_m {
                    return Ok((x, report));
                }
                return Err(SimError::NoConvergence { iterations: iteration, step_m, tolerance_m: absolute_tolerance_m });
            };
            x = trial;
            energy = e;
            last_step = step_m * alpha;
            if last_step <= absolute_tolerance_m {
                return Ok((x, report));
            }
            // Two full Newton steps in a row that contract predict the next one at no more
            // than e_k (e_k / e_{k−1}) (at least linear convergence: projected Hessians do
            // not always give Newton's quadratic rate, and a quadratic prediction stopped
            // early, 5.8x farther from a tight solve on the sim_step beam). When that is a
            // tenth of the tolerance, the next iteration would only assemble and factorise
            // to find a step below the tolerance and return this x: return it now. When it
            // is near the tolerance, chord steps with this iteration's factor finish the
            // job for a gradient and a solve each instead of a new Hessian and factorisation.
            if alpha == 1.0 {
                if let Some(previous) = previous_full_step_m.filter(|&p| step_m <= 0.25 * p) {
                    let predicted_m = step_m * step_m / previous;
                    if predicted_m <= 0.1 * tolerance_m {
                        return Ok((x, report));
                    }
                    if let Some(factor) = factor.as_ref().filter(|_| predicted_m <= CHORD_FROM * tolerance_m) {
                        let (taken, start) = (report.chord_steps, Instant::now());
                        let converged = self.chord_steps(&mut x, t, factor, absolute_tolerance_m, &mut report);
                        self.timings.chord_s += start.elapsed().as_secs_f64();
                        if converged {
                            return Ok((x, report));
                        }
                        if report.chord_steps > taken {
                            energy = self.objective(&x, t);
                        }
                    }
                }
                previous_full_step_m = Some(step_m);
            } else {
                previous_full_step_m = None;
            }
        }
        Err(SimError::NoConvergence { iterations: max_iterations, step_m: last_step, tolerance_m: absolute_tolerance_m })
    }
}

/// One element's Hessian added into the pattern's values through its scatter table.
#[inline]
fn add_hessian(term: &ElementTerms, scatter: &[(u8, u32)], values: &mut [f64]) {
    for &(entry, at) in scatter {
        values[at as usize] += term.hessian[entry as usize];
    }
}

/// Chord steps start where the last two Newton steps predict the next one within this
/// many tolerances, and each is taken only when it moves no vertex more than this many
/// tolerances (farther, a new Newton iteration with its line search follows).
const CHORD_FROM: f64 = 10.0;
/// At most this many chord steps after a Newton iteration.
const CHORD_STEPS: usize = 3;
/// Stiffness damping takes the Hessian of the last Newton iteration when no vertex is
/// farther than this fraction of the step's motion from where it ends (see
/// `elastic_hessian`).
const DAMPING_NEAR: f64 = 1e-3;
/// A Newton direction by conjugate gradients stops when the residual, measured with the
/// preconditioner, is this fraction of the right-hand side's: the direction is exact to
/// about this in the energy norm, far below what moves a converged step (the iteration
/// stops on steps of 1e-5 of the motion, where the quadratic model is exact to more).
const INNER_TOLERANCE: f64 = 1e-3;
/// Conjugate-gradient iterations before the matrix is factorised again: a triangular
/// solve and a product each, against a factorisation worth 12-21 solves at 2-22k tets
/// (benches/sim_step.rs).
const INNER_ITERATIONS: usize = 8;
/// A direction that took more conjugate-gradient iterations than this is the last one
/// from its factor: the next factorises. A stale factor costs about half an iteration
/// more with every direction; refreshing after 4 kept a real bake (bake/scenes/teapot,
/// 7,668 tets, E = 50 kPa) at 0.05 factorisations and 5.9 iterations a step, against
/// 2.12 factorisations a step without reuse.
const REFRESH_AFTER: usize = 4;

impl Simulator for FemSimulator {
    fn vertex_count(&self) -> usize {
        self.x.len()
    }
    fn rest_positions(&self) -> &[DVec3] {
        &self.mesh.positions
    }
    fn positions(&self) -> &[DVec3] {
        &self.x
    }
    fn velocities(&self) -> &[DVec3] {
        &self.v
    }
    fn masses(&self) -> &[f64] {
        &self.mass
    }
    fn dt_s(&self) -> f64 {
        self.config.dt_s
    }

    fn set_state(&mut self, positions: &[DVec3], velocities: &[DVec3]) -> Result<(), SimError> {
        let n = self.x.len();
        if positions.len() != n || velocities.len() != n {
            return Err(SimError::InvalidInput(format!("state needs {n} positions and velocities")));
        }
        if positions.iter().chain(velocities).any(|p| !p.is_finite()) {
            return Err(SimError::NotFinite("the new state"));
        }
        self.x = positions.to_vec();
        self.v = velocities.to_vec();
        self.last_factor = None;
        self.stiffness_at = None;
        for (v, d) in self.dof_of.iter().enumerate() {
            if d.is_none() {
                self.x[v] = self.mesh.positions[v];
                self.v[v] = DVec3::ZERO;
            }
        }
        Ok(())
    }

    fn apply_impulse(&mut self, impulse: &[DVec3]) -> Result<(), SimError> {
        if impulse.len() != self.x.len() {
            return Err(SimError::InvalidInput(format!("impulse has {} vectors for {} vertices", impulse.len(), self.x.len())));
        }
        if impulse.iter().any(|i| !i.is_finite()) {
            return Err(SimError::NotFinite("the impulse"));
        }
        for (v, i) in impulse.iter().enumerate() {
            if self.dof_of[v].is_some() {
                self.v[v] += i / self.mass[v];
            }
        }
        Ok(())
    }

    fn set_force(&mut self, force: usize) -> Result<(), SimError> {
        if force > self.config.forces.len() {
            return Err(SimError::InvalidInput(format!("force {force} does not exist ({} defined)", self.config.forces.len())));
        }
        self.force = force;
        Ok(())
    }

    fn step(&mut self) -> Result<StepReport, SimError> {
        self.advance_substepping(None, 0)
    }

    /// Static equilibrium under the current force field (no inertia, no damping), from
    /// the current positions. Used for rest states and validation. When Newton alone
    /// stalls (a body so soft that it sags or buckles far under its load: the static
    /// problem is non-convex on the way), the body is first relaxed dynamically, damped
    /// near critically, and Newton finishes from where it comes to a stop.
    fn take_timings(&mut self) -> Timings {
        std::mem::take(&mut self.timings)
    }

    fn solve_static(&mut self) -> Result<StepReport, SimError> {
        let saved = (self.x.clone(), self.v.clone());
        match self.newton_static() {
            Err(SimError::NoConvergence { .. }) => {
                let result = self.relax().and_then(|relaxation| {
                    let mut report = self.newton_static()?;
                    report += relaxation;
                    Ok(report)
                });
                if result.is_err() {
                    (self.x, self.v) = saved;
                }
                result
            }
            other => other,
        }
    }

    fn extent_m(&self) -> f64 {
        self.mesh.bounding_box_diagonal()
    }

    fn summary(&self) -> String {
        format!("{} tets, {} vertices", self.mesh.tets.len(), self.x.len())
    }

    /// True when some vertex is within the barrier's activation distance of an obstacle.
    fn in_contact(&self) -> bool {
        self.touches(&self.x)
    }

    /// K: the elastic and barrier Hessians at the current positions; C = αI + β K_elastic
    /// (the Rayleigh damping the step freezes at its start); backward Euler.
    fn linear_dynamics(&self, modes: &[Vec<f64>]) -> Option<LinearDynamics> {
        let subspace = self.subspace(modes);
        let (_, total, _) = self.assemble(&self.x, &self.still_terms());
        let elastic = self.elastic_hessian(1.0);
        let r = modes.len();
        let (alpha, beta) = (self.config.mass_damping_per_s, self.config.stiffness_damping_s);
        let damping =
            subspace.reduced_matrix(&self.pattern, &elastic).iter().enumerate().map(|(at, k)| beta * k + if at % (r + 1) == 0 { alpha } else { 0.0 }).collect();
        Some(LinearDynamics {
            stiffness: subspace.reduced_matrix(&self.pattern, &total),
            damping,
            integrator: Integrator::BackwardEuler { dt_s: self.config.dt_s },
        })
    }
}

impl FemSimulator {
    /// Newton on the static problem from the current positions.
    fn newton_static(&mut self) -> Result<StepReport, SimError> {
        let terms = StepTerms {
            inertia_weight: 0.0,
            target: self.x.clone(),
            start: self.x.clone(),
            external: self.external_forces(),
            damping_stiffness: Vec::new(),
            damping_mass_weight: 0.0,
        };
        let x0 = self.x.clone();
        let max = self.config.max_newton_iterations.max(200);
        let (x, report) = self.minimize((x0, None), &terms, max, self.static_tolerance_m(), None)?;
        self.x = x;
        self.v.iter_mut().for_each(|v| *v = DVec3::ZERO);
        Ok(report)
    }

    /// An equilibrium needs no tighter than 1e-7 of the body's size: unlike a time step,
    /// no small correction here carries the motion.
    fn static_tolerance_m(&self) -> f64 {
        self.tolerance_m.max(1e-7 * self.mesh.bounding_box_diagonal())
    }

    /// Dynamic relaxation: backward Euler steps under the current forces with mass
    /// damping 2ω₀ (critical for the lowest mode of the body linearised where it starts),
    /// from rest, until every vertex moves less than the static tolerance per step or
    /// `RELAX_STEPS` steps. Leaves the body still, near its equilibrium.
    fn relax(&mut self) -> Result<StepReport, SimError> {
        const RELAX_STEPS: usize = 4000;
        let omega0 = 2.0 * std::f64::consts::PI * self.lowest_natural_frequency_hz(30)?;
        let damping = self.config.mass_damping_per_s;
        self.config.mass_damping_per_s = damping.max(2.0 * omega0);
        self.v.iter_mut().for_each(|v| *v = DVec3::ZERO);
        let still_m = self.static_tolerance_m();
        let mut total = StepReport::default();
        let mut result = Ok(());
        for _ in 0..RELAX_STEPS {
            match self.advance(None) {
                Ok(r) => total += r,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
            if self.v.iter().all(|v| v.length() * self.config.dt_s < still_m) {
                break;
            }
        }
        self.config.mass_damping_per_s = damping;
        self.v.iter_mut().for_each(|v| *v = DVec3::ZERO);
        result.map(|_| total)
    }

    /// The reduced space spanned by `modes` (3V columns, mass-orthonormal, zero on fixed
    /// vertices) around the rest shape.
    pub fn subspace(&self, modes: &[Vec<f64>]) -> Subspace {
        Subspace::new(modes, &self.dof_of, self.pattern.dofs, &self.mass)
    }

    /// Moves the state into `subspace`: x = X + Φ Φᵀ M (x − X), v = Φ Φᵀ M v.
    pub fn restrict_state(&mut self, subspace: &Subspace) {
        let u: Vec<DVec3> = self.x.iter().zip(&self.mesh.positions).map(|(x, r)| x - r).collect();
        let u = subspace.restrict(&u);
        self.x = self.mesh.positions.iter().zip(&u).map(|(r, u)| r + u).collect();
        self.v = subspace.restrict(&self.v);
    }

    /// One backward Euler step of the reduced nonlinear model: the same incremental
    /// potential as `step`, minimised over x = X + Φ q (state must be in the subspace).
    pub fn step_reduced(&mut self, subspace: &Subspace) -> Result<StepReport, SimError> {
        self.advance_substepping(Some(subspace), 0)
    }

    /// One step of dt; when Newton does not converge (a violent hit into an obstacle:
    /// the barrier makes the step's energy very stiff), the same interval again from the
    /// same start as two half steps, each halved again if need be, at most
    /// `MAX_STEP_HALVINGS` times (2³ = 8 substeps). Deterministic: only a step that
    /// failed at the scene's dt is ever subdivided.
    fn advance_substepping(&mut self, subspace: Option<&Subspace>, depth: u32) -> Result<StepReport, SimError> {
        const MAX_STEP_HALVINGS: u32 = 3;
        match self.advance(subspace) {
            Err(SimError::NoConvergence { .. }) if depth < MAX_STEP_HALVINGS => {
                let (dt, saved) = (self.config.dt_s, (self.x.clone(), self.v.clone()));
                self.config.dt_s = 0.5 * dt;
                let result = self.advance_substepping(subspace, depth + 1).and_then(|mut first| {
                    first += self.advance_substepping(subspace, depth + 1)?;
                    Ok(first)
                });
                self.config.dt_s = dt;
                if result.is_err() {
                    (self.x, self.v) = saved;
                }
                result
            }
            other => other,
        }
    }

    fn advance(&mut self, subspace: Option<&Subspace>) -> Result<StepReport, SimError> {
        let terms = self.step_terms();
        let h = self.config.dt_s;
        // Start Newton from a prediction when it is outside every obstacle: right after
        // a step of this size, x + h v' with v' = 2v − v_before, the velocity extrapolated
        // linearly (3.4-3.5 Newton iterations a step on the sim_step beams, against 4.5
        // from the inertial x + h v, before chord steps; the inertial start follows a hit,
        // a new state or a new dt).
        let predicted: Vec<DVec3> = match &self.last_step {
            Some((dt, before, after)) if *dt == h && *after == self.v => {
                self.x.iter().zip(&self.v).zip(before).map(|((x, v), b)| x + (v * 2.0 - b) * h).collect()
            }
            _ => terms.target.clone(),
        };
        let clamped = |x: Vec<DVec3>| -> Vec<DVec3> {
            x.into_iter().enumerate().map(|(v, p)| if self.dof_of[v].is_some() { p } else { self.mesh.positions[v] }).collect()
        };
        let predicted = clamped(predicted);
        let energy = self.objective(&predicted, &terms);
        let start = if energy.is_finite() { (predicted, Some(energy)) } else { (clamped(self.x.clone()), None) };
        let max = self.config.max_newton_iterations;
        let (x, report) = self.minimize(start, &terms, max, self.tolerance_m, subspace)?;
        let v: Vec<DVec3> = x.iter().zip(&self.x).map(|(a, b)| (a - b) / h).collect();
        if x.iter().chain(&v).any(|p| !p.is_finite()) {
            return Err(SimError::NotFinite("the new state"));
        }
        self.x = x;
        self.last_step = Some((h, std::mem::replace(&mut self.v, v.clone()), v));
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::generate::beam;
    use crate::sim::material::{Material, Model};

    /// A clamped beam with stiffness damping, kicked into bending.
    fn kicked_beam() -> FemSimulator {
        let mut config = SimConfig::new(Material::new(Model::StableNeoHookean, 1e5, 0.4).unwrap(), 1000.0, 1.0 / 60.0);
        config.stiffness_damping_s = 0.002;
        config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
        let mut sim = FemSimulator::new(beam(0.5, 0.1, 0.1, 2), config).unwrap();
        let kick: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| DVec3::new(0.0, 1.0, 0.0) * (m * p.x * 2.0)).collect();
        sim.apply_impulse(&kick).unwrap();
        sim
    }

    /// Kept where a step converged on assembling at its end: a body at rest (or in
    /// contact, where chord steps do not end steps) does that every step.
    #[test]
    fn stiffness_damping_kept_from_the_last_newton_iteration_is_the_matrix_assembled_anew() {
        let mut sim = kicked_beam();
        sim.config.gravity_m_s2 = DVec3::ZERO;
        let rest = sim.rest_positions().to_vec();
        sim.set_state(&rest, &vec![DVec3::ZERO; rest.len()]).unwrap();
        let mut kept = 0;
        for _ in 0..10 {
            sim.step().unwrap();
            if sim.stiffness_at.as_ref().is_some_and(|(at, _)| *at == sim.x) {
                kept += 1;
                let fresh = sim.elastic_values(&sim.x.clone());
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&sim.elastic_hessian(1.0)), bits(&fresh));
            }
        }
        assert!(kept >= 9, "the last iteration's Hessian was kept for {kept} of 10 steps");
    }

    #[test]
    fn every_step_ends_where_a_further_newton_step_would_move_no_vertex_beyond_the_tolerance() {
        let mut sim = kicked_beam();
        let mut chord_steps = 0;
        for _ in 0..12 {
            let mut before = sim.clone();
            let report = sim.step().unwrap();
            chord_steps += report.chord_steps;
            // The step's own objective, from the state it started in.
            let terms = before.step_terms();
            let mut check = before.clone();
            check.last_factor = None;
            let (gradient, mut values, _) = check.assemble(&sim.x, &terms);
            let (d, _) = check.direction(&gradient, &mut values, &mut StepReport::default());
            let tolerance_m = check.tolerance_m(&sim.x, &terms, check.tolerance_m);
            let next_m = check.largest_vertex_step(&d);
            assert!(next_m <= tolerance_m, "after {report:?}: a Newton step would move {next_m:e} m, tolerance {tolerance_m:e} m");
        }
        assert!(chord_steps > 0, "no step ended with chord steps");
    }

    #[test]
    fn the_extrapolated_start_reaches_the_step_the_inertial_start_reaches_in_fewer_iterations() {
        let mut extrapolated = kicked_beam();
        let mut iterations = [0, 0];
        for _ in 0..12 {
            let mut inertial = extrapolated.clone();
            inertial.last_step = None;
            let start = extrapolated.x.clone();
            iterations[0] += extrapolated.step().unwrap().newton_iterations;
            iterations[1] += inertial.step().unwrap().newton_iterations;
            // Each stops when its next Newton step would move no vertex more than the
            // tolerance: 1e-5 of the motion of this step here.
            let motion_m = extrapolated.x.iter().zip(&start).map(|(a, b)| (a - b).length()).fold(0.0, f64::max);
            let apart_m = extrapolated.x.iter().zip(&inertial.x).map(|(a, b)| (a - b).length()).fold(0.0, f64::max);
            assert!(apart_m <= 4.0 * 1e-5 * motion_m, "{apart_m:e} m apart after a step of {motion_m:e} m");
        }
        assert!(iterations[0] < iterations[1], "Newton iterations, extrapolated against inertial start: {iterations:?}");
    }

    /// Directions by conjugate gradients with the last factor end each step where
    /// factorising every iteration does, within what the steps stop at (1e-5 of a step's
    /// motion), for a fraction of the factorisations.
    #[test]
    fn reusing_the_factor_ends_steps_where_factorising_every_iteration_does_with_fewer_factorisations() {
        let mut fresh = kicked_beam();
        fresh.config.reuse_factor = false;
        let mut reused = kicked_beam();
        let (mut factorizations, mut inner) = ([0, 0], 0);
        for step in 0..12 {
            let start = fresh.x.clone();
            let (a, b) = (reused.step().unwrap(), fresh.step().unwrap());
            factorizations[0] += a.factorizations;
            factorizations[1] += b.factorizations;
            inner += a.inner_iterations;
            assert_eq!(b.inner_iterations, 0);
            let motion_m = fresh.x.iter().zip(&start).map(|(a, b)| (a - b).length()).fold(0.0, f64::max);
            let apart_m = reused.x.iter().zip(&fresh.x).map(|(a, b)| (a - b).length()).fold(0.0, f64::max);
            assert!(apart_m <= 4.0 * 1e-5 * motion_m, "step {step}: {apart_m:e} m apart after a step of {motion_m:e} m ({a:?})");
            // The next step from the same state, the reused factor kept.
            (reused.x, reused.v, reused.last_step) = (fresh.x.clone(), fresh.v.clone(), fresh.last_step.clone());
        }
        assert!(2 * factorizations[0] <= factorizations[1], "factorisations reused against fresh: {factorizations:?} ({inner} CG iterations)");
        assert!(inner > 0);
    }
}
