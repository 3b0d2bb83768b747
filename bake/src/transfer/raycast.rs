//! Ambient occlusion and bent normals of one deformed render mesh, by ray casting
//! against the mesh itself and the scene's static obstacles.

use std::time::Duration;

use glam::{DVec3, Vec3A};
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use crate::sim::obstacle::Obstacle;

/// What is cast per vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rays {
    /// Rays per vertex over the cosine-weighted hemisphere.
    pub count: usize,
    /// Also return the bent normal (the mean unoccluded direction).
    pub bent_normal: bool,
}

impl Rays {
    /// Values per vertex: AO, then the bent normal's xyz when asked for.
    pub fn channels(&self) -> usize {
        if self.bent_normal {
            4
        } else {
            1
        }
    }
}

/// Per render vertex of the mesh at `positions` (xyz per vertex): the cosine-weighted
/// visibility of its hemisphere, AO ∈ [0, 1] (1 = nothing in the way), then, with
/// `bent_normal`, the unit mean unoccluded direction (the vertex normal where every ray
/// is blocked). A vertex on no triangle gets AO 1 and a zero bent normal.
///
/// The directions are the same in every vertex's tangent frame for every state (a
/// Hammersley set, turned about the normal by an angle fixed per vertex), so that the
/// differences between two states are geometry, not sampling noise.
pub fn transfer_at(positions: &[f32], triangles: &[[u32; 3]], obstacles: &[Obstacle], rays: Rays) -> Vec<f32> {
    transfer_of(positions, triangles, obstacles, rays, 0..positions.len() / 3)
}

/// `transfer_at` for the vertices in `which` only.
pub fn transfer_of(positions: &[f32], triangles: &[[u32; 3]], obstacles: &[Obstacle], rays: Rays, which: std::ops::Range<usize>) -> Vec<f32> {
    let point = |i: u32| Vec3A::from_slice(&positions[3 * i as usize..3 * i as usize + 3]);
    let tris: Vec<Triangle> = triangles.iter().map(|&[a, b, c]| Triangle { v0: point(a), v1: point(b), v2: point(c) }).collect();
    let bvh = build_cwbvh_from_tris(&tris, BvhBuildParams::fast_build(), &mut Duration::default());
    let vertices = positions.len() / 3;
    let mut normals = vec![Vec3A::ZERO; vertices];
    for (&[a, b, c], t) in triangles.iter().zip(&tris) {
        let n = (t.v1 - t.v0).cross(t.v2 - t.v0);
        for i in [a, b, c] {
            normals[i as usize] += n;
        }
    }
    let (lo, hi) =
        (0..vertices).fold((Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY)), |(lo, hi), v| (lo.min(point(v as u32)), hi.max(point(v as u32))));
    let extent = (hi - lo).length().max(1e-6);
    // Off the surface by a hair, so a ray does not find the triangles it starts on.
    let offset = 1e-4 * extent;
    // Obstacles are cast as segments this long (f64 keeps the hit's parameter exact).
    let reach = 1e6;
    let channels = rays.channels();
    let mut out = vec![0.0f32; which.len() * channels];
    for (v, cell) in which.zip(out.chunks_exact_mut(channels)) {
        let Some(n) = normals[v].try_normalize() else {
            cell[0] = 1.0;
            continue;
        };
        let (t, b) = tangent_frame(n);
        let origin = point(v as u32) + n * offset;
        let turn = std::f32::consts::TAU * unit_hash(v as u32);
        let (mut open, mut bent) = (0usize, Vec3A::ZERO);
        for k in 0..rays.count {
            let (x, y, z) = cosine_direction(k, rays.count, turn);
            let d = t * x + b * y + n * z;
            let ray = Ray::new(origin, d, 0.0, f32::INFINITY);
            let mesh_open = bvh.ray_traverse_miss(ray, |ray, id| tris[bvh.primitive_indices[id] as usize].intersect(ray));
            let (o, dd) = (DVec3::new(origin.x as f64, origin.y as f64, origin.z as f64), DVec3::new(d.x as f64, d.y as f64, d.z as f64) * reach);
            if mesh_open && obstacles.iter().all(|obstacle| obstacle.first_contact(&o, &dd).is_none()) {
                open += 1;
                bent += d;
            }
        }
        cell[0] = open as f32 / rays.count.max(1) as f32;
        if rays.bent_normal {
            let bent = bent.try_normalize().unwrap_or(n);
            cell[1..4].copy_from_slice(&bent.to_array());
        }
    }
    out
}

/// Two unit tangents completing `n` to a right-handed frame, continuous in `n` away
/// from n_z = −1 (Duff et al., "Building an Orthonormal Basis, Revisited", 2017).
fn tangent_frame(n: Vec3A) -> (Vec3A, Vec3A) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3A::new(b, sign + n.y * n.y * a, -n.y))
}

/// Direction `k` of `count` on the cosine-weighted hemisphere about +z (Malley's method
/// on a Hammersley point), turned by `turn` radians about z.
fn cosine_direction(k: usize, count: usize, turn: f32) -> (f32, f32, f32) {
    let u = (k as f32 + 0.5) / count as f32;
    let v = (k as u32).reverse_bits() as f32 / 4_294_967_296.0;
    let radius = u.sqrt();
    let phi = std::f32::consts::TAU * v + turn;
    (radius * phi.cos(), radius * phi.sin(), (1.0 - u).max(0.0).sqrt())
}

