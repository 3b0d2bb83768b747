//! Linear tetrahedral elements: rest shape, lumped mass, and the per-element energy,
//! forces and PSD Hessian, evaluated in parallel and gathered in element order (so the
//! result does not depend on how rayon split the work).

use glam::DVec3;
use nalgebra::Matrix3;
use std::sync::{Mutex, PoisonError};

use rayon::prelude::*;

use super::material::Material;
use super::mesh::{edge_matrix, TetMesh};

/// Entries in the lower triangle of a symmetric 12×12 matrix.
pub const PACKED_12: usize = 78;

/// Where entry (i, j) of a symmetric 12×12 matrix lies in its packed lower triangle (row
/// by row); either order of i and j.
pub const fn packed(i: usize, j: usize) -> usize {
    let (row, col) = if i >= j { (i, j) } else { (j, i) };
    row * (row + 1) / 2 + col
}

/// Rest-shape data of one tet.
#[derive(Clone, Copy, Debug)]
pub struct Element {
    pub vertices: [usize; 4],
    /// Inverse rest edge matrix D_m⁻¹.
    pub rest_inverse: Matrix3<f64>,
    pub rest_volume_m3: f64,
}

/// Elastic part of one element at the current positions.
pub struct ElementTerms {
    pub energy_j: f64,
    /// ∂E/∂x, vertex by vertex (x, y, z).
    pub gradient: [f64; 12],
    /// The PSD-projected ∂²E/∂x², its lower triangle packed as [`packed`] says; zero when
    /// not asked for.
    pub hessian: [f64; PACKED_12],
}

impl ElementTerms {
    const ZERO: Self = Self { energy_j: 0.0, gradient: [0.0; 12], hessian: [0.0; PACKED_12] };
}

pub fn elements(mesh: &TetMesh) -> Vec<Element> {
    mesh.tets
        .iter()
        .map(|t| {
            let dm = edge_matrix(&mesh.positions, t);
            Element { vertices: *t, rest_inverse: dm.try_inverse().unwrap_or_else(Matrix3::zeros), rest_volume_m3: dm.determinant() / 6.0 }
        })
        .collect()
}

/// Lumped mass per vertex (kg): a quarter of each adjacent tet's mass.
pub fn lumped_mass(mesh: &TetMesh, elements: &[Element], density_kg_m3: f64) -> Vec<f64> {
    let mut m = vec![0.0; mesh.positions.len()];
    for e in elements {
        for &v in &e.vertices {
            m[v] += 0.25 * density_kg_m3 * e.rest_volume_m3;
        }
    }
    m
}

impl Element {
    pub fn deformation_gradient(&self, x: &[DVec3]) -> Matrix3<f64> {
        edge_matrix(x, &self.vertices) * self.rest_inverse
    }

    pub fn energy(&self, material: &Material, x: &[DVec3]) -> f64 {
        self.rest_volume_m3 * material.energy(&self.deformation_gradient(x))
    }

    /// The element's energy, gradient and (when asked for) projected Hessian at x.
    pub fn terms(&self, material: &Material, x: &[DVec3], with_hessian: bool) -> ElementTerms {
        let mut terms = ElementTerms::ZERO;
        self.terms_into(material, x, with_hessian, &mut terms);
        terms
    }

    /// [`Element::terms`], written in place. With F = D_s B (B = D_m⁻¹), ∂F_ij/∂x_k,i =
    /// B[k−1][j] for k = 1, 2, 3 and vertex 0 the negated sum of the three: the gradient is
    /// V P Bᵀ per vertex, and the Hessian V (B ⊗ I)ᵀ H₉ (B ⊗ I) on vertices 1–3, with
    /// vertex 0's rows and columns the negated sums of theirs.
    pub fn terms_into(&self, material: &Material, x: &[DVec3], with_hessian: bool, out: &mut ElementTerms) {
        let f = self.deformation_gradient(x);
        let v = self.rest_volume_m3;
        let b = &self.rest_inverse;
        let density = material.density(&f, with_hessian);
        let gradient = &mut out.gradient;
        let pb = density.stress * b.transpose() * v; // column k−1: vertex k's force
        for k in 1..4 {
            for i in 0..3 {
                gradient[3 * k + i] = pb[(i, k - 1)];
            }
        }
        for i in 0..3 {
            gradient[i] = -(gradient[3 + i] + gradient[6 + i] + gradient[9 + i]);
        }
        out.energy_j = v * density.energy;
        let hessian = &mut out.hessian;
        let Some(h9) = density.hessian else {
            hessian.fill(0.0);
            return;
        };
        // T = H₉ (B ⊗ I): column (l, m) of vertices 1–3 is Σ_n B[l][n] H₉[:, 3n + m].
        let mut t = [[0.0; 9]; 9]; // t[column][row]
        for l in 0..3 {
            for m in 0..3 {
                for r in 0..9 {
                    t[3 * l + m][r] = b[(l, 0)] * h9[(r, m)] + b[(l, 1)] * h9[(r, 3 + m)] + b[(l, 2)] * h9[(r, 6 + m)];
                }
            }
        }
        // G = V (B ⊗ I)ᵀ T, vertices 1–3, lower triangle.
        let mut full = [[0.0; 12]; 12];
        for k in 0..3 {
            for i in 0..3 {
                let row = 3 * k + i;
                for col in 0..=row {
                    let c = &t[col];
                    full[3 + row][3 + col] = v * (b[(k, 0)] * c[i] + b[(k, 1)] * c[3 + i] + b[(k, 2)] * c[6 + i]);
                    full[3 + col][3 + row] = full[3 + row][3 + col];
                }
            }
        }
        // Vertex 0: its row of blocks is minus the sum of the other three rows.
        for col in 3..12 {
            for i in 0..3 {
                full[i][col] = -(full[3 + i][col] + full[6 + i][col] + full[9 + i][col]);
                full[col][i] = full[i][col];
            }
        }
        for i in 0..3 {
            for j in 0..=i {
                full[i][j] = -(full[i][3 + j] + full[i][6 + j] + full[i][9 + j]);
            }
        }
        for (row, full_row) in full.iter().enumerate() {
            for (col, &value) in full_row[..=row].iter().enumerate() {
                hessian[packed(row, col)] = value;
            }
        }
    }

