//! Hyperelastic energy densities Ψ(F) with their first Piola stress P = ∂Ψ/∂F and a
//! positive semi-definite approximation of ∂²Ψ/∂F² (9×9, column-major vec(F)).

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector3};

use super::svd3::rotation_svd;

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

    /// Energy density Ψ(F) in J/m³ (for stable Neo-Hookean without the cofactor: the line
    /// search evaluates it at every trial).
    pub fn energy(&self, f: &Matrix3<f64>) -> f64 {
        match self.model {
            Model::StableNeoHookean => stable_neo_hookean_energy(f, self.mu_pa, self.lambda_pa + self.mu_pa),
            Model::Corotational => self.density(f, false).energy,
        }
    }

    /// First Piola–Kirchhoff stress P(F) in Pa.
    pub fn stress(&self, f: &Matrix3<f64>) -> Matrix3<f64> {
        self.density(f, false).stress
    }

    /// Ψ, P and (when asked for) the projected ∂²Ψ/∂F² at F, sharing the determinant, the
    /// cofactor and the SVD between them: what a Newton iteration needs of each element.
    pub fn density(&self, f: &Matrix3<f64>, with_hessian: bool) -> Density {
        match self.model {
            Model::StableNeoHookean => {
                let (mu, lam) = (self.mu_pa, self.lambda_pa + self.mu_pa);
                let j = f.determinant();
                let cof = cofactor(f);
                let s = lam * (j - 1.0) - mu;
                let hessian = with_hessian.then(|| match self.projection {
                    Projection::Analytic => stable_neo_hookean_hessian(f, j, &cof, mu, lam),
                    Projection::Numerical => project_psd(stable_neo_hookean_exact(f, j, &cof, mu, lam)),
                });
                Density { energy: stable_neo_hookean_energy(f, mu, lam), stress: f * mu + cof * s, hessian }
            }
            Model::Corotational => {
                let svd = rotation_svd(f);
                let r = svd.map_or_else(Matrix3::identity, |(u, _, v)| u * v.transpose());
                let trace_s = (r.transpose() * f).trace();
                Density {
                    energy: self.mu_pa * (f - r).norm_squared() + 0.5 * self.lambda_pa * (trace_s - 3.0).powi(2),
                    stress: (f - r) * (2.0 * self.mu_pa) + r * (self.lambda_pa * (trace_s - 3.0)),
                    hessian: with_hessian.then(|| corotational_hessian(svd, self.mu_pa, self.lambda_pa)),
                }
            }
        }
    }

    /// PSD-projected ∂²Ψ/∂F², acting on column-major vec(F), in closed form: from the
    /// SVD of F, the nine eigenpairs of Smith, de Goes and Kim, "Analytic Eigensystems for
    /// Isotropic Distortion Energies" (TOG 2019), each negative eigenvalue clamped.
    pub fn hessian(&self, f: &Matrix3<f64>) -> Matrix9 {
        self.density(f, true).hessian.expect("asked for")
    }

    /// The same projection by a numerical 9×9 eigen-decomposition: what `hessian` was
    /// before the closed form, kept to measure against (`benches/sim_step.rs`) and to
    /// test the closed form.
    pub fn hessian_numerical(&self, f: &Matrix3<f64>) -> Matrix9 {
        Material { projection: Projection::Numerical, ..*self }.hessian(f)
    }
}

/// What [`Material::density`] gives at one F.
pub struct Density {
    /// Ψ in J/m³.
    pub energy: f64,
    /// First Piola–Kirchhoff stress P in Pa.
    pub stress: Matrix3<f64>,
    pub hessian: Option<Matrix9>,
}

