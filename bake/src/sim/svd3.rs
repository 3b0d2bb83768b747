//! The singular value decomposition of a 3×3 deformation gradient, F = U Σ Vᵀ with U and V
//! proper rotations and σ₁ ≥ σ₂ ≥ |σ₃|, σ₃ negative when F inverts the element (the
//! rotation-variant SVD of Irving et al. 2004 that inversion-aware elasticity needs).
//!
//! V comes from cyclic Jacobi rotations on FᵀF, which converge quadratically and need no
//! special case for the repeated singular values of an element at rest; U from a QR of
//! F V (Gram–Schmidt, twice, on columns sorted by length, the third column the cross
//! product of the first two), which also gives σ₃ its sign. Fixed arithmetic, no
//! allocation, the same bits for the same F. It replaces nalgebra's general SVD, which
//! the simulator called once per element per Newton iteration.

use nalgebra::{Matrix3, Vector3};

/// More sweeps than converging to f64 precision ever took on FᵀF (Jacobi converges
/// quadratically: three or four sweeps from a generic start, one or two near rest).
const MAX_SWEEPS: usize = 12;

/// F = U diag(σ) Vᵀ, or `None` when F has an entry that is not finite.
pub fn rotation_svd(f: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>, Matrix3<f64>)> {
    if !f.iter().all(|x| x.is_finite()) {
        return None;
    }
    // Scale by a power of two (exact) so that FᵀF neither overflows nor underflows.
    let largest = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if largest == 0.0 {
        return Some((Matrix3::identity(), Vector3::zeros(), Matrix3::identity()));
    }
    let scale = f64::from_bits(largest.to_bits() & 0x7ff0_0000_0000_0000); // 2^⌊log₂⌋; 0 for subnormals
    let scale = if scale == 0.0 { f64::MIN_POSITIVE } else { scale };
    let fs = f / scale;
    let mut a = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in i..3 {
            a[i][j] = fs.column(i).dot(&fs.column(j));
            a[j][i] = a[i][j];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]; // columns
    for _ in 0..MAX_SWEEPS {
        if a[0][1] == 0.0 && a[0][2] == 0.0 && a[1][2] == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            rotate(&mut a, &mut v, p, q);
        }
    }
    // Columns of V by descending eigenvalue of FᵀF; every swap negates one column, so V
    // stays a rotation.
    let mut d = [a[0][0], a[1][1], a[2][2]];
    for (p, q) in [(0, 1), (1, 2), (0, 1)] {
        if d[p] < d[q] {
            d.swap(p, q);
            v.swap(p, q);
            v[q] = v[q].map(|x| -x);
        }
    }
    let v = Matrix3::from_columns(&v.map(Vector3::from));
    let b = fs * v;
    let (b0, b1, b2) = (b.column(0).into_owned(), b.column(1).into_owned(), b.column(2).into_owned());
    let u0 = b0.normalize();
    if !u0.iter().all(|x| x.is_finite()) {
        return None; // not reached: the largest column of a non-zero F V is not zero
    }
    let mut u1 = b1 - u0 * u0.dot(&b1);
    u1 -= u0 * u0.dot(&u1);
    let length = u1.norm();
    let u1 = if length > f64::MIN_POSITIVE { u1 / length } else { any_orthogonal(&u0) };
    let u2 = u0.cross(&u1);
    let sigma = Vector3::new(b0.norm(), u1.dot(&b1), u2.dot(&b2)) * scale;
    Some((Matrix3::from_columns(&[u0, u1, u2]), sigma, v))
}

/// One Jacobi rotation in the (p, q) plane that zeroes a[p][q] (Golub and Van Loan,
/// Algorithm 8.4.1), applied to the columns of v; none where a[p][q] is already negligible
/// against the diagonal (|a_pq| ≤ ε √(a_pp a_qq), the classical threshold).
fn rotate(a: &mut [[f64; 3]; 3], v: &mut [[f64; 3]; 3], p: usize, q: usize) {
    let apq = a[p][q];
    if apq * apq <= f64::EPSILON * f64::EPSILON * (a[p][p] * a[q][q]).abs() {
        a[p][q] = 0.0;
        a[q][p] = 0.0;
        return;
    }
    let d = a[q][q] - a[p][p];
    // t = tan θ solves t² + (d/a_pq) t − 1 = 0, the root of smaller size, and c = cos θ.
    let (t, c) = if apq.abs() < 1e-5 * d.abs() {
        // Small rotation (every sweep after the first two, as Jacobi converges
        // quadratically): with x = a_pq/d, t = x (1 − x² + O(x⁴)) and c = 1 − t²/2 + O(t⁴),
        // both exact in f64 for |x| < 1e-5, with one division instead of two square roots.
        let x = apq / d;
        let t = x * (1.0 - x * x);
        (t, 1.0 - 0.5 * t * t)
    } else {
        // r = √((d/2)² + a_pq²), w = |d|/2 + r: t = sign(d) a_pq / w, and 1 + t² = 2r/w.
        let half = 0.5 * d;
        let r = (half * half + apq * apq).sqrt();
        let w = half.abs() + r;
        (if half < 0.0 { -apq / w } else { apq / w }, (w / (2.0 * r)).sqrt())
    };
    let s = t * c;
    a[p][p] -= t * apq;
    a[q][q] += t * apq;
    a[p][q] = 0.0;
    a[q][p] = 0.0;
    let r = 3 - p - q;
    let (arp, arq) = (a[r][p], a[r][q]);
    a[r][p] = c * arp - s * arq;
    a[p][r] = a[r][p];
    a[r][q] = s * arp + c * arq;
    a[q][r] = a[r][q];
    for k in 0..3 {
        let (vp, vq) = (v[p][k], v[q][k]);
        v[p][k] = c * vp - s * vq;
        v[q][k] = s * vp + c * vq;
    }
}

