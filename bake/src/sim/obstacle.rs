//! Static obstacles and the smooth barrier that keeps vertices outside them (IPC's
//! log barrier on the vertex–obstacle distance), with exact ray casts for the line search.

use glam::{DMat3, DVec3};

/// A static obstacle; the body stays on its outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Obstacle {
    /// Half-space boundary: points with (x − point)·normal ≥ 0 are outside.
    Plane {
        point: DVec3,
        normal: DVec3,
    },
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// Axis-aligned solid box.
    Box {
        min: DVec3,
        max: DVec3,
    },
}

impl Obstacle {
    /// Signed distance (positive outside) and its gradient.
    pub fn distance(&self, x: &DVec3) -> (f64, DVec3) {
        match *self {
            Obstacle::Plane { point, normal } => {
                let n = normal.normalize();
                ((x - point).dot(n), n)
            }
            Obstacle::Sphere { center, radius } => {
                let d = x - center;
                let len = d.length();
                let n = if len > 0.0 { d / len } else { DVec3::Z };
                (len - radius, n)
            }
            Obstacle::Box { min, max } => {
                let center = (min + max) * 0.5;
                let half = (max - min) * 0.5;
                let q = (x - center).abs() - half;
                let sign = (x - center).map(|c| if c < 0.0 { -1.0 } else { 1.0 });
                let outside = q.map(|c| c.max(0.0));
                let len = outside.length();
                if len > 0.0 {
                    (len, outside * sign / len)
                } else {
                    // Inside: distance to the nearest face (negative).
                    let axis = (0..3).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap_or(0);
                    let mut n = DVec3::ZERO;
                    n[axis] = sign[axis];
                    (q[axis], n)
                }
            }
        }
    }

    /// Second derivative of the distance (the obstacle's curvature), PSD for convex ones.
    fn curvature(&self, x: &DVec3) -> DMat3 {
        match *self {
            Obstacle::Sphere { center, .. } => {
                let d = x - center;
                let len = d.length();
                if len <= 0.0 {
                    return DMat3::ZERO;
                }
                let n = d / len;
                (DMat3::IDENTITY - outer(n, n)) * (1.0 / len)
            }
            _ => DMat3::ZERO,
        }
    }

    /// Fraction t ∈ (0, 1] of the move from `x` to `x + dx` at which the point first
    /// touches the obstacle, or `None` if it stays outside along the whole segment.
    pub fn first_contact(&self, x: &DVec3, dx: &DVec3) -> Option<f64> {
        let hit = |t: f64| (t > 0.0 && t <= 1.0).then_some(t);
        match *self {
            Obstacle::Plane { point, normal } => {
                let n = normal.normalize();
                let d0 = (x - point).dot(n);
                let rate = dx.dot(n);
                if rate >= 0.0 {
                    None
                } else {
                    hit(-d0 / rate)
                }
            }
            Obstacle::Sphere { center, radius } => {
                let o = x - center;
                let (a, b, c) = (dx.dot(*dx), 2.0 * o.dot(*dx), o.dot(o) - radius * radius);
                let disc = b * b - 4.0 * a * c;
                if a == 0.0 || disc < 0.0 {
                    return None;
                }
                hit((-b - disc.sqrt()) / (2.0 * a))
            }
            Obstacle::Box { min, max } => {
                // Slab test on the segment.
                let (mut t0, mut t1) = (0.0f64, 1.0f64);
                for a in 0..3 {
                    if dx[a].abs() < 1e-300 {
                        if x[a] < min[a] || x[a] > max[a] {
                            return None;
                        }
                    } else {
                        let (ta, tb) = ((min[a] - x[a]) / dx[a], (max[a] - x[a]) / dx[a]);
                        t0 = t0.max(ta.min(tb));
                        t1 = t1.min(ta.max(tb));
                    }
                }
                if t0 <= t1 {
                    hit(t0)
                } else {
                    None
                }
            }
        }
    }
}

/// The outer product a bᵀ.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// IPC barrier b(d) = −(d − d̂)² ln(d / d̂) for 0 < d < d̂, zero beyond; C² at d̂.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Barrier {
    /// Activation distance d̂ in metres.
    pub d_hat_m: f64,
    /// Stiffness κ in 1/s² (the barrier energy of a vertex is m κ b(d)).
    pub stiffness_per_s2: f64,
}

impl Barrier {
    pub fn value(&self, d: f64) -> f64 {
        let h = self.d_hat_m;
        if d >= h {
            0.0
        } else if d <= 0.0 {
            f64::INFINITY
        } else {
            -(d - h) * (d - h) * (d / h).ln()
        }
    }

    pub fn first(&self, d: f64) -> f64 {
        let h = self.d_hat_m;
        if d >= h || d <= 0.0 {
            0.0
        } else {
            -2.0 * (d - h) * (d / h).ln() - (d - h) * (d - h) / d
        }
    }

    pub fn second(&self, d: f64) -> f64 {
        let h = self.d_hat_m;
        if d >= h || d <= 0.0 {
            0.0
        } else {
            -2.0 * (d / h).ln() - 4.0 * (d - h) / d + (d - h) * (d - h) / (d * d)
        }
    }

    /// Energy, gradient and PSD Hessian of one vertex of mass `m` against `obstacle`.
    pub fn vertex_terms(&self, obstacle: &Obstacle, x: &DVec3, m: f64) -> Option<(f64, DVec3, DMat3)> {
        let (d, n) = obstacle.distance(x);
        if d >= self.d_hat_m {
            return None;
        }
        let k = m * self.stiffness_per_s2;
        let (b1, b2) = (self.first(d), self.second(d));
        let mut h = outer(n, n) * (k * b2.max(0.0));
        // b′ ≤ 0 inside the band; the curvature term is PSD only with a positive weight.
        if b1 > 0.0 {
            h += obstacle.curvature(x) * (k * b1);
        }
        Some((k * self.value(d), n * (k * b1), h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barrier_derivatives_match_finite_differences() {
        let b = Barrier { d_hat_m: 0.01, stiffness_per_s2: 1.0 };
        for d in [0.001, 0.004, 0.0099] {
            let e = 1e-8;
            assert!(((b.value(d + e) - b.value(d - e)) / (2.0 * e) - b.first(d)).abs() < 1e-5);
            assert!(((b.first(d + e) - b.first(d - e)) / (2.0 * e) - b.second(d)).abs() < 1e-3 * b.second(d).abs().max(1.0));
        }
        assert_eq!(b.value(0.02), 0.0);
        assert!(b.value(0.0).is_infinite());
    }

    #[test]
    fn ray_casts_find_the_first_contact() {
        let x = DVec3::new(0.0, 0.0, 1.0);
        let down = DVec3::new(0.0, 0.0, -2.0);
        let plane = Obstacle::Plane { point: DVec3::ZERO, normal: DVec3::Z };
        assert!((plane.first_contact(&x, &down).unwrap() - 0.5).abs() < 1e-12);
        let sphere = Obstacle::Sphere { center: DVec3::ZERO, radius: 0.5 };
        assert!((sphere.first_contact(&x, &down).unwrap() - 0.25).abs() < 1e-12);
        let cube = Obstacle::Box { min: DVec3::splat(-0.5), max: DVec3::splat(0.5) };
        assert!((cube.first_contact(&x, &down).unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(cube.first_contact(&x, &-down), None);
        assert!((cube.distance(&x).0 - 0.5).abs() < 1e-12);
    }
}