/// Stable Neo-Hookean Ψ = μ/2 (‖F‖² − 3) − μ (J − 1) + λ/2 (J − 1)², J = det F, in the
/// displacement gradient H = F − I: ‖F‖² − 3 = 2 tr H + ‖H‖² and J − 1 = tr H + I₂(H) +
/// det H, so Ψ = μ/2 ‖H‖² − μ (I₂ + det H) + λ/2 (J − 1)², the terms linear in H having
/// cancelled exactly. Near rest the textbook form cancels numbers of size μ to leave one of
/// size μ ‖H‖², so its rounding is ε μ per unit volume whatever the strain (at E = 10¹⁰ Pa,
/// about 10⁻¹⁰ J over a small body at rest: more than a converging Newton step lowers the
/// energy by, so the line search halved such steps 20 times and more); this form's is
/// relative to the strain.
fn stable_neo_hookean_energy(f: &Matrix3<f64>, mu: f64, lam: f64) -> f64 {
    let h = f - Matrix3::identity();
    let trace = h.trace();
    let i2 = 0.5 * (trace * trace - (h * h).trace());
    let det = h.determinant();
    let j_minus_1 = trace + i2 + det;
    0.5 * mu * h.norm_squared() - mu * (i2 + det) + 0.5 * lam * j_minus_1 * j_minus_1
}

/// ∂²Ψ/∂F² of stable Neo-Hookean, unprojected:
/// μ I + λ g gᵀ + (λ (J − 1) − μ) ∂²J/∂F², g = vec(cof F).
/// Built in one pass: block (i, k) of ∂²J/∂F² is ε_ikl times the cross-product matrix
/// of column l, so entry (3i + a, 3k + b) is ε_ikl ε_abc F_cl.
fn stable_neo_hookean_exact(f: &Matrix3<f64>, j: f64, cof: &Matrix3<f64>, mu: f64, lam: f64) -> Matrix9 {
    const PERMUTATIONS: [(usize, usize, usize, f64); 6] = [(0, 1, 2, 1.0), (1, 2, 0, 1.0), (2, 0, 1, 1.0), (1, 0, 2, -1.0), (2, 1, 0, -1.0), (0, 2, 1, -1.0)];
    let g = vec9(cof);
    let s = lam * (j - 1.0) - mu;
    let mut h = Matrix9::from_fn(|r, c| g[r] * g[c] * lam);
    for r in 0..9 {
        h[(r, r)] += mu;
    }
    for (i, k, l, sign_ikl) in PERMUTATIONS {
        for (a, b, c, sign_abc) in PERMUTATIONS {
            h[(3 * i + a, 3 * k + b)] += s * (sign_ikl * sign_abc) * f[(c, l)];
        }
    }
    h
}

/// The exact Hessian with its negative eigenvalues removed: H − Σ_{λₖ<0} λₖ eₖ eₖᵀ over
/// the closed-form eigenpairs at F = U Σ Vᵀ (U, V rotations, σ₃ negative when inverted):
/// per pair of axes (a, b) with c the third, the twist vec(U (eₐe_bᵀ − e_beₐᵀ) Vᵀ)/√2 with
/// eigenvalue μ + s σ_c and the flip vec(U (eₐe_bᵀ + e_beₐᵀ) Vᵀ)/√2 with μ − s σ_c, where
/// s = λ (J − 1) − μ; and three scalings vec(U diag(w) Vᵀ) from the eigenvectors w of
/// μ I + λ ĝ ĝᵀ + s [[0, σ₃, σ₂], [σ₃, 0, σ₁], [σ₂, σ₁, 0]], ĝ = (σ₂σ₃, σ₁σ₃, σ₁σ₂).
fn stable_neo_hookean_hessian(f: &Matrix3<f64>, j: f64, cof: &Matrix3<f64>, mu: f64, lam: f64) -> Matrix9 {
    // Exactly symmetric as built (every product appears in both triangles), so the
    // rank-one corrections below keep it so.
    let mut h = stable_neo_hookean_exact(f, j, cof, mu, lam);
    if certainly_positive_definite(f, j, mu, lam) {
        return h;
    }
    let Some((u, sigma, v)) = rotation_svd(f) else {
        // Only a non-finite F gets here; μ I is positive and keeps Newton defined.
        return Matrix9::identity() * mu;
    };
    let s = lam * (sigma.product() - 1.0) - mu;
    let mut negative: [(f64, SMatrix<f64, 9, 1>); 9] = [(0.0, SMatrix::zeros()); 9];
    let mut count = 0;
    // vec(U M Vᵀ) = Σ M_ab vec(u_a v_bᵀ), vec(u vᵀ)[3c + r] = u_r v_c.
    let outer = |a: usize, b: usize| SMatrix::<f64, 9, 1>::from_fn(|k, _| u[(k % 3, a)] * v[(k / 3, b)]);
    let mut add = |eigenvalue: f64, e: &dyn Fn() -> SMatrix<f64, 9, 1>| {
        if eigenvalue < 0.0 {
            negative[count] = (eigenvalue, e());
            count += 1;
        }
    };
    for (a, b, c) in [(1, 2, 0), (0, 2, 1), (0, 1, 2)] {
        add(mu + s * sigma[c], &|| (outer(a, b) - outer(b, a)) * std::f64::consts::FRAC_1_SQRT_2);
        add(mu - s * sigma[c], &|| (outer(a, b) + outer(b, a)) * std::f64::consts::FRAC_1_SQRT_2);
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
            let w = eig.eigenvectors.column(k);
            add(eig.eigenvalues[k], &|| outer(0, 0) * w[0] + outer(1, 1) * w[1] + outer(2, 2) * w[2]);
        }
    }
    for (eigenvalue, e) in &negative[..count] {
        for c in 0..9 {
            for r in 0..9 {
                h[(r, c)] -= e[r] * e[c] * eigenvalue;
            }
        }
    }
    h
}

