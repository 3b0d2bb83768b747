//! A reduced space for the FEM: positions x = X + Φ q with the bake's mass-orthonormal
//! PCA basis Φ. Newton then solves the r × r projected system (Φᵀ H Φ) Δq = −Φᵀ g, so the
//! simulator becomes the "reduced nonlinear simulation" baseline of `quaver eval`: the
//! same physics as the full model restricted to the portrait's basis. Forces and
//! stiffness are still evaluated on every element (no cubature), so its cost per step is
//! the full assembly plus r sparse products, without the sparse factorisation.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use super::sparse::Pattern;

pub struct Subspace {
    /// Φ's columns over the free DOFs (fixed vertices do not move in any mode).
    columns: Vec<Vec<f64>>,
    /// The same columns over all vertices (3 per vertex).
    full: Vec<Vec<f64>>,
    /// Lumped mass per vertex.
    mass: Vec<f64>,
}

impl Subspace {
    /// `modes` are 3V columns with Φᵀ M Φ = I; `dof_of` maps a vertex to its first free DOF.
    pub(super) fn new(modes: &[Vec<f64>], dof_of: &[Option<usize>], dofs: usize, mass: &[f64]) -> Self {
        let columns = modes
            .iter()
            .map(|m| {
                let mut c = vec![0.0; dofs];
                for (v, d) in dof_of.iter().enumerate() {
                    if let Some(d) = d {
                        c[*d..*d + 3].copy_from_slice(&m[3 * v..3 * v + 3]);
                    }
                }
                c
            })
            .collect();
        Self { columns, full: modes.to_vec(), mass: mass.to_vec() }
    }

    pub fn rank(&self) -> usize {
        self.columns.len()
    }

    /// q = Φᵀ M u for a per-vertex field u.
    pub fn project(&self, u: &[DVec3]) -> Vec<f64> {
        self.full
            .iter()
            .map(|phi| u.iter().enumerate().map(|(v, u)| self.mass[v] * (phi[3 * v] * u.x + phi[3 * v + 1] * u.y + phi[3 * v + 2] * u.z)).sum())
            .collect()
    }

    /// u = Φ q per vertex.
    pub fn expand(&self, q: &[f64]) -> Vec<DVec3> {
        (0..self.mass.len())
            .map(|v| self.full.iter().zip(q).fold(DVec3::ZERO, |u, (phi, &q)| u + DVec3::new(phi[3 * v], phi[3 * v + 1], phi[3 * v + 2]) * q))
            .collect()
    }

    /// The field's closest member of the subspace in the mass norm: Φ Φᵀ M u.
    pub fn restrict(&self, u: &[DVec3]) -> Vec<DVec3> {
        self.expand(&self.project(u))
    }

    /// Φᵀ A Φ for a symmetric matrix A on the pattern (lower-triangle `values`), r × r,
    /// row-major, symmetrised.
    pub(super) fn reduced_matrix(&self, pattern: &Pattern, values: &[f64]) -> Vec<f64> {
        let r = self.rank();
        let a_phi: Vec<Vec<f64>> = self.columns.iter().map(|c| pattern.symmetric_times(values, c)).collect();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        (0..r * r).map(|at| (at / r, at % r)).map(|(i, j)| 0.5 * (dot(&self.columns[i], &a_phi[j]) + dot(&self.columns[j], &a_phi[i]))).collect()
    }

    /// The Newton direction within the subspace, over the free DOFs: Φ Δq with
    /// (Φᵀ H Φ + shift) Δq = −Φᵀ g; the shift grows only if the r × r Cholesky fails.
    pub(super) fn newton_direction(&self, pattern: &Pattern, values: &[f64], gradient: &[f64]) -> Option<Vec<f64>> {
        let r = self.rank();
        let reduced = DMatrix::from_row_slice(r, r, &self.reduced_matrix(pattern, values));
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let rhs = DVector::from_fn(r, |i, _| -dot(&self.columns[i], gradient));
        let scale = reduced.diagonal().iter().fold(0.0f64, |a, d| a.max(d.abs())).max(1e-300);
        let dq = (0..6).find_map(|attempt| {
            let shift = if attempt == 0 { 0.0 } else { scale * 1e-10 * 100f64.powi(attempt - 1) };
            let shifted = &reduced + DMatrix::identity(r, r) * shift;
            shifted.cholesky().map(|c| c.solve(&rhs)).filter(|dq| dq.iter().all(|x| x.is_finite()))
        })?;
        let mut d = vec![0.0; pattern.dofs];
        for (c, &q) in self.columns.iter().zip(dq.iter()) {
            d.iter_mut().zip(c).for_each(|(d, c)| *d += c * q);
        }
        Some(d)
    }
}
