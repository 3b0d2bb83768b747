//! The FEM in a reduced basis at a run-time cost: the elastic energy, forces and stiffness
//! summed over a few tets with nonnegative weights (cubature: An, Kim and James, "Optimizing
//! Cubature for Efficient Integration of Subspace Deformations", 2008), chosen so that on
//! training poses the weighted sum of their reduced forces matches the sum over every
//! element; the barrier exactly, at the vertices that come near an obstacle in training;
//! one backward Euler step solved in the r coordinates by a few Newton iterations.
//!
//! Coordinates are those of a mass-orthonormal basis Φ (Φᵀ M Φ = I) about the undeformed
//! mesh: x = X + Φ q, so the inertia of a step is ½ |q − q_target|² / h² and an impulse I
//! is the velocity jump Φᵀ I.

use std::cell::Cell;

use glam::DVec3;
use nalgebra::{DMatrix, DVector, Matrix3};
use rayon::prelude::*;

use super::elements::Element;
use super::fem::FemSimulator;
use super::material::Material;
use super::mesh::na;
use super::obstacle::{Barrier, Obstacle};
use super::{SimError, Simulator};

/// Tets and their weights; `relative_error` is what the weighted sum misses of the reduced
/// forces on the training poses (each pose's force normalised to 1), RMS over the poses.
#[derive(Clone, Debug)]
pub struct Cubature {
    pub elements: Vec<usize>,
    pub weights: Vec<f64>,
    pub relative_error: f64,
}

/// x = X + Φ q at every vertex of the mesh.
fn positions(rest: &[DVec3], modes: &[Vec<f64>], q: &[f64]) -> Vec<DVec3> {
    rest.iter()
        .enumerate()
        .map(|(v, x)| x + modes.iter().zip(q).fold(DVec3::ZERO, |u, (phi, &q)| u + DVec3::new(phi[3 * v], phi[3 * v + 1], phi[3 * v + 2]) * q))
        .collect()
}

/// One tet in the reduced coordinates. F is affine in q, F = I + Σᵢ qᵢ Gᵢ with Gᵢ = D_s(φᵢ)
/// D_m⁻¹ (the undeformed mesh has F = I), so its reduced gradient is V Gᵢ : P and its
/// Hessian V vec(Gᵢ)ᵀ H₉ vec(Gⱼ): 9 numbers per mode instead of the 12 of its vertices'
/// rows of Φ, and no 12 × 12 element matrix.
#[derive(Clone)]
struct ReducedTet {
    /// vec(Gᵢ) (column-major) for every mode i, mode after mode: 9 r.
    jacobian: Vec<f64>,
    volume_m3: f64,
}

impl ReducedTet {
    fn new(modes: &[Vec<f64>], element: &Element) -> Self {
        let t = element.vertices;
        let mut jacobian = Vec::with_capacity(9 * modes.len());
        for phi in modes {
            let at = |k: usize| DVec3::new(phi[3 * t[k]], phi[3 * t[k] + 1], phi[3 * t[k] + 2]);
            let ds = Matrix3::from_columns(&[na(at(1) - at(0)), na(at(2) - at(0)), na(at(3) - at(0))]);
            jacobian.extend_from_slice((ds * element.rest_inverse).as_slice());
        }
        Self { jacobian, volume_m3: element.rest_volume_m3 }
    }

    fn deformation_gradient(&self, q: &[f64]) -> Matrix3<f64> {
        let mut f = Matrix3::identity();
        for (g, &q) in self.jacobian.chunks_exact(9).zip(q) {
            f.as_mut_slice().iter_mut().zip(g).for_each(|(f, g)| *f += q * g);
        }
        f
    }