/// Whether the exact stable Neo-Hookean Hessian at F is positive definite, decided from
/// invariants of C = FᵀF and J = det F, without the SVD, with a relative margin of 1e-9
/// against rounding (false near the boundary: the caller then takes the SVD and projects).
/// Over the eigenpairs of [`stable_neo_hookean_hessian`], with s = λ (J − 1) − μ:
/// - the twists and flips, μ ± s σ_c, are all positive iff σ_max² < (μ/s)², that is iff
///   (μ/s)² I − C is positive definite (Sylvester: its leading minors are positive);
/// - the scaling block S = M + λ ĝ ĝᵀ, M = μ I + s K, is positive definite iff the
///   coefficients of its characteristic polynomial are, each a symmetric function of the
///   σᵢ and so of tr C, I₂ = ½ ((tr C)² − tr C²) = |ĝ|² and J:
///   tr S = 3μ + λ I₂; the sum of its 2×2 principal minors
///   3μ² + 2μλ I₂ − s² tr C − 2λ s J tr C; and det S = det M + λ ĝᵀ adj(M) ĝ
///   = μ³ − μ s² tr C + 2 s³ J + λ (μ² I₂ + 3 s² J² − 2 s μ J tr C).
fn certainly_positive_definite(f: &Matrix3<f64>, j: f64, mu: f64, lam: f64) -> bool {
    const MARGIN: f64 = 1e-9;
    let c = f.transpose() * f;
    let s = lam * (j - 1.0) - mu;
    let trace = c.trace();
    let i2 = 0.5 * (trace * trace - c.norm_squared());
    let tau = (mu / s).powi(2) * (1.0 - MARGIN);
    let d = Matrix3::identity() * tau - c;
    let twists = s == 0.0 || (d[(0, 0)] > 0.0 && d.fixed_view::<2, 2>(0, 0).determinant() > 0.0 && d.determinant() > 0.0);
    if !twists {
        return false;
    }
    let positive = |terms: &[f64]| {
        let (sum, size) = terms.iter().fold((0.0, 0.0), |(sum, size), t| (sum + t, size + t.abs()));
        sum > MARGIN * size
    };
    let (s2, sj) = (s * s, s * j);
    positive(&[3.0 * mu, lam * i2])
        && positive(&[3.0 * mu * mu, 2.0 * mu * lam * i2, -s2 * trace, -2.0 * lam * sj * trace])
        && positive(&[mu * mu * mu, -mu * s2 * trace, 2.0 * s2 * sj, lam * mu * mu * i2, 3.0 * lam * sj * sj, -2.0 * lam * mu * sj * trace])
}

