//! Hyperelastic energy densities Ψ(F) with their first Piola stress P = ∂Ψ/∂F and a
//! positive semi-definite approximation of ∂²Ψ/∂F² (9×9, column-major vec(F)).

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector3};

pub type Matrix9 = SMatrix<f64, 9, 9>;

/// Constitutive model of the body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    /// Stable Neo-Hookean (Smith, de Goes, Kim 2018): rest-stable, defined for inverted
    /// elements, matches linear elasticity with the given Lamé parameters at small strain.
    StableNeoHookean,
    /// Corotational linear elasticity: μ‖F − R‖² + λ/2 tr(RᵀF − I)² with R from the
    /// inversion-aware polar decomposition; exact Hessian through the SVD's twist modes
    /// (Smith et al. 2019), negative eigenvalues clamped.
    Corotational,
}

/// How the Hessian is made positive semi-definite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// In closed form from the SVD of F (the default).
    Analytic,
    /// By a numerical 9×9 eigen-decomposition: the method before, to measure against.
    Numerical,
}

/// Material: model and Lamé parameters (Pa), from Young's modulus and Poisson's ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub model: Model,
    pub mu_pa: f64,
    pub lambda_pa: f64,
    pub projection: Projection,
}

impl Material {
    /// `youngs_modulus_pa` > 0 and 0 ≤ `poisson_ratio` < 0.5.
    pub fn new(model: Model, youngs_modulus_pa: f64, poisson_ratio: f64) -> Result<Self, String> {
        if !(youngs_modulus_pa > 0.0 && youngs_modulus_pa.is_finite()) {
            return Err(format!("Young's modulus must be positive and finite, got {youngs_modulus_pa} Pa"));
        }
        if !(0.0..0.5).contains(&poisson_ratio) {
            return Err(format!("Poisson's ratio must be in [0, 0.5), got {poisson_ratio}"));
        }
        let e = youngs_modulus_pa;
        let nu = poisson_ratio;
        Ok(Self { model, mu_pa: e / (2.0 * (1.0 + nu)), lambda_pa: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), projection: Projection::Analytic })
    }

    /// Energy density Ψ(F) in J/m³.
    pub fn energy(&self, f: &Matrix3<f64>) -> f64 {
        match self.model {
            Model::StableNeoHookean => {
                let (mu, lam) = (self.mu_pa, self.lambda_pa + self.mu_pa);
                let j = f.determinant();
                0.5 * mu * (f.norm_squared() - 3.0) - mu * (j - 1.0) + 0.5 * lam * (j - 1.0) * (j - 1.0)
            }
            Model::Corotational => {
                let r = rotation(f);
                let s = r.transpose() * f;
                self.mu_pa * (f - r).norm_squared() + 0.5 * self.lambda_pa * (s.trace() - 3.0).powi(2)
            }
        }
    }

    /// First Piola–Kirchhoff stress P(F) in Pa.
    pub fn stress(&self, f: &Matrix3<f64>) -> Matrix3<f64> {
        match self.model {
            Model::StableNeoHookean => {
                let (mu, lam) = (self.mu_pa, self.lambda_pa + self.mu_pa);
                let j = f.determinant();
                f * mu + cofactor(f) * (lam * (j - 1.0) - mu)
            }
            Model::Corotational => {
                let r = rotation(f);
                let s = r.transpose() * f;
                (f - r) * (2.0 * self.mu_pa) + r * (self.lambda_pa * (s.trace() - 3.0))
            }
        }
    }

    /// PSD-projected ∂²Ψ/∂F², acting on column-major vec(F), in closed form: from the
    /// SVD of F, the nine eigenpairs of Smith, de Goes and Kim, "Analytic Eigensystems for
    /// Isotropic Distortion Energies" (TOG 2019), each negative eigenvalue clamped.
    pub fn hessian(&self, f: &Matrix3<f64>) -> Matrix9 {
        match self.model {
            Model::StableNeoHookean if self.projection == Projection::Numerical => self.hessian_numerical(f),
            Model::StableNeoHookean => stable_neo_hookean_hessian(f, self.mu_pa, self.lambda_pa + self.mu_pa),
            Model::Corotational => corotational_hessian(f, self.mu_pa, self.lambda_pa),
        }
    }

    /// The same projection by a numerical 9×9 eigen-decomposition: what `hessian` was
    /// before the closed form, kept to measure against (`benches/sim_step.rs`) and to
    /// test the closed form.
    pub fn hessian_numerical(&self, f: &Matrix3<f64>) -> Matrix9 {
        match self.model {
            Model::StableNeoHookean => project_psd(stable_neo_hookean_exact(f, self.mu_pa, self.lambda_pa + self.mu_pa)),
            Model::Corotational => corotational_hessian(f, self.mu_pa, self.lambda_pa),
        }
    }
}