/// A unit vector orthogonal to the unit vector `u`.
fn any_orthogonal(u: &Vector3<f64>) -> Vector3<f64> {
    let axis = if u.x.abs() <= u.y.abs() && u.x.abs() <= u.z.abs() {
        Vector3::x()
    } else if u.y.abs() <= u.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    u.cross(&axis).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(f: &Matrix3<f64>) {
        let (u, sigma, v) = rotation_svd(f).expect("finite F");
        let scale = 3.0 * f.amax().max(f64::MIN_POSITIVE);
        let back = u * Matrix3::from_diagonal(&sigma) * v.transpose();
        assert!((back - f).norm() <= 1e-13 * scale, "F = {f}: U Σ Vᵀ off by {:.2e}", (back - f).norm() / scale);
        for (name, m) in [("U", u), ("V", v)] {
            assert!((m.transpose() * m - Matrix3::identity()).norm() <= 1e-14, "F = {f}: {name} not orthonormal");
            assert!((m.determinant() - 1.0).abs() <= 1e-14, "F = {f}: {name} not a rotation");
        }
        let tolerance = 1e-13 * scale;
        assert!(sigma[0] + tolerance >= sigma[1] && sigma[1] + tolerance >= sigma[2].abs(), "F = {f}: σ = {sigma} not sorted");
        let det = f.determinant();
        if det.abs() > 1e-10 * scale.powi(3) {
            assert_eq!(sigma[2] < 0.0, det < 0.0, "F = {f}: σ₃ = {} against det F = {det}", sigma[2]);
        }
        // The magnitudes are nalgebra's singular values (of F / ‖F‖, which nalgebra's own
        // FᵀF would overflow for at 1e200).
        let mut reference: Vec<f64> = (f / scale).singular_values().iter().map(|s| s * scale).collect();
        reference.sort_by(|a, b| b.total_cmp(a));
        for k in 0..3 {
            assert!((sigma[k].abs() - reference[k]).abs() <= 1e-13 * scale, "F = {:?}: σ = {:?}, nalgebra {reference:?}", f.as_slice(), sigma.as_slice());
        }
    }

    #[test]
    fn decomposes_random_inverted_flat_and_degenerate_gradients() {
        let mut next = crate::sim::test_uniform(11);
        let mut cases = vec![
            Matrix3::identity(),
            Matrix3::zeros(),
            -Matrix3::identity(),
            Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)),
            Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 2.0)),
            Matrix3::from_diagonal(&Vector3::new(1.5, 0.7, 0.0)),
            Matrix3::from_diagonal(&Vector3::new(1e-3, 1.0, 1e3)),
            Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 3.0, 6.0, 9.0), // rank 1
            Matrix3::new(1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 2.0), // rank 2
            Matrix3::identity() * 1e200,
            Matrix3::identity() * 1e-200,
        ];
        for n in 0..3000 {
            let scale = [1e-3, 0.05, 0.6, 1.5, 40.0][n % 5];
            let mut f = Matrix3::identity() + Matrix3::from_fn(|_, _| scale * next());
            if n % 4 == 0 {
                f.set_column(0, &(-f.column(0))); // inverted
            }
            if n % 7 == 0 {
                let c = f.column(0) * next() + f.column(1) * next(); // flat: rank 2
                f.set_column(2, &c);
            }
            cases.push(f);
        }
        for f in &cases {
            check(f);
        }
    }

    #[test]
    fn refuses_a_gradient_that_is_not_finite() {
        let mut f = Matrix3::identity();
        f[(1, 2)] = f64::NAN;
        assert!(rotation_svd(&f).is_none());
        f[(1, 2)] = f64::INFINITY;
        assert!(rotation_svd(&f).is_none());
    }
}