/// H = 2μI + λ r rᵀ + (λ(tr S − 3) − 2μ) ∂R/∂F, with ∂R/∂F = Σ 2/(σᵢ+σⱼ) tᵢⱼtᵢⱼᵀ over the
/// three twist modes tᵢⱼ = vec(U (eᵢeⱼᵀ − eⱼeᵢᵀ) Vᵀ)/√2 (orthogonal to r = vec R). Each twist
/// eigenvalue is clamped at zero; the others (2μ, and 2μ + 3λ along r) are positive.
fn corotational_hessian(svd: Option<(Matrix3<f64>, Vector3<f64>, Matrix3<f64>)>, mu: f64, lambda: f64) -> Matrix9 {
    let Some((u, sigma, v)) = svd else {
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

    /// On a very stiff body barely strained (E = 10¹⁰ Pa, strain 10⁻⁷, as under gravity),
    /// the energy still resolves a step a converging Newton iteration takes (ΔF ~ 10⁻⁹):
    /// its central difference is P : ΔF to 10⁻⁴ (corotational: R rounds at ε, so
    /// ‖F − R‖² at ε ‖F − R‖). Summed from ‖F‖² − 3 and J − 1 as written, stable
    /// Neo-Hookean's Ψ rounds at ε μ ≈ 10⁻⁶ J/m³, a hundred times the difference itself.
    #[test]
    fn a_stiff_energy_resolves_the_steps_near_rest() {
        let mut next = crate::sim::test_uniform(11);
        for model in [Model::StableNeoHookean, Model::Corotational] {
            let m = Material::new(model, 1e10, 0.4).unwrap();
            for _ in 0..50 {
                let f = Matrix3::identity() + Matrix3::from_fn(|_, _| 1e-7 * next());
                let df = Matrix3::from_fn(|_, _| 1e-9 * next());
                let difference = m.energy(&(f + df)) - m.energy(&(f - df));
                let predicted = 2.0 * m.stress(&f).dot(&df);
                assert!((difference - predicted).abs() <= 1e-4 * predicted.abs(), "{model:?}: {difference:e} against {predicted:e}");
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
        let mut next = crate::sim::test_uniform(7);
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

    /// The invariant test certifies exactly the F whose exact Hessian is positive definite,
    /// up to its margin: never one with an eigenvalue ≤ 0, always one whose eigenvalues are
    /// all clear of zero; and it certifies most of a body's small strains.
    #[test]
    fn the_definiteness_certificate_is_the_eigenvalues_sign() {
        let mut next = crate::sim::test_uniform(3);
        let (mut certified, mut definite) = (0, 0);
        for poisson in [0.0, 0.3, 0.45, 0.49] {
            let m = Material::new(Model::StableNeoHookean, 1e5, poisson).unwrap();
            let (mu, lam) = (m.mu_pa, m.lambda_pa + m.mu_pa);
            for n in 0..2000 {
                let scale = [0.003, 0.03, 0.2, 0.8][n % 4];
                let mut f = Matrix3::identity() + Matrix3::from_fn(|_, _| scale * next());
                if n % 5 == 0 {
                    f.set_column(0, &(-f.column(0)));
                }
                let j = f.determinant();
                let exact = stable_neo_hookean_exact(&f, j, &cofactor(&f), mu, lam);
                let smallest = SymmetricEigen::new(exact).eigenvalues.min();
                let says = certainly_positive_definite(&f, j, mu, lam);
                assert!(!says || smallest > 0.0, "ν = {poisson}, F = {f}: certified with eigenvalue {smallest:.3e}");
                assert!(says || smallest <= 1e-6 * lam, "ν = {poisson}, F = {f}: not certified, smallest eigenvalue {smallest:.3e}");
                if scale == 0.003 {
                    definite += usize::from(smallest > 0.0);
                    certified += usize::from(says);
                }
            }
        }
        assert!(certified == definite && certified > 0, "small strains: {certified} certified, {definite} definite");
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