/// ∂²Ψ/∂F² of stable Neo-Hookean Ψ = μ/2 (‖F‖² − 3) − μ (J − 1) + λ/2 (J − 1)², unprojected:
/// μ I + λ g gᵀ + (λ (J − 1) − μ) ∂²J/∂F², g = vec(cof F).
fn stable_neo_hookean_exact(f: &Matrix3<f64>, mu: f64, lam: f64) -> Matrix9 {
    let j = f.determinant();
    let g = vec9(&cofactor(f));
    Matrix9::identity() * mu + g * g.transpose() * lam + determinant_hessian(f) * (lam * (j - 1.0) - mu)
}

/// The exact Hessian with its negative eigenvalues removed: H − Σ_{λₖ<0} λₖ eₖ eₖᵀ over
/// the closed-form eigenpairs at F = U Σ Vᵀ (U, V rotations, σ₃ negative when inverted):
/// per pair of axes (a, b) with c the third, the twist vec(U (eₐe_bᵀ − e_beₐᵀ) Vᵀ)/√2 with
/// eigenvalue μ + s σ_c and the flip vec(U (eₐe_bᵀ + e_beₐᵀ) Vᵀ)/√2 with μ − s σ_c, where
/// s = λ (J − 1) − μ; and three scalings vec(U diag(w) Vᵀ) from the eigenvectors w of
/// μ I + λ ĝ ĝᵀ + s [[0, σ₃, σ₂], [σ₃, 0, σ₁], [σ₂, σ₁, 0]], ĝ = (σ₂σ₃, σ₁σ₃, σ₁σ₂).
fn stable_neo_hookean_hessian(f: &Matrix3<f64>, mu: f64, lam: f64) -> Matrix9 {
    let h = stable_neo_hookean_exact(f, mu, lam);
    let Some((u, sigma, v)) = rotation_svd(f) else {
        // Only a non-finite F gets here; μ I is positive and keeps Newton defined.
        return Matrix9::identity() * mu;
    };
    let s = lam * (sigma.product() - 1.0) - mu;
    let mut negative: [(f64, SMatrix<f64, 9, 1>); 9] = [(0.0, SMatrix::zeros()); 9];
    let mut count = 0;
    let mut add = |eigenvalue: f64, m: Matrix3<f64>| {
        if eigenvalue < 0.0 {
            negative[count] = (eigenvalue, vec9(&(u * m * v.transpose())));
            count += 1;
        }
    };
    for (a, b, c) in [(1, 2, 0), (0, 2, 1), (0, 1, 2)] {
        let mut twist = Matrix3::zeros();
        twist[(a, b)] = std::f64::consts::FRAC_1_SQRT_2;
        twist[(b, a)] = -std::f64::consts::FRAC_1_SQRT_2;
        let mut flip = twist;
        flip[(b, a)] = std::f64::consts::FRAC_1_SQRT_2;
        add(mu + s * sigma[c], twist);
        add(mu - s * sigma[c], flip);
    }
    let g = Vector3::new(sigma[1] * sigma[2], sigma[0] * sigma[2], sigma[0] * sigma[1]);
    let coupling = Matrix3::new(0.0, sigma[2], sigma[1], sigma[2], 0.0, sigma[0], sigma[1], sigma[0], 0.0);
    let scaling = Matrix3::identity() * mu + g * g.transpose() * lam + coupling * s;
    // Positive definite (Sylvester: leading minors > 0), as it is near rest: nothing to
    // clamp, no eigenvectors needed.
    let minors = [scaling[(0, 0)], scaling.fixed_view::<2, 2>(0, 0).determinant(), scaling.determinant()];
    if minors.iter().any(|&m| !(m > 0.0)) {
        let eig = nalgebra::SymmetricEigen::new(scaling);
        for k in 0..3 {
            add(eig.eigenvalues[k], Matrix3::from_diagonal(&eig.eigenvectors.column(k).into_owned()));
        }
    }
    let mut h = (h + h.transpose()) * 0.5;
    for (eigenvalue, e) in &negative[..count] {
        h -= e * e.transpose() * *eigenvalue;
    }
    h
}