    /// Adds w times the tet's energy to `energy`, its reduced gradient to `gradient` and
    /// (when given) its reduced projected Hessian to `matrix`; false where F has turned
    /// inside out past what the energy allows (not finite).
    fn add(&self, material: &Material, q: &[f64], w: f64, energy: &mut f64, gradient: Option<&mut [f64]>, matrix: Option<&mut DMatrix<f64>>) -> bool {
        let f = self.deformation_gradient(q);
        let density = material.density(&f, matrix.is_some());
        let wv = w * self.volume_m3;
        *energy += wv * density.energy;
        if let Some(gradient) = gradient {
            let p = density.stress;
            for (out, g) in gradient.iter_mut().zip(self.jacobian.chunks_exact(9)) {
                *out += wv * p.as_slice().iter().zip(g).map(|(p, g)| p * g).sum::<f64>();
            }
        }
        if let (Some(matrix), Some(h9)) = (matrix, density.hessian) {
            let r = q.len();
            let hg: Vec<[f64; 9]> = self.jacobian.chunks_exact(9).map(|g| std::array::from_fn(|row| (0..9).map(|c| h9[(row, c)] * g[c]).sum())).collect();
            for (i, gi) in self.jacobian.chunks_exact(9).enumerate() {
                for (j, hgj) in hg.iter().enumerate().take(i + 1) {
                    let value = wv * gi.iter().zip(hgj).map(|(a, b)| a * b).sum::<f64>();
                    matrix[(i, j)] += value;
                    if i != j {
                        matrix[(j, i)] += value;
                    }
                }
            }
            debug_assert_eq!(matrix.nrows(), r);
        }
        density.energy.is_finite()
    }
}

/// Greedy nonnegative least squares over the mesh's tets: add the tet whose reduced forces
/// best point along what the chosen ones still miss, refit every weight (Lawson–Hanson),
/// until the forces on `poses` (reduced coordinates) are matched within `tolerance` or
/// `max_elements` are chosen.
pub fn train(sim: &FemSimulator, modes: &[Vec<f64>], poses: &[Vec<f64>], max_elements: usize, tolerance: f64) -> Cubature {
    let r = modes.len();
    let material = sim.config.material;
    let rows = poses.len() * r;
    // Column e: element e's reduced force at every pose, pose-major.
    let columns: Vec<Vec<f64>> = sim
        .elements()
        .par_iter()
        .map(|e| {
            let tet = ReducedTet::new(modes, e);
            let mut column = vec![0.0; rows];
            for (q, out) in poses.iter().zip(column.chunks_exact_mut(r)) {
                tet.add(&material, q, 1.0, &mut 0.0, Some(out), None);
            }
            column
        })
        .collect();
    // Every pose weighs the same: its rows scaled to a total force of norm 1.
    let mut target = vec![0.0; rows];
    columns.iter().for_each(|c| target.iter_mut().zip(c).for_each(|(t, c)| *t += c));
    let scales: Vec<f64> = target.chunks_exact(r).map(|b| 1.0 / b.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300)).collect();
    let scale = |column: &mut Vec<f64>| column.chunks_exact_mut(r).zip(&scales).for_each(|(b, s)| b.iter_mut().for_each(|x| *x *= s));
    let mut columns = columns;
    columns.par_iter_mut().for_each(scale);
    scale(&mut target);
    let norms: Vec<f64> = columns.iter().map(|c| c.iter().map(|x| x * x).sum::<f64>().sqrt()).collect();
    let target_norm = target.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();

    let (mut chosen, mut weights) = (Vec::<usize>::new(), Vec::<f64>::new());
    let mut residual = target.clone();
    while chosen.len() < max_elements && dot(&residual, &residual).sqrt() > tolerance * target_norm {
        let best = (0..columns.len())
            .into_par_iter()
            .filter(|e| norms[*e] > 0.0 && !chosen.contains(e))
            .map(|e| (e, dot(&columns[e], &residual) / norms[e]))
            .filter(|(_, score)| *score > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
        let Some((e, _)) = best else { break };
        chosen.push(e);
        let k = chosen.len();
        let gram = DMatrix::from_fn(k, k, |i, j| dot(&columns[chosen[i]], &columns[chosen[j]]));
        let rhs = DVector::from_fn(k, |i, _| dot(&columns[chosen[i]], &target));
        weights = nnls(&gram, &rhs).iter().copied().collect();
        residual.copy_from_slice(&target);
        for (&e, &w) in chosen.iter().zip(&weights) {
            residual.iter_mut().zip(&columns[e]).for_each(|(res, c)| *res -= w * c);
        }
    }
    let relative_error = (dot(&residual, &residual) / poses.len().max(1) as f64).sqrt();
    let kept: Vec<(usize, f64)> = chosen.into_iter().zip(weights).filter(|(_, w)| *w > 0.0).collect();
    Cubature { elements: kept.iter().map(|k| k.0).collect(), weights: kept.iter().map(|k| k.1).collect(), relative_error }
}

