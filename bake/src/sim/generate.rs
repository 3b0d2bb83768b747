//! Procedural meshes: a clamped beam and a branching plant, both on the voxel lattice.

use glam::DVec3;

use super::mesh::{Lattice, TetMesh};

/// A box beam along +x from x = 0, centred on the x axis, with cubic cells of edge
/// `height / cells_through` (so `cells_through` elements through the thickness).
pub fn beam(length_m: f64, width_m: f64, height_m: f64, cells_through: usize) -> TetMesh {
    let cell = height_m / cells_through.max(1) as f64;
    let lo = DVec3::new(0.0, -width_m / 2.0, -height_m / 2.0);
    let lattice =
        Lattice { origin: lo, cell, dims: [(length_m / cell).round().max(1.0) as usize, (width_m / cell).round().max(1.0) as usize, cells_through.max(1)] };
    lattice.tetrahedralize(|_| true)
}

/// A segment of a plant: a capsule from `a` to `b` of radius `radius_m`.
#[derive(Clone, Copy, Debug)]
pub struct Stem {
    pub a: DVec3,
    pub b: DVec3,
    pub radius_m: f64,
}

fn distance_to_segment(p: &DVec3, s: &Stem) -> f64 {
    let ab = s.b - s.a;
    let t = ((p - s.a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
    (p - (s.a + ab * t)).length()
}

/// The stems of a plant `height_m` tall: a trunk from the origin up +z and `branches`
/// side branches rising outwards at evenly spaced heights and angles.
pub fn plant_stems(height_m: f64, branches: usize) -> Vec<Stem> {
    let trunk_r = 0.06 * height_m;
    let mut stems = vec![Stem { a: DVec3::ZERO, b: DVec3::new(0.0, 0.0, height_m), radius_m: trunk_r }];
    for i in 0..branches {
        let z = height_m * (0.35 + 0.5 * i as f64 / branches.max(1) as f64);
        let angle = i as f64 * 2.399_963; // golden angle
        let reach = 0.45 * height_m * (1.0 - 0.4 * i as f64 / branches.max(1) as f64);
        let dir = DVec3::new(angle.cos(), angle.sin(), 0.0);
        let a = DVec3::new(0.0, 0.0, z);
        let b = a + dir * reach + DVec3::new(0.0, 0.0, 0.35 * reach);
        stems.push(Stem { a, b, radius_m: 0.7 * trunk_r });
    }
    stems
}

/// Tet mesh of a union of stems on a lattice of cell edge `cell_m`.
pub fn stems_mesh(stems: &[Stem], cell_m: f64) -> TetMesh {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for s in stems {
        for p in [s.a, s.b] {
            lo = lo.min(p - DVec3::splat(s.radius_m));
            hi = hi.max(p + DVec3::splat(s.radius_m));
        }
    }
    let lattice = Lattice::covering(lo, hi, cell_m);
    let mut mesh = lattice.tetrahedralize(|c| {
        let p = lattice.cell_center(c);
        stems.iter().any(|s| distance_to_segment(&p, s) <= s.radius_m)
    });
    mesh.keep_largest_component();
    mesh
}

/// The plant: trunk and branches, clamped at its base (z ≤ cell) by the caller.
pub fn plant(height_m: f64, branches: usize, cell_m: f64) -> TetMesh {
    stems_mesh(&plant_stems(height_m, branches), cell_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_has_the_requested_volume() {
        let m = beam(1.0, 0.1, 0.1, 2);
        m.validate().unwrap();
        let v: f64 = (0..m.tets.len()).map(|i| m.volume(i)).sum();
        assert!((v - 0.01).abs() < 1e-12);
        assert_eq!(m.tets.len(), 20 * 2 * 2 * 6);
    }

    #[test]
    fn plant_is_one_valid_mesh_taller_than_wide() {
        let m = plant(1.0, 3, 0.05);
        m.validate().unwrap();
        let (lo, hi) = m.bounding_box();
        assert!(hi.z - lo.z > 0.9 && m.tets.len() > 500);
    }
}
