//! The `LTRN` section's contents: the simulator's linearised reduced dynamics about a rest
//! state, decoupled into modes, each with the 2 × 2 generator S whose exponential is the
//! simulator's own map of that mode over any time (for backward Euler, exp(S h) is
//! exactly one step of h; the player evaluates exp(S τ) for any frame time τ).

use nalgebra::{DMatrix, Matrix2, SymmetricEigen};

use crate::sim::{Integrator, LinearDynamics};

/// Per mode: S (s00 s01 s10 s11) then the mode's column of V, as `LTRN` stores it.
/// K is diagonalised (V orthonormal); C is taken on V's diagonal, exact when C commutes
/// with K (Rayleigh or modal damping). A mode with negative stiffness (a rest state that
/// is not a minimum) is held at zero stiffness: drifting, never growing exponentially.
pub fn modal_generators(d: &LinearDynamics) -> Vec<f32> {
    let r = (d.stiffness.len() as f64).sqrt() as usize;
    let k = DMatrix::from_row_slice(r, r, &d.stiffness);
    let c = DMatrix::from_row_slice(r, r, &d.damping);
    let eigen = SymmetricEigen::new((&k + k.transpose()) * 0.5);
    let mut out = Vec::with_capacity(r * (4 + r));
    for i in 0..r {
        let v = eigen.eigenvectors.column(i);
        let omega2 = eigen.eigenvalues[i].max(0.0);
        let damping = (v.transpose() * &c * v)[(0, 0)].max(0.0);
        let s = generator(omega2, damping, d.integrator);
        out.extend([s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]].map(|x| x as f32));
        out.extend(v.iter().map(|&x| x as f32));
    }
    out
}

/// S for ż = −ω² z − c ż under `integrator`.
pub fn generator(omega2: f64, damping: f64, integrator: Integrator) -> Matrix2<f64> {
    match integrator {
        Integrator::Exact => Matrix2::new(0.0, 1.0, -omega2, -damping),
        Integrator::BackwardEuler { dt_s: h } => log2(backward_euler_step(omega2, damping, h)) / h,
    }
}

/// One backward Euler step of h for z̈ = −ω² z − c ż, acting on (z, ż), damping implicit
/// as the simulator's Rayleigh terms are: ż' (1 + h c + h² ω²) = ż − h ω² z, z' = z + h ż'.
pub fn backward_euler_step(omega2: f64, damping: f64, h: f64) -> Matrix2<f64> {
    let den = 1.0 + h * damping + h * h * omega2;
    Matrix2::new(1.0 - h * h * omega2 / den, h / den, -h * omega2 / den, 1.0 / den)
}

/// The real logarithm of a 2 × 2 matrix whose eigenvalues are positive reals or a complex
/// pair (a backward Euler step of a damped oscillator always is: det = 1/den > 0 and
/// trace > 0).
fn log2(a: Matrix2<f64>) -> Matrix2<f64> {
    let half_trace = 0.5 * a.trace();
    let det = a.determinant();
    let disc = half_trace * half_trace - det;
    let identity = Matrix2::identity();
    if disc < 0.0 {
        // a = ρ (cos θ I + sin θ J) with J² = −I: log a = ln ρ I + θ J.
        let rho = det.sqrt();
        let theta = (half_trace / rho).clamp(-1.0, 1.0).acos();
        let j = (a - identity * half_trace) / (rho * theta.sin());
        identity * rho.ln() + j * theta
    } else {
        let root = disc.sqrt();
        let (mu1, mu2) = (half_trace + root, half_trace - root);
        if root > 1e-9 * mu1 {
            // Sylvester: log a = (ln μ₁ (a − μ₂ I) − ln μ₂ (a − μ₁ I)) / (μ₁ − μ₂).
            ((a - identity * mu2) * mu1.ln() - (a - identity * mu1) * mu2.ln()) / (mu1 - mu2)
        } else {
            // A double eigenvalue μ: log a = ln μ I + (a − μ I)/μ (a may be a Jordan block).
            identity * half_trace.ln() + (a - identity * half_trace) / half_trace
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp_series(s: Matrix2<f64>) -> Matrix2<f64> {
        // Scaling and squaring of the Taylor series: accurate for any S here.
        let squarings = 20;
        let small = s / 2f64.powi(squarings);
        let mut term = Matrix2::identity();
        let mut sum = Matrix2::identity();
        for k in 1..20 {
            term = term * small / k as f64;
            sum += term;
        }
        (0..squarings).fold(sum, |m, _| m * m)
    }

    #[test]
    fn exp_of_the_generator_is_one_backward_euler_step() {
        let h = 0.025;
        // Under-, critically and over-damped modes, soft to stiff, and a free one.
        for &(omega2, c) in &[(0.0, 2.0), (1.0, 0.1), (150.0, 2.3), (4.0e4, 82.0), (4.0e4, 400.0), (1.0e8, 2.0e5)] {
            let s = generator(omega2, c, Integrator::BackwardEuler { dt_s: h });
            let den = 1.0 + h * c + h * h * omega2;
            let step = Matrix2::new(1.0 - h * h * omega2 / den, h / den, -h * omega2 / den, 1.0 / den);
            let err = (exp_series(s * h) - step).abs().max();
            // The series is squared 20 times: rounding of 1e-9 in the stiffest mode.
            assert!(err < 1e-8, "ω² {omega2}, c {c}: |exp(Sh) − step| = {err:e}");
            assert!(s.trace() <= 0.0 && s.determinant() >= -1e-9 * s.abs().max().powi(2), "ω² {omega2}, c {c}: S = {s}");
        }
    }

    #[test]
    fn the_players_closed_form_exponential_matches_the_series() {
        for &(omega2, c) in &[(0.0, 2.0), (150.0, 2.3), (4.0e4, 400.0), (100.0, 20.0)] {
            for integrator in [Integrator::Exact, Integrator::BackwardEuler { dt_s: 0.025 }] {
                let s = generator(omega2, c, integrator);
                for tau in [0.0, 0.01, 0.025, 0.3, 2.0] {
                    let want = exp_series(s * tau);
                    let got = quaver::sections::transport::exp2([s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]].map(|x| x as f32), tau as f32);
                    let scale = want.abs().max().max(1.0);
                    let err = [(0, 0), (0, 1), (1, 0), (1, 1)].iter().enumerate().map(|(n, &ij)| (got[n] as f64 - want[ij]).abs()).fold(0.0, f64::max);
                    assert!(err < 2e-4 * scale, "ω² {omega2}, c {c}, τ {tau}: off by {err:e} (scale {scale})");
                }
            }
        }
    }
}