/// A fixed pseudo-random number in [0, 1) per vertex (a 32-bit integer hash).
fn unit_hash(mut x: u32) -> f32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    (x >> 8) as f32 / 16_777_216.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small square patch at the origin facing +z (vertex 0 in its middle), plus
    /// `extra` triangles.
    fn patch_with(extra: &[[Vec3A; 3]]) -> (Vec<f32>, Vec<[u32; 3]>) {
        let s = 1e-3;
        let mut p = vec![Vec3A::ZERO, Vec3A::new(-s, -s, 0.0), Vec3A::new(s, -s, 0.0), Vec3A::new(s, s, 0.0), Vec3A::new(-s, s, 0.0)];
        let mut t = vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
        for tri in extra {
            let base = p.len() as u32;
            p.extend(tri);
            t.push([base, base + 1, base + 2]);
        }
        (p.iter().flat_map(|v| v.to_array()).collect(), t)
    }

    /// A regular `sides`-gon of radius `a` at height `h` above the origin, facing down.
    fn disk(a: f32, h: f32, sides: usize) -> Vec<[Vec3A; 3]> {
        let corner = |i: usize| {
            let phi = std::f32::consts::TAU * i as f32 / sides as f32;
            Vec3A::new(a * phi.cos(), a * phi.sin(), h)
        };
        (0..sides).map(|i| [Vec3A::new(0.0, 0.0, h), corner(i + 1), corner(i)]).collect()
    }

    const RAYS: Rays = Rays { count: 4096, bent_normal: true };

    #[test]
    fn an_open_vertex_sees_its_whole_hemisphere_and_bends_along_its_normal() {
        let (p, t) = patch_with(&[]);
        let out = transfer_at(&p, &t, &[], RAYS);
        assert_eq!(out[0], 1.0);
        // Hammersley directions are cosine-weighted: their mean is (0, 0, 2/3) up to
        // the set's discrepancy, so the bent normal is +z.
        assert!((out[3] - 1.0).abs() < 1e-4, "bent normal {:?}", &out[1..4]);
    }

    #[test]
    fn a_disk_overhead_occludes_its_view_factor() {
        // The view factor from a point to a coaxial parallel disk of radius a at
        // height h is a²/(a² + h²): AO = h²/(a² + h²). The 256-gon loses 0.01% of
        // the disk's area; 4096 stratified rays leave well under 0.01 of noise.
        for (a, h) in [(1.0f32, 1.0f32), (2.0, 1.0), (0.5, 1.0)] {
            let (p, t) = patch_with(&disk(a, h, 256));
            let ao = transfer_of(&p, &t, &[], RAYS, 0..1)[0];
            let want = h * h / (a * a + h * h);
            assert!((ao - want).abs() < 0.01, "a = {a}, h = {h}: AO {ao}, closed form {want}");
        }
    }

    #[test]
    fn the_bottom_of_a_hemispherical_bowl_sees_half_its_cosine_lobe() {
        // From the lowest point of a hemisphere of radius R the rim is at 45°: rays
        // steeper than that leave through the opening, so AO = sin²45° = 1/2.
        let (rings, sectors, radius) = (48usize, 96usize, 1.0f32);
        let at = |i: usize, j: usize| {
            let theta = std::f32::consts::FRAC_PI_2 * i as f32 / rings as f32; // from the bottom
            let phi = std::f32::consts::TAU * j as f32 / sectors as f32;
            Vec3A::new(radius * theta.sin() * phi.cos(), radius * theta.sin() * phi.sin(), radius * (1.0 - theta.cos()))
        };
        let mut bowl = Vec::new();
        for i in 0..rings {
            for j in 0..sectors {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                bowl.push([a, b, c]);
                bowl.push([a, c, d]);
            }
        }
        let (p, t) = patch_with(&bowl);
        let ao = transfer_of(&p, &t, &[], RAYS, 0..1)[0];
        assert!((ao - 0.5).abs() < 0.01, "AO {ao}, closed form 0.5");
    }

    #[test]
    fn obstacles_occlude_like_the_mesh() {
        // A floor-sized plane overhead facing down hides everything; a sphere of radius
        // ρ at height h subtends a cone of half-angle asin(ρ/h), whose cosine-weighted
        // share is (ρ/h)².
        let (p, t) = patch_with(&[]);
        let plane = Obstacle::Plane { point: DVec3::new(0.0, 0.0, 1.0), normal: DVec3::NEG_Z };
        assert_eq!(transfer_at(&p, &t, &[plane], RAYS)[0], 0.0);
        let sphere = Obstacle::Sphere { center: DVec3::new(0.0, 0.0, 2.0), radius: 1.0 };
        let ao = transfer_at(&p, &t, &[sphere], RAYS)[0];
        assert!((ao - 0.75).abs() < 0.01, "AO {ao}, closed form 0.75");
    }
}
