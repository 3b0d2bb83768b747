//! Linear tetrahedral elements: rest shape, lumped mass, and the per-element energy,
//! forces and PSD Hessian, evaluated in parallel and gathered in element order (so the
//! result does not depend on how rayon split the work).

use glam::DVec3;
use nalgebra::{Matrix3, SMatrix, Vector3};
use rayon::prelude::*;

use super::material::Material;
use super::mesh::{edge_matrix, TetMesh};

pub type Matrix12 = SMatrix<f64, 12, 12>;
pub type Vector12 = SMatrix<f64, 12, 1>;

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
    pub gradient: Vector12,
    pub hessian: Matrix12,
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

    /// ∂F/∂x_k (per vertex k, as weights on the columns of F): F_ij depends on x_k,i with
    /// weight c[k][j].
    fn shape_weights(&self) -> [[f64; 3]; 4] {
        let b = &self.rest_inverse;
        let mut c = [[0.0; 3]; 4];
        for j in 0..3 {
            for k in 1..4 {
                c[k][j] = b[(k - 1, j)];
            }
            c[0][j] = -(c[1][j] + c[2][j] + c[3][j]);
        }
        c
    }

    pub fn energy(&self, material: &Material, x: &[DVec3]) -> f64 {
        self.rest_volume_m3 * material.energy(&self.deformation_gradient(x))
    }

    pub fn terms(&self, material: &Material, x: &[DVec3], with_hessian: bool) -> ElementTerms {
        let f = self.deformation_gradient(x);
        let v = self.rest_volume_m3;
        let p = material.stress(&f);
        let c = self.shape_weights();
        let mut gradient = Vector12::zeros();
        for k in 0..4 {
            let g = p * Vector3::new(c[k][0], c[k][1], c[k][2]) * v;
            gradient.fixed_rows_mut::<3>(3 * k).copy_from(&g);
        }
        let mut hessian = Matrix12::zeros();
        if with_hessian {
            let h9 = material.hessian(&f);
            // H_(k,i),(l,m) = V Σ_j Σ_n c[k][j] c[l][n] H9[3j+i][3n+m]
            for k in 0..4 {
                for l in 0..4 {
                    let mut block = Matrix3::zeros();
                    for j in 0..3 {
                        for n in 0..3 {
                            let w = c[k][j] * c[l][n];
                            if w != 0.0 {
                                block += h9.fixed_view::<3, 3>(3 * j, 3 * n) * w;
                            }
                        }
                    }
                    hessian.fixed_view_mut::<3, 3>(3 * k, 3 * l).copy_from(&(block * v));
                }
            }
        }
        ElementTerms { energy_j: v * material.energy(&f), gradient, hessian }
    }

    /// First Piola stress (for the patch test and reports).
    pub fn stress(&self, material: &Material, x: &[DVec3]) -> Matrix3<f64> {
        material.stress(&self.deformation_gradient(x))
    }
}

/// Terms of every element, in element order.
pub fn all_terms(elements: &[Element], material: &Material, x: &[DVec3], with_hessian: bool) -> Vec<ElementTerms> {
    elements.par_iter().map(|e| e.terms(material, x, with_hessian)).collect()
}

/// Total elastic energy, summed in element order (deterministic).
pub fn elastic_energy(elements: &[Element], material: &Material, x: &[DVec3]) -> f64 {
    let energies: Vec<f64> = elements.par_iter().map(|e| e.energy(material, x)).collect();
    energies.iter().sum()
}
