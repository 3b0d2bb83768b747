//! Mass-weighted PCA of displacement snapshots by a randomised range finder (Halko,
//! Martinsson, Tropp 2011) that only streams snapshots: memory is O(3V · k), never a dense
//! 3V × S snapshot matrix, so 20k vertices × 100k snapshots fit in a few hundred MB.

use faer::{Mat, Side};

use crate::rng::SplitMix;

/// The reduced basis and what it captures.
pub struct Basis {
    /// r columns Φ (3V each) with Φᵀ M Φ = I: q = Φᵀ M u, u ≈ Φ q. With `with_rest`,
    /// the first `rest_modes` span the rest states exactly.
    pub modes: Vec<Vec<f64>>,
    /// Modes (first in `modes`) that span the rest states; 0 for a plain PCA.
    pub rest_modes: usize,
    /// Captured fraction of the mass-weighted energy of the snapshots for 1, 2, … PCA
    /// modes (the modes after the rest modes).
    pub captured: Vec<f64>,
    /// Singular values (√ of each mode's energy).
    pub singular_values: Vec<f64>,
    /// What the motion's energy overall asks for, and, where a hit from rest needs more
    /// modes to keep the tolerance of its own energy, that hit (its group) and its r: the
    /// PCA modes kept are the larger (see `mass_pca`).
    pub choice: RankChoice,
}

/// How `mass_pca` chose r.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RankChoice {
    /// The smallest r missing at most the tolerance of all the motion's energy.
    pub overall: usize,
    /// The hit from rest (the group `Snapshots::for_each` named) that needs the most PCA
    /// modes to miss at most the tolerance of its own energy, and how many, where that is
    /// more than `overall`.
    pub raised_by: Option<(usize, usize)>,
}

/// What `Snapshots::for_each` calls with each snapshot.
pub type Visit<'v> = &'v mut dyn FnMut(usize, Option<usize>, &[f32]);