/// H = 2μI + λ r rᵀ + (λ(tr S − 3) − 2μ) ∂R/∂F, with ∂R/∂F = Σ 2/(σᵢ+σⱼ) tᵢⱼtᵢⱼᵀ over the
/// three twist modes tᵢⱼ = vec(U (eᵢeⱼᵀ − eⱼeᵢᵀ) Vᵀ)/√2 (orthogonal to r = vec R). Each twist
/// eigenvalue is clamped at zero; the others (2μ, and 2μ + 3λ along r) are positive.
fn corotational_hessian(f: &Matrix3<f64>, mu: f64, lambda: f64) -> Matrix9 {
    let Some((u, sigma, v)) = rotation_svd(f) else {
        return Matrix9::identity() * (2.0 * mu);
    };
    let r = u * v.transpose();
    let rv = vec9(&r);
    let trace_s = sigma.sum();
    let mut h = Matrix9::identity() * (2.0 * mu) + rv * rv.transpose() * lambda;
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let mut twist = Matrix3::zeros();
        twist[(i, j)] = std::f64::consts::FRAC_1_SQRT_2;
        twist[(j, i)] = -std::f64::consts::FRAC_1_SQRT_2;
        let t = vec9(&(u * twist * v.transpose()));
        let s = sigma[i] + sigma[j];
        let eigenvalue = if s.abs() < 1e-12 { 0.0 } else { 2.0 * mu + (lambda * (trace_s - 3.0) - 2.0 * mu) * 2.0 / s };
        h += t * t.transpose() * (eigenvalue.max(0.0) - 2.0 * mu);
    }
    h
}

/// Column-major vec of a 3×3 matrix.
pub fn vec9(m: &Matrix3<f64>) -> SMatrix<f64, 9, 1> {
    SMatrix::<f64, 9, 1>::from_column_slice(m.as_slice())
}

/// ∂J/∂F: the cofactor matrix, columns f1×f2, f2×f0, f0×f1.
fn cofactor(f: &Matrix3<f64>) -> Matrix3<f64> {
    let (f0, f1, f2) = (f.column(0).into_owned(), f.column(1).into_owned(), f.column(2).into_owned());
    Matrix3::from_columns(&[f1.cross(&f2), f2.cross(&f0), f0.cross(&f1)])
}

fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// ∂²J/∂F² in column blocks: block (i, j) = ∂²J/∂f_i∂f_j.
fn determinant_hessian(f: &Matrix3<f64>) -> Matrix9 {
    let col = |i: usize| f.column(i).into_owned();
    let mut h = Matrix9::zeros();
    let mut put = |i: usize, j: usize, m: Matrix3<f64>| h.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(&m);
    put(0, 1, -hat(&col(2)));
    put(0, 2, hat(&col(1)));
    put(1, 0, hat(&col(2)));
    put(1, 2, -hat(&col(0)));
    put(2, 0, -hat(&col(1)));
    put(2, 1, hat(&col(0)));
    h
}

/// Clamps negative eigenvalues of a symmetric matrix to zero.
fn project_psd(h: Matrix9) -> Matrix9 {
    let h = (h + h.transpose()) * 0.5;
    let eig = SymmetricEigen::new(h);
    if eig.eigenvalues.iter().all(|&l| l >= 0.0) {
        return h;
    }
    let clamped = eig.eigenvalues.map(|l| l.max(0.0));
    eig.eigenvectors * SMatrix::<f64, 9, 9>::from_diagonal(&clamped) * eig.eigenvectors.transpose()
}

/// Rotation-variant SVD F = U Σ Vᵀ with U, V proper rotations: for an inverted element
/// the smallest singular value turns negative instead (Irving et al. 2004).
fn rotation_svd(f: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>, Matrix3<f64>)> {
    let svd = f.svd(true, true);
    let (mut u, v_t) = (svd.u?, svd.v_t?);
    let mut v = v_t.transpose();
    let mut sigma = svd.singular_values;
    let smallest = (0..3).min_by(|&a, &b| sigma[a].total_cmp(&sigma[b])).unwrap_or(2);
    if u.determinant() < 0.0 {
        let c = -u.column(smallest);
        u.set_column(smallest, &c);
        sigma[smallest] = -sigma[smallest];
    }
    if v.determinant() < 0.0 {
        let c = -v.column(smallest);
        v.set_column(smallest, &c);
        sigma[smallest] = -sigma[smallest];
    }
    Some((u, sigma, v))
}