    /// First Piola stress (for the patch test and reports).
    pub fn stress(&self, material: &Material, x: &[DVec3]) -> Matrix3<f64> {
        material.stress(&self.deformation_gradient(x))
    }
}

/// Memory for the terms of every element, kept from one Newton iteration to the next (a
/// fresh 1.4 MB vector per iteration at 2k tets held one of two threads back). A clone
/// starts empty.
#[derive(Default)]
pub struct TermsBuffer(Mutex<Vec<ElementTerms>>);

impl Clone for TermsBuffer {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl TermsBuffer {
    /// `use_terms` of the terms of every element at x, in element order.
    pub fn with<R>(&self, elements: &[Element], material: &Material, x: &[DVec3], with_hessian: bool, use_terms: impl FnOnce(&[ElementTerms]) -> R) -> R {
        let mut terms = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        terms.resize_with(elements.len(), || ElementTerms::ZERO);
        terms.par_iter_mut().zip(elements).with_min_len(64).for_each(|(t, e)| e.terms_into(material, x, with_hessian, t));
        use_terms(&terms)
    }
}

/// Total elastic energy, summed in element order (deterministic).
pub fn elastic_energy(elements: &[Element], material: &Material, x: &[DVec3]) -> f64 {
    let energies: Vec<f64> = elements.par_iter().with_min_len(256).map(|e| e.energy(material, x)).collect();
    energies.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::material::Model;

    /// One tet with its vertices not in any special order or shape.
    fn tet() -> (Element, Vec<DVec3>) {
        let rest = [DVec3::new(0.1, 0.0, 0.05), DVec3::new(1.0, 0.2, 0.0), DVec3::new(0.3, 0.9, 0.1), DVec3::new(0.2, 0.3, 1.1)];
        let mesh = TetMesh { positions: rest.to_vec(), tets: vec![[2, 0, 1, 3]] };
        let element = elements(&mesh)[0];
        assert!(element.rest_volume_m3 > 0.0, "the test tet is inverted at rest");
        (element, rest.to_vec())
    }

    /// The gradient is ∂E/∂x, and near rest (where the energy is convex and nothing is
    /// clamped) the packed Hessian is ∂²E/∂x² in every entry, vertex 0's included: central
    /// differences on both models.
    #[test]
    fn gradient_and_hessian_are_the_energy_derivatives() {
        let (element, rest) = tet();
        for model in [Model::StableNeoHookean, Model::Corotational] {
            let material = Material::new(model, 1e5, 0.3).unwrap();
            let x: Vec<DVec3> = rest.iter().enumerate().map(|(i, p)| *p + DVec3::new(0.01 * i as f64, -0.02, 0.015 * (i % 2) as f64)).collect();
            let terms = element.terms(&material, &x, true);
            let h = 1e-6;
            let moved = |dof: usize, by: f64| {
                let mut y = x.clone();
                y[element.vertices[dof / 3]][dof % 3] += by;
                y
            };
            let scale = terms.hessian.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for dof in 0..12 {
                let numeric = (element.energy(&material, &moved(dof, h)) - element.energy(&material, &moved(dof, -h))) / (2.0 * h);
                assert!((numeric - terms.gradient[dof]).abs() <= 1e-6 * scale, "{model:?} gradient {dof}: {numeric} vs {}", terms.gradient[dof]);
                let (plus, minus) = (element.terms(&material, &moved(dof, h), false), element.terms(&material, &moved(dof, -h), false));
                for row in 0..12 {
                    let numeric = (plus.gradient[row] - minus.gradient[row]) / (2.0 * h);
                    let packed_value = terms.hessian[packed(row, dof)];
                    assert!((numeric - packed_value).abs() <= 1e-5 * scale, "{model:?} Hessian ({row}, {dof}): {numeric} vs {packed_value}");
                }
            }
        }
    }
}