/// Streams the snapshots (each a 3V displacement) to `visit`, in a fixed order: the
/// snapshot's index, the group of a hit from rest it is part of (its own IRF; `None` for
/// everything else), and the displacement.
pub trait Snapshots {
    fn dimension(&self) -> usize;
    fn for_each(&self, visit: Visit<'_>);
}

/// Orthonormal basis of the columns of `y` (thin QR).
fn orthonormalize(y: &Mat<f64>) -> Mat<f64> {
    y.qr().compute_thin_Q()
}

/// PCA of `snapshots` weighted by the per-DOF `mass` (3V). `rank` columns are estimated
/// with `oversample` extra and `power` power iterations; `tolerance` picks r: the smallest
/// r missing at most that fraction of the energy of all the motion and of each hit from
/// rest's own, capped at `max_r`. A hit whose motion is small beside the others' (a
/// teapot's lid tapped, its spout struck) lives in modes the overall energy alone would
/// cut: played in the 7 PCA modes that kept all but 6·10⁻⁴ of the teapot's motion, the
/// lid's single hit was 75% off the simulation, its own motion mostly outside the basis.
pub fn mass_pca(snapshots: &dyn Snapshots, mass: &[f64], max_r: usize, tolerance: f64, power: usize, seed: u64) -> Basis {
    let n = snapshots.dimension();
    let sqrt_m: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let l = (max_r + 8).min(n);
    // Y = A Ω with A = √M · [u_1 … u_S] and Ω Gaussian, one column of Aᵀ at a time.
    let mut y = Mat::<f64>::zeros(n, l);
    let mut total_energy = 0.0;
    snapshots.for_each(&mut |s, _, u| {
        let mut rng = SplitMix(seed ^ (s as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let omega: Vec<f64> = (0..l).map(|_| gaussian(&mut rng)).collect();
        for i in 0..n {
            let a = sqrt_m[i] * u[i] as f64;
            total_energy += a * a;
            if a != 0.0 {
                for (j, w) in omega.iter().enumerate() {
                    y[(i, j)] += a * w;
                }
            }
        }
    });
    let mut q = orthonormalize(&y);
    for _ in 0..power {
        // Y = A (Aᵀ Q), streamed: Y += a_s (a_sᵀ Q).
        let mut next = Mat::<f64>::zeros(n, l);
        snapshots.for_each(&mut |_, _, u| {
            let mut z = vec![0.0; l];
            for i in 0..n {
                let a = sqrt_m[i] * u[i] as f64;
                if a != 0.0 {
                    for (j, zj) in z.iter_mut().enumerate() {
                        *zj += a * q[(i, j)];
                    }
                }
            }
            for i in 0..n {
                let a = sqrt_m[i] * u[i] as f64;
                if a != 0.0 {
                    for (j, zj) in z.iter().enumerate() {
                        next[(i, j)] += a * zj;
                    }
                }
            }
        });
        q = orthonormalize(&next);
    }
    // B Bᵀ with B = Qᵀ A (l × l), then its eigenvectors rotate Q onto the principal axes;
    // the same of each hit from rest's snapshots alone, with their energy.
    let mut bbt = Mat::<f64>::zeros(l, l);
    let mut groups: Vec<(Mat<f64>, f64)> = Vec::new();
    snapshots.for_each(&mut |_, group, u| {
        let mut b = vec![0.0; l];
        let mut energy = 0.0;
        for i in 0..n {
            let a = sqrt_m[i] * u[i] as f64;
            energy += a * a;
            if a != 0.0 {
                for (j, bj) in b.iter_mut().enumerate() {
                    *bj += a * q[(i, j)];
                }
            }
        }
        for j in 0..l {
            for k in 0..l {
                bbt[(j, k)] += b[j] * b[k];
            }
        }
        if let Some(g) = group {
            if groups.len() <= g {
                groups.resize_with(g + 1, || (Mat::zeros(l, l), 0.0));
            }
            let (gbbt, total) = &mut groups[g];
            *total += energy;
            for j in 0..l {
                for k in 0..l {
                    gbbt[(j, k)] += b[j] * b[k];
                }
            }
        }
    });
    let eig = bbt.self_adjoint_eigen(Side::Lower).expect("symmetric eigen of a small PSD matrix");
    let (w, s) = (eig.U(), eig.S());
    // Eigenvalues ascend: take them from the top.
    let order: Vec<usize> = (0..l).rev().collect();
    let energies: Vec<f64> = order.iter().map(|&j| s[j].max(0.0)).collect();
    let total = total_energy.max(1e-300);
    let mut captured = Vec::new();
    let mut sum = 0.0;
    for e in &energies {
        sum += e;
        captured.push((sum / total).min(1.0));
    }
    let smallest = |captured: &[f64]| captured.iter().position(|&c| c >= 1.0 - tolerance).map_or(max_r, |i| i + 1).min(max_r).max(1);
    let overall = smallest(&captured);
    // Each hit's energy along the principal axes, wⱼᵀ Gₕ wⱼ, accumulated in their order.
    let raised_by = groups
        .iter()
        .enumerate()
        .filter(|(_, (_, total))| *total > 0.0)
        .map(|(g, (gbbt, total))| {
            let mut sum = 0.0;
            let captured: Vec<f64> = order
                .iter()
                .map(|&j| {
                    sum += (0..l).map(|a| w[(a, j)] * (0..l).map(|b| gbbt[(a, b)] * w[(b, j)]).sum::<f64>()).sum::<f64>();
                    (sum / total).min(1.0)
                })
                .collect();
            (g, smallest(&captured))
        })
        .filter(|&(_, r)| r > overall)
        .max_by_key(|&(g, r)| (r, std::cmp::Reverse(g)));
    let r = raised_by.map_or(overall, |(_, r)| r);
    let modes = order[..r]
        .iter()
        .map(|&j| {
            // Φ = M^(-1/2) Q w_j: M-orthonormal columns.
            (0..n)
                .map(|i| {
                    let mut x = 0.0;
                    for k in 0..l {
                        x += q[(i, k)] * w[(k, j)];
                    }
                    if sqrt_m[i] > 0.0 {
                        x / sqrt_m[i]
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    Basis {
        modes,
        rest_modes: 0,
        captured: captured.into_iter().take(max_r).collect(),
        singular_values: energies.iter().map(|e| e.sqrt()).collect(),
        choice: RankChoice { overall, raised_by },
    }
}

/// `motion` (a PCA of motion about the rest states) with the rest states themselves
/// spanned exactly: the rest displacements, M-orthonormalised, come first, then the
/// motion modes with those directions taken out, r capped at `max_r` in all. So the
/// energy tolerance measures the motion the error is measured against, not a gravity
/// sag that dwarfs it, and every R_k reconstructs to rounding.
pub fn with_rest(motion: Basis, rest: &[Vec<f32>], mass: &[f64], max_r: usize) -> Basis {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).zip(mass).map(|((x, y), m)| x * y * m).sum::<f64>();
    // Gram–Schmidt, twice (for orthogonality to rounding), dropping what is already spanned.
    let orthonormal = |kept: &[Vec<f64>], v: Vec<f64>| -> Option<Vec<f64>> {
        let norm0 = dot(&v, &v).sqrt();
        let mut v = v;
        for _ in 0..2 {
            for k in kept {
                let c = dot(&v, k);
                v.iter_mut().zip(k).for_each(|(x, y)| *x -= c * y);
            }
        }
        let norm = dot(&v, &v).sqrt();
        (norm > 1e-8 * norm0 && norm > 0.0).then(|| v.into_iter().map(|x| x / norm).collect())
    };
    let mut modes: Vec<Vec<f64>> = Vec::new();
    for u in rest {
        if modes.len() < max_r {
            if let Some(m) = orthonormal(&modes, u.iter().map(|&x| x as f64).collect()) {
                modes.push(m);
            }
        }
    }
    let rest_modes = modes.len();
    for m in motion.modes {
        if modes.len() < max_r.max(rest_modes + 1) {
            if let Some(m) = orthonormal(&modes, m) {
                modes.push(m);
            }
        }
    }
    Basis { modes, rest_modes, captured: motion.captured, singular_values: motion.singular_values, choice: motion.choice }
}

/// Standard normal by Box–Muller (deterministic from the stream).
fn gaussian(rng: &mut SplitMix) -> f64 {
    let u1 = rng.unit().max(1e-300);
    let u2 = rng.unit();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl Basis {
    pub fn rank(&self) -> usize {
        self.modes.len()
    }

    /// q = Φᵀ M u for a 3V displacement (or velocity) `u`.
    pub fn project(&self, mass: &[f64], u: &[f32]) -> Vec<f32> {
        self.modes.iter().map(|phi| phi.iter().zip(mass).zip(u).map(|((p, m), x)| p * m * *x as f64).sum::<f64>() as f32).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct InMemory(Vec<Vec<f32>>);

    impl Snapshots for InMemory {
        fn dimension(&self) -> usize {
            self.0[0].len()
        }
        fn for_each(&self, visit: Visit<'_>) {
            for (s, u) in self.0.iter().enumerate() {
                visit(s, None, u);
            }
        }
    }

    /// Snapshots with the group of a hit from rest: (group, displacement).
    struct Grouped(Vec<(Option<usize>, Vec<f32>)>);

    impl Snapshots for Grouped {
        fn dimension(&self) -> usize {
            self.0[0].1.len()
        }
        fn for_each(&self, visit: Visit<'_>) {
            for (s, (group, u)) in self.0.iter().enumerate() {
                visit(s, *group, u);
            }
        }
    }

    #[test]
    fn a_hit_from_rest_small_beside_the_rest_of_the_motion_keeps_its_own_modes() {
        // A big sway along `a` and a hit from rest that moves along `b` a thousandth as
        // far: 10⁻⁶ of the energy, under the tolerance of 10⁻⁴, so the motion alone asks
        // for one mode, and that mode misses the hit entirely.
        let n = 24;
        let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.4).sin()).collect();
        let b: Vec<f32> = (0..n).map(|i| if i % 5 == 0 { 1.0 } else { 0.0 }).collect();
        let mut rng = SplitMix(9);
        let mut snaps: Vec<(Option<usize>, Vec<f32>)> = (0..100)
            .map(|_| {
                let c = rng.range(-1.0, 1.0) as f32;
                (None, a.iter().map(|x| x * c).collect())
            })
            .collect();
        snaps.extend((0..10).map(|k| (Some(0), b.iter().map(|x| x * 1e-3 * (k as f32 * 0.6).sin()).collect())));
        let mass = vec![1.0; n];
        let unnamed = Grouped(snaps.iter().map(|(_, u)| (None, u.clone())).collect());
        let plain = mass_pca(&unnamed, &mass, 6, 1e-4, 2, 1);
        assert_eq!((plain.rank(), plain.choice.raised_by), (1, None), "captured {:?}", plain.captured);
        let basis = mass_pca(&Grouped(snaps.clone()), &mass, 6, 1e-4, 2, 1);
        assert_eq!(basis.choice, RankChoice { overall: 1, raised_by: Some((0, 2)) });
        assert_eq!(basis.rank(), 2);
        // The hit's snapshots now reconstruct to rounding.
        for (_, u) in snaps.iter().filter(|(g, _)| g.is_some()) {
            let q = basis.project(&mass, u);
            for (k, x) in u.iter().enumerate() {
                let back: f64 = basis.modes.iter().zip(&q).map(|(phi, qi)| phi[k] * *qi as f64).sum();
                assert!((back - *x as f64).abs() < 1e-7, "{back} vs {x}");
            }
        }
    }

    #[test]
    fn recovers_a_known_low_rank_subspace_in_the_mass_metric() {
        // Snapshots in the span of two fixed vectors, with unequal masses.
        let n = 30;
        let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.3).sin()).collect();
        let b: Vec<f32> = (0..n).map(|i| (i as f32 * 0.7).cos()).collect();
        let mut rng = SplitMix(4);
        let snaps: Vec<Vec<f32>> = (0..200)
            .map(|_| {
                let (x, y) = (rng.range(-1.0, 1.0) as f32, rng.range(-0.2, 0.2) as f32);
                a.iter().zip(&b).map(|(p, q)| x * p + y * q).collect()
            })
            .collect();
        let mass: Vec<f64> = (0..n).map(|i| 1.0 + (i % 3) as f64).collect();
        let basis = mass_pca(&InMemory(snaps.clone()), &mass, 6, 1e-6, 2, 1);
        assert_eq!(basis.rank(), 2, "captured {:?}", basis.captured);
        // M-orthonormal, and every snapshot reconstructs exactly.
        for (i, p) in basis.modes.iter().enumerate() {
            for (j, q) in basis.modes.iter().enumerate() {
                let dot: f64 = p.iter().zip(q).zip(&mass).map(|((x, y), m)| x * y * m).sum();
                assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9);
            }
        }
        for u in &snaps {
            let q = basis.project(&mass, u);
            for (k, x) in u.iter().enumerate() {
                let back: f64 = basis.modes.iter().zip(&q).map(|(phi, qi)| phi[k] * *qi as f64).sum();
                assert!((back - *x as f64).abs() < 1e-5);
            }
        }
    }
}