/// Rotation of the polar decomposition F = R S, reflections removed.
pub fn rotation(f: &Matrix3<f64>) -> Matrix3<f64> {
    rotation_svd(f).map_or_else(Matrix3::identity, |(u, _, v)| u * v.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_f() -> Matrix3<f64> {
        Matrix3::new(1.1, 0.2, -0.1, 0.05, 0.9, 0.3, -0.2, 0.1, 1.2)
    }

    /// P must be the derivative of Ψ (central differences).
    #[test]
    fn stress_is_the_energy_gradient() {
        for model in [Model::StableNeoHookean, Model::Corotational] {
            let m = Material::new(model, 1e5, 0.3).unwrap();
            for f in [sample_f(), -sample_f(), Matrix3::identity()] {
                let p = m.stress(&f);
                for k in 0..9 {
                    let mut df = Matrix3::zeros();
                    df.as_mut_slice()[k] = 1e-6;
                    let numeric = (m.energy(&(f + df)) - m.energy(&(f - df))) / 2e-6;
                    assert!((numeric - p.as_slice()[k]).abs() < 1e-3 * (1.0 + p.norm()), "{model:?} k={k}");
                }
            }
        }
    }

    /// Where Ψ is convex, the projected Hessian is the exact one.
    #[test]
    fn hessian_is_the_stress_derivative_near_rest() {
        for model in [Model::StableNeoHookean, Model::Corotational] {
            let m = Material::new(model, 1e5, 0.3).unwrap();
            let f = Matrix3::identity() + (sample_f() - Matrix3::identity()) * 0.05;
            let h = m.hessian(&f);
            for k in 0..9 {
                let mut df = Matrix3::zeros();
                df.as_mut_slice()[k] = 1e-6;
                let numeric = (m.stress(&(f + df)) - m.stress(&(f - df))) / 2e-6;
                for i in 0..9 {
                    assert!((numeric.as_slice()[i] - h[(i, k)]).abs() < 1e-4 * h.norm(), "{model:?} ({i}, {k})");
                }
            }
        }
    }

    /// The closed-form projection is the numerical one: on random deformation gradients,
    /// inverted ones, flat ones and rest.
    #[test]
    fn the_closed_form_projection_equals_the_numerical_one() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let m = Material::new(Model::StableNeoHookean, 1e5, 0.45).unwrap();
        let mut cases: Vec<Matrix3<f64>> =
            vec![Matrix3::identity(), Matrix3::from_diagonal(&Vector3::new(1.5, 0.7, 0.01)), Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 2.0))];
        for n in 0..400 {
            let scale = [0.2, 0.6, 1.5][n % 3];
            let mut f = Matrix3::identity() + Matrix3::from_fn(|_, _| scale * next());
            if n % 4 == 0 {
                f.set_column(0, &(-f.column(0))); // inverted
            }
            cases.push(f);
        }
        for f in cases {
            let (closed, numerical) = (m.hessian(&f), m.hessian_numerical(&f));
            let scale = numerical.norm().max(m.mu_pa);
            assert!((closed - numerical).norm() <= 1e-9 * scale, "F = {f}: differ by {:.3e} of {scale:.3e}", (closed - numerical).norm());
            let eigenvalues = nalgebra::SymmetricEigen::new(closed).eigenvalues;
            assert!(eigenvalues.iter().all(|&l| l >= -1e-9 * scale), "not PSD: {eigenvalues}");
        }
    }

    #[test]
    fn rest_is_stress_free_and_small_strain_matches_hookes_law() {
        for model in [Model::StableNeoHookean, Model::Corotational] {
            let m = Material::new(model, 2e5, 0.25).unwrap();
            assert!(m.stress(&Matrix3::identity()).norm() < 1e-9);
            // Uniaxial small stretch with lateral strain free: σ_xx = E ε when ν-contraction is applied.
            let eps = 1e-6;
            let f = Matrix3::from_diagonal(&Vector3::new(1.0 + eps, 1.0 - 0.25 * eps, 1.0 - 0.25 * eps));
            let p = m.stress(&f);
            assert!((p[(0, 0)] / eps - 2e5).abs() < 2e5 * 1e-4, "{model:?}: {}", p[(0, 0)] / eps);
            assert!(p[(1, 1)].abs() < 2e5 * eps * 1e-3);
        }
    }
}