/// min |A w − b| over w ≥ 0 from the normal equations G = AᵀA, h = Aᵀb (Lawson and
/// Hanson's active set).
fn nnls(gram: &DMatrix<f64>, rhs: &DVector<f64>) -> DVector<f64> {
    let k = rhs.len();
    let mut x = DVector::zeros(k);
    let mut passive = vec![false; k];
    let solve = |passive: &[bool]| -> DVector<f64> {
        let set: Vec<usize> = (0..k).filter(|&i| passive[i]).collect();
        let g = DMatrix::from_fn(set.len(), set.len(), |i, j| gram[(set[i], set[j])]);
        let h = DVector::from_fn(set.len(), |i, _| rhs[set[i]]);
        let ridge = 1e-12 * g.diagonal().max();
        let z = (g + DMatrix::identity(set.len(), set.len()) * ridge).cholesky().map_or_else(|| DVector::zeros(set.len()), |c| c.solve(&h));
        let mut full = DVector::zeros(k);
        set.iter().zip(z.iter()).for_each(|(&i, &v)| full[i] = v);
        full
    };
    for _ in 0..3 * k + 10 {
        let w = rhs - gram * &x;
        let Some(t) = (0..k).filter(|&i| !passive[i] && w[i] > 1e-14).max_by(|&a, &b| w[a].total_cmp(&w[b])) else { break };
        passive[t] = true;
        loop {
            let z = solve(&passive);
            if (0..k).filter(|&i| passive[i]).all(|i| z[i] > 0.0) {
                x = z;
                break;
            }
            let alpha = (0..k).filter(|&i| passive[i] && z[i] <= 0.0).map(|i| x[i] / (x[i] - z[i])).fold(1.0f64, f64::min);
            x += (z - &x) * alpha;
            for i in 0..k {
                if passive[i] && x[i] <= 1e-15 {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
        }
    }
    x
}

struct Tet {
    tet: ReducedTet,
    weight: f64,
}

struct ContactVertex {
    rest: DVec3,
    /// Φ at the vertex, 3 × r.
    rows: Vec<f64>,
    mass: f64,
}

/// A reduced state: coordinates, their velocities and the force switched on.
#[derive(Clone, Debug)]
pub struct ReducedState {
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub force: usize,
    /// The last step's velocities before and after it: while `v` is still its result, the
    /// next step's Newton starts from the velocity extrapolated from the two.
    last: Option<(Vec<f64>, Vec<f64>)>,
}

/// Energy, gradient and matrix of one step's objective in q.
struct Terms {
    energy: f64,
    gradient: Vec<f64>,
    matrix: DMatrix<f64>,
}

/// The reduced model: cubature tets, contact vertices, and per force the reduced external
/// force that holds that force's rest state in equilibrium in this model.
pub struct CubatureModel {
    r: usize,
    dt_s: f64,
    mass_damping_per_s: f64,
    stiffness_damping_s: f64,
    material: Material,
    tets: Vec<Tet>,
    contacts: Vec<ContactVertex>,
    obstacles: Vec<Obstacle>,
    barrier: Barrier,
    external: Vec<Vec<f64>>,
    rest_states: Vec<Vec<f64>>,
    /// Iterations a step at most; fewer when one moves q by less than `tolerance` of the
    /// step's motion (in the mass norm, which is q's).
    pub iterations: usize,
    pub tolerance: f64,
    /// Iterations and steps taken so far.
    pub iterations_taken: Cell<(usize, usize)>,
    /// What the tets miss of the reduced forces on their training poses.
    pub training_error: f64,
}

impl CubatureModel {
    /// The model of `sim`'s physics in `modes` with the tets of `cubature`. `rest_states`:
    /// each force's rest state in q (index 0: gravity only). Contact vertices: those that
    /// come within the barrier's reach of an obstacle when moved `reach` times the
    /// farthest they move from force 0's rest in `poses` and the rest states (a hit
    /// between the baked ones, or a burst, carries a vertex in a direction of its own).
    pub fn new(sim: &FemSimulator, modes: &[Vec<f64>], cubature: &Cubature, rest_states: &[Vec<f64>], poses: &[Vec<f64>], reach: f64) -> Self {
        let r = modes.len();
        let rest = sim.rest_positions();
        let tets =
            cubature.elements.iter().zip(&cubature.weights).map(|(&e, &weight)| Tet { tet: ReducedTet::new(modes, &sim.elements()[e]), weight }).collect();
        let obstacles = sim.config.obstacles.clone();
        let barrier = sim.barrier();
        let at_rest = rest_states.first().map_or_else(|| rest.to_vec(), |q| positions(rest, modes, q));
        let mut farthest = vec![0.0f64; rest.len()];
        for q in poses.iter().chain(rest_states) {
            for (v, x) in positions(rest, modes, q).iter().enumerate() {
                farthest[v] = farthest[v].max((*x - at_rest[v]).length());
            }
        }
        let near: Vec<bool> = at_rest.iter().zip(&farthest).map(|(x, far)| obstacles.iter().any(|o| o.distance(x).0 < barrier.d_hat_m + reach * far)).collect();
        let contacts = (0..rest.len())
            .filter(|&v| near[v] && sim.masses()[v] > 0.0 && modes.iter().any(|phi| phi[3 * v..3 * v + 3].iter().any(|&p| p != 0.0)))
            .map(|v| ContactVertex { rest: rest[v], rows: (0..3).flat_map(|a| modes.iter().map(move |phi| phi[3 * v + a])).collect(), mass: sim.masses()[v] })
            .collect();
        let c = &sim.config;
        let mut model = Self {
            r,
            dt_s: c.dt_s,
            mass_damping_per_s: c.mass_damping_per_s,
            stiffness_damping_s: c.stiffness_damping_s,
            material: c.material,
            tets,
            contacts,
            obstacles,
            barrier,
            external: Vec::new(),
            rest_states: rest_states.to_vec(),
            iterations: 30,
            tolerance: 1e-3,
            iterations_taken: Cell::default(),
            training_error: cubature.relative_error,
        };
        let zero = vec![0.0; r];
        for q in rest_states {
            let mut external = model.elastic(q, true, false).map_or_else(|| zero.clone(), |t| t.gradient);
            let (_, g, _) = model.contact(q, false).unwrap_or((0.0, zero.clone(), None));
            external.iter_mut().zip(&g).for_each(|(e, g)| *e += g);
            model.external.push(external);
        }
        model
    }

    pub fn rank(&self) -> usize {
        self.r
    }

    pub fn tet_count(&self) -> usize {
        self.tets.len()
    }

    pub fn contact_count(&self) -> usize {
        self.contacts.len()
    }

    /// Force `force`'s rest state, still.
    pub fn rest(&self, force: usize) -> ReducedState {
        ReducedState { q: self.rest_states[force].clone(), v: vec![0.0; self.r], force, last: None }
    }

    /// The cubature's elastic energy, reduced gradient (when asked for) and Hessian (when
    /// asked for); `None` where an element's energy is not finite.
    fn elastic(&self, q: &[f64], with_gradient: bool, with_hessian: bool) -> Option<Terms> {
        let r = self.r;
        let n = if with_hessian { r } else { 0 };
        let mut out = Terms { energy: 0.0, gradient: vec![0.0; if with_gradient { r } else { 0 }], matrix: DMatrix::zeros(n, n) };
        for t in &self.tets {
            let gradient = with_gradient.then_some(&mut out.gradient[..]);
            let matrix = with_hessian.then_some(&mut out.matrix);
            if !t.tet.add(&self.material, q, t.weight, &mut out.energy, gradient, matrix) {
                return None;
            }
        }
        Some(out)
    }

    /// The barrier at the contact vertices: energy, reduced gradient and (when asked for)
    /// Hessian; `None` when a vertex is inside an obstacle.
    fn contact(&self, q: &[f64], with_hessian: bool) -> Option<(f64, Vec<f64>, Option<DMatrix<f64>>)> {
        let r = self.r;
        let (mut energy, mut gradient) = (0.0, vec![0.0; r]);
        let mut matrix = with_hessian.then(|| DMatrix::zeros(r, r));
        for c in &self.contacts {
            let row = |a: usize| &c.rows[a * r..(a + 1) * r];
            let along = |a: usize| row(a).iter().zip(q).map(|(p, q)| p * q).sum::<f64>();
            let x = c.rest + DVec3::new(along(0), along(1), along(2));
            for o in &self.obstacles {
                if o.distance(&x).0 <= 0.0 {
                    return None;
                }
                let Some((e, g, h)) = self.barrier.vertex_terms(o, &x, c.mass) else { continue };
                energy += e;
                for a in 0..3 {
                    gradient.iter_mut().zip(row(a)).for_each(|(out, p)| *out += g[a] * p);
                }
                if let Some(m) = matrix.as_mut() {
                    for a in 0..3 {
                        for b in 0..3 {
                            let hab = h.col(b)[a];
                            if hab == 0.0 {
                                continue;
                            }
                            for i in 0..r {
                                let c = hab * row(a)[i];
                                for j in 0..r {
                                    m[(i, j)] += c * row(b)[j];
                                }
                            }
                        }
                    }
                }
            }
        }
        Some((energy, gradient, matrix))
    }

    /// One step of the scene's dt: the incremental potential of backward Euler (the FEM's
    /// own, its stiffness damping β/h K(qₙ) with the Hessian where the step starts),
    /// minimised by chord iterations on that same Hessian (each a gradient of the cubature
    /// and an r × r solve; a Newton iteration's Hessians cost more than the extra
    /// iterations they save) from the velocity extrapolated from the last step, each with a
    /// backtracking line search, until one moves q by less than `tolerance` of the step's
    /// motion or `iterations` are spent.
    pub fn step(&self, state: &mut ReducedState) -> Result<(), SimError> {
        let (r, h) = (self.r, self.dt_s);
        let k = state.force.min(self.external.len() - 1);
        let start = state.q.clone();
        let target: Vec<f64> = start.iter().zip(&state.v).map(|(q, v)| q + h * v).collect();
        let (inertia, mass_damping) = (1.0 / (h * h), self.mass_damping_per_s / h);
        let stiffness = self.elastic(&start, false, true).ok_or(SimError::NotFinite("the reduced state"))?.matrix;
        let damping = &stiffness * (self.stiffness_damping_s / h);
        let chord = &stiffness + &damping + DMatrix::identity(r, r) * (inertia + mass_damping);
        // The objective's energy, gradient and iteration matrix at q (a tet's energy and
        // stress share their work: a line search's trial that is taken is the next
        // iteration's start, evaluated once).
        let objective = |q: &[f64]| -> Option<Terms> {
            let mut t = self.elastic(q, true, false)?;
            let (e, g, contact) = self.contact(q, true)?;
            t.energy += e;
            let dq = DVector::from_iterator(r, q.iter().zip(&start).map(|(a, b)| a - b));
            let damping_force = &damping * &dq;
            for i in 0..r {
                let to_target = q[i] - target[i];
                t.energy +=
                    0.5 * inertia * to_target * to_target + 0.5 * mass_damping * dq[i] * dq[i] - self.external[k][i] * q[i] + 0.5 * dq[i] * damping_force[i];
                t.gradient[i] += g[i] + inertia * to_target + mass_damping * dq[i] - self.external[k][i] + damping_force[i];
            }
            t.matrix = contact.map_or_else(|| chord.clone(), |m| &chord + m);
            Some(t)
        };
        let predicted: Vec<f64> = match &state.last {
            Some((before, after)) if *after == state.v => start.iter().zip(&state.v).zip(before).map(|((q, v), b)| q + h * (2.0 * v - b)).collect(),
            _ => target.clone(),
        };
        let (mut q, mut at) = match objective(&predicted) {
            Some(t) => (predicted, t),
            None => (start.clone(), objective(&start).ok_or(SimError::NotFinite("the reduced state"))?),
        };
        let mut iterations = 0;
        while iterations < self.iterations {
            iterations += 1;
            let rhs = -DVector::from_column_slice(&at.gradient);
            let dq = at.matrix.clone().cholesky().ok_or(SimError::Solver("the reduced step's matrix is not positive definite".into()))?.solve(&rhs);
            let slope = -rhs.dot(&dq);
            let mut alpha = 1.0;
            let taken = loop {
                let trial: Vec<f64> = q.iter().zip(dq.iter()).map(|(q, d)| q + alpha * d).collect();
                if let Some(t) = objective(&trial).filter(|t| t.energy <= at.energy + 1e-4 * alpha * slope) {
                    break Some((trial, t));
                }
                alpha *= 0.5;
                if alpha < 1.0 / 256.0 {
                    break None;
                }
            };
            // No decrease along the direction: q is as near the minimum as this matrix finds.
            let Some((trial, t)) = taken else { break };
            let moved = trial.iter().zip(&start).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
            (q, at) = (trial, t);
            if alpha * dq.norm() <= self.tolerance * moved.max(1e-300) {
                break;
            }
        }
        let (done, steps) = self.iterations_taken.get();
        self.iterations_taken.set((done + iterations, steps + 1));
        let v: Vec<f64> = q.iter().zip(&start).map(|(a, b)| (a - b) / h).collect();
        state.last = Some((std::mem::replace(&mut state.v, v.clone()), v));
        state.q = q;
        Ok(())
    }

    /// The velocity jump of an impulse (one vector per mesh vertex): Φᵀ I.
    pub fn impulse(modes: &[Vec<f64>], impulse: &[DVec3]) -> Vec<f64> {
        modes.iter().map(|phi| impulse.iter().enumerate().map(|(v, i)| phi[3 * v] * i.x + phi[3 * v + 1] * i.y + phi[3 * v + 2] * i.z).sum()).collect()
    }

    /// The mesh positions of a state.
    pub fn positions(rest: &[DVec3], modes: &[Vec<f64>], q: &[f64]) -> Vec<DVec3> {
        positions(rest, modes, q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::fem::{Region, SimConfig};
    use crate::sim::generate::beam;
    use crate::sim::material::Model;
    use crate::sim::test_uniform;

    /// A soft cantilever under gravity, E = 10⁵ Pa, clamped at x = 0.
    fn cantilever() -> FemSimulator {
        let mut config = SimConfig::new(Material::new(Model::StableNeoHookean, 1e5, 0.4).unwrap(), 1000.0, 1.0 / 60.0);
        config.stiffness_damping_s = 0.002;
        config.mass_damping_per_s = 0.5;
        config.fixed = vec![Region::Box { min: DVec3::splat(-1.0), max: DVec3::new(1e-9, 1.0, 1.0) }];
        FemSimulator::new(beam(0.5, 0.1, 0.1, 2), config).unwrap()
    }

    /// The rest state under gravity and the lowest `count` linear modes about it, made
    /// mass-orthonormal together (Gram–Schmidt in the mass inner product): the rest state is
    /// x = X + Φ q₀ exactly.
    fn basis(sim: &FemSimulator, count: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rest = sim.clone();
        rest.solve_static().unwrap();
        let sag: Vec<f64> = rest.positions().iter().zip(rest.rest_positions()).flat_map(|(x, r)| (x - r).to_array()).collect();
        let (_, modes) = rest.linear_modes(count, 40).unwrap();
        let mass = sim.masses();
        let dot = |a: &[f64], b: &[f64]| (0..a.len()).map(|i| a[i] * b[i] * mass[i / 3]).sum::<f64>();
        let mut columns: Vec<Vec<f64>> = Vec::new();
        for mut c in std::iter::once(sag.clone()).chain(modes) {
            for b in &columns {
                let d = dot(&c, b);
                c.iter_mut().zip(b).for_each(|(c, b)| *c -= d * b);
            }
            let norm = dot(&c, &c).sqrt();
            c.iter_mut().for_each(|c| *c /= norm);
            columns.push(c);
        }
        let q0 = columns.iter().map(|c| dot(c, &sag)).collect();
        (columns, q0)
    }

    fn every_element(sim: &FemSimulator) -> Cubature {
        Cubature { elements: (0..sim.elements().len()).collect(), weights: vec![1.0; sim.elements().len()], relative_error: 0.0 }
    }

    /// The reduced states of `steps` steps after a kick of `kick` m/s across the beam's
    /// free end.
    fn kicked(model: &CubatureModel, modes: &[Vec<f64>], sim: &FemSimulator, kick: DVec3, steps: usize) -> Vec<Vec<f64>> {
        let impulse: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| kick * (m * p.x / 0.5)).collect();
        let mut state = model.rest(0);
        state.v.iter_mut().zip(CubatureModel::impulse(modes, &impulse)).for_each(|(v, j)| *v += j);
        (0..steps)
            .map(|_| {
                model.step(&mut state).unwrap();
                state.q.clone()
            })
            .collect()
    }

    fn relative_rms(a: &[Vec<f64>], b: &[Vec<f64>], about: &[f64]) -> f64 {
        let (mut e, mut d) = (0.0, 0.0);
        for (a, b) in a.iter().zip(b) {
            e += a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
            d += b.iter().zip(about).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
        }
        (e / d).sqrt()
    }

    #[test]
    fn nnls_finds_the_nonnegative_weights_that_made_the_target() {
        let mut uniform = test_uniform(7);
        let a = DMatrix::from_fn(30, 6, |_, _| uniform());
        let w = DVector::from_column_slice(&[0.5, 0.0, 2.0, 0.0, 1.25, 0.1]);
        let x = nnls(&(a.transpose() * &a), &(a.transpose() * (&a * &w)));
        assert!((x - w).amax() < 1e-9);
        // A target no nonnegative sum reaches: the weight that would be negative is zero.
        let x = nnls(&(a.transpose() * &a), &(a.transpose() * -(a.column(2) * 1.0)));
        assert!(x.iter().all(|&x| x >= 0.0));
    }

    /// With every element at weight 1 the model is the FEM restricted to the basis: the
    /// same incremental potential, stepped until it moves q by 10⁻⁸ of a step. What is
    /// left is the FEM's: its stiffness damping takes the Hessian of the last step's final
    /// iteration, up to 10⁻³ of a step's motion from where the step ends.
    #[test]
    fn with_every_element_the_model_steps_as_the_fem_restricted_to_the_basis() {
        let sim = cantilever();
        let (modes, q0) = basis(&sim, 6);
        let mut model = CubatureModel::new(&sim, &modes, &every_element(&sim), std::slice::from_ref(&q0), &[], 1.5);
        model.tolerance = 1e-8;
        model.iterations = 200;
        let kick = DVec3::new(0.0, 0.0, 1.5);
        let ours = kicked(&model, &modes, &sim, kick, 40);
        let mut fem = sim.clone();
        fem.solve_static().unwrap();
        let subspace = fem.subspace(&modes);
        fem.restrict_state(&subspace);
        let impulse: Vec<DVec3> = sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| kick * (m * p.x / 0.5)).collect();
        fem.apply_impulse(&impulse).unwrap();
        fem.restrict_state(&subspace);
        let theirs: Vec<Vec<f64>> = (0..40)
            .map(|_| {
                fem.step_reduced(&subspace).unwrap();
                let u: Vec<DVec3> = fem.positions().iter().zip(fem.rest_positions()).map(|(x, r)| x - r).collect();
                subspace.project(&u)
            })
            .collect();
        let off = relative_rms(&ours, &theirs, &q0);
        assert!(off < 1e-4, "{off:e} of the motion apart");
    }

    /// At its force's rest state the model holds still: the reduced external force is what
    /// its own tets push back with there, so a cubature that misses the forces moves the
    /// equilibrium nowhere.
    #[test]
    fn a_trained_model_keeps_the_rest_state_and_follows_a_kick_it_was_not_trained_on() {
        let sim = cantilever();
        let (modes, q0) = basis(&sim, 6);
        let full = CubatureModel::new(&sim, &modes, &every_element(&sim), std::slice::from_ref(&q0), &[], 1.5);
        let poses: Vec<Vec<f64>> = kicked(&full, &modes, &sim, DVec3::new(0.0, 1.0, 2.0), 60).into_iter().step_by(2).collect();
        let cubature = train(&sim, &modes, &poses, 4 * modes.len(), 1e-3);
        assert!(cubature.elements.len() < sim.elements().len() / 4, "{} of {} tets", cubature.elements.len(), sim.elements().len());
        let model = CubatureModel::new(&sim, &modes, &cubature, std::slice::from_ref(&q0), &poses, 1.5);
        let mut still = model.rest(0);
        for _ in 0..30 {
            model.step(&mut still).unwrap();
        }
        let drift = still.q.iter().zip(&q0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(drift <= 1e-9 * q0.iter().map(|q| q.abs()).fold(0.0, f64::max), "drifted {drift:e}");
        // A kick of another direction and strength than the training's (23 tets of 240: 3.1%
        // of the motion off).
        let kick = DVec3::new(0.0, -1.5, 0.5);
        let off = relative_rms(&kicked(&model, &modes, &sim, kick, 60), &kicked(&full, &modes, &sim, kick, 60), &q0);
        assert!(off < 0.05, "{} tets: {:.2}% of the motion off every element's", cubature.elements.len(), 100.0 * off);
    }
}
