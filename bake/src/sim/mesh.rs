//! Tetrahedral meshes: storage, element quality, and the conforming voxel-lattice
//! tetrahedralisation that the procedural generators and surface embedding share.

use glam::DVec3;
use nalgebra::Matrix3;

/// A tetrahedral mesh in metres. Tets are vertex indices with positive orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct TetMesh {
    pub positions: Vec<DVec3>,
    pub tets: Vec<[usize; 4]>,
}

/// Edge matrix [x1 − x0, x2 − x0, x3 − x0] of a tet.
pub fn edge_matrix(p: &[DVec3], t: &[usize; 4]) -> Matrix3<f64> {
    Matrix3::from_columns(&[na(p[t[1]] - p[t[0]]), na(p[t[2]] - p[t[0]]), na(p[t[3]] - p[t[0]])])
}

/// A glam vector as nalgebra's, where the FEM's matrices take over.
pub fn na(v: DVec3) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(v.x, v.y, v.z)
}

/// A nalgebra vector as glam's.
pub fn dv(v: &nalgebra::Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

impl TetMesh {
    /// Signed volume of tet `i` (positive for valid orientation).
    pub fn volume(&self, i: usize) -> f64 {
        edge_matrix(&self.positions, &self.tets[i]).determinant() / 6.0
    }

    /// Checks indices, orientation and degeneracy; names the first bad tet.
    pub fn validate(&self) -> Result<(), String> {
        if self.tets.is_empty() {
            return Err("mesh has no tetrahedra".into());
        }
        let n = self.positions.len();
        let scale = self.bounding_box_diagonal().max(1e-300);
        for (i, t) in self.tets.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v >= n) {
                return Err(format!("tet {i} refers to vertex {v}, but there are {n} vertices"));
            }
            let v = self.volume(i);
            if !(v > 1e-12 * scale * scale * scale) {
                return Err(format!("tet {i} is inverted or degenerate (volume {v:e} m³)"));
            }
        }
        if self.positions.iter().any(|p| !p.is_finite()) {
            return Err("a vertex position is not finite".into());
        }
        Ok(())
    }

    /// Makes every tet positively oriented (swaps two vertices of negative ones).
    pub fn orient(&mut self) {
        for i in 0..self.tets.len() {
            if self.volume(i) < 0.0 {
                self.tets[i].swap(2, 3);
            }
        }
    }

    /// Faces that belong to exactly one tet, counter-clockwise seen from outside (the
    /// render triangles of a tet mesh drawn as itself), in tet order.
    pub fn boundary_faces(&self) -> Vec<[usize; 3]> {
        // For a positively oriented [a, b, c, d] these four faces point away from the tet.
        let faces = |[a, b, c, d]: [usize; 4]| [[b, c, d], [a, d, c], [a, b, d], [a, c, b]];
        let key = |f: &[usize; 3]| {
            let mut k = *f;
            k.sort_unstable();
            k
        };
        let mut uses: std::collections::HashMap<[usize; 3], u32> = std::collections::HashMap::new();
        for t in &self.tets {
            for f in faces(*t) {
                *uses.entry(key(&f)).or_default() += 1;
            }
        }
        self.tets.iter().flat_map(|t| faces(*t)).filter(|f| uses[&key(f)] == 1).collect()
    }

    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for p in &self.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo, hi)
    }

    pub fn bounding_box_diagonal(&self) -> f64 {
        let (lo, hi) = self.bounding_box();
        (hi - lo).length()
    }

    /// Keeps only the largest piece of tets connected through shared faces. Voxelised
    /// thin parts can come apart, or hang on by an edge or a vertex, which is a hinge:
    /// either would make the static problem singular.
    pub fn keep_largest_component(&mut self) {
        let n = self.tets.len();
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        let mut faces: std::collections::HashMap<[usize; 3], usize> = std::collections::HashMap::new();
        for (i, t) in self.tets.iter().enumerate() {
            for skip in 0..4 {
                let mut f = [0; 3];
                let mut k = 0;
                for (j, &v) in t.iter().enumerate() {
                    if j != skip {
                        f[k] = v;
                        k += 1;
                    }
                }
                f.sort_unstable();
                if let Some(&other) = faces.get(&f) {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, other));
                    if a != b {
                        parent[a.max(b)] = a.min(b);
                    }
                } else {
                    faces.insert(f, i);
                }
            }
        }
        let mut count = vec![0usize; n];
        for i in 0..n {
            count[find(&mut parent, i)] += 1;
        }
        let Some(biggest) = (0..n).max_by_key(|&i| (count[i], usize::MAX - i)) else { return };
        let keep: Vec<bool> = (0..n).map(|i| find(&mut parent, i) == biggest).collect();
        let mut i = 0;
        self.tets.retain(|_| {
            i += 1;
            keep[i - 1]
        });
        self.compact();
    }

    /// Drops vertices no tet uses, renumbering the rest in order.
    pub fn compact(&mut self) {
        let mut used = vec![usize::MAX; self.positions.len()];
        let mut positions = Vec::new();
        for t in &mut self.tets {
            for v in t.iter_mut() {
                if used[*v] == usize::MAX {
                    used[*v] = positions.len();
                    positions.push(self.positions[*v]);
                }
                *v = used[*v];
            }
        }
        self.positions = positions;
    }
}

/// A box of voxels, each in or out, turned into a conforming tet mesh: every cube is cut
/// into six tets along its main diagonal (Kuhn/Freudenthal), so neighbouring cubes share
/// faces exactly.
pub struct Lattice {
    pub origin: DVec3,
    pub cell: f64,
    pub dims: [usize; 3],
}

impl Lattice {
    /// Smallest lattice of cubes of edge `cell` covering [lo, hi].
    pub fn covering(lo: DVec3, hi: DVec3, cell: f64) -> Self {
        let extent = hi - lo;
        let dims = [0, 1, 2].map(|a| ((extent[a] / cell).ceil() as usize).max(1));
        Self { origin: lo, cell, dims }
    }

    pub fn cell_center(&self, c: [usize; 3]) -> DVec3 {
        self.origin + DVec3::new(c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5) * self.cell
    }

    /// Tet mesh of the cells for which `inside(cell)` is true.
    pub fn tetrahedralize(&self, inside: impl Fn([usize; 3]) -> bool) -> TetMesh {
        self.tetrahedralize_with_cells(inside).0
    }

    /// As `tetrahedralize`, also giving the lattice cell of every tet.
    pub fn tetrahedralize_with_cells(&self, inside: impl Fn([usize; 3]) -> bool) -> (TetMesh, Vec<[usize; 3]>) {
        let [nx, ny, nz] = self.dims;
        let node = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
        let mut positions = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    positions.push(self.origin + DVec3::new(i as f64, j as f64, k as f64) * self.cell);
                }
            }
        }
        // The six paths from corner (0,0,0) to (1,1,1) through the cube's edges.
        const PATHS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        let mut tets = Vec::new();
        let mut cells = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    if !inside([i, j, k]) {
                        continue;
                    }
                    for path in PATHS {
                        let mut c = [i, j, k];
                        let mut t = [node(c[0], c[1], c[2]); 4];
                        for (step, &axis) in path.iter().enumerate() {
                            c[axis] += 1;
                            t[step + 1] = node(c[0], c[1], c[2]);
                        }
                        tets.push(t);
                        cells.push([i, j, k]);
                    }
                }
            }
        }
        let mut mesh = TetMesh { positions, tets };
        mesh.orient();
        mesh.compact();
        (mesh, cells)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_hanging_on_by_an_edge_are_dropped() {
        // Cells (0,0,0) and (1,1,0) touch only along an edge: a hinge, not a solid joint.
        let lattice = Lattice { origin: DVec3::ZERO, cell: 1.0, dims: [2, 2, 1] };
        let mut mesh = lattice.tetrahedralize(|c| c == [0, 0, 0] || c == [1, 1, 0] || c == [1, 0, 0]);
        assert_eq!(mesh.tets.len(), 18);
        mesh.keep_largest_component();
        assert_eq!(mesh.tets.len(), 18, "face-connected cells must all stay");
        let mut hinge = lattice.tetrahedralize(|c| c == [0, 0, 0] || c == [1, 1, 0]);
        hinge.keep_largest_component();
        assert_eq!(hinge.tets.len(), 6, "an edge-connected cell must go");
        hinge.validate().unwrap();
    }

    #[test]
    fn lattice_tets_fill_the_cells_exactly() {
        let lattice = Lattice { origin: DVec3::ZERO, cell: 0.5, dims: [3, 2, 2] };
        let mesh = lattice.tetrahedralize(|_| true);
        mesh.validate().unwrap();
        let volume: f64 = (0..mesh.tets.len()).map(|i| mesh.volume(i)).sum();
        assert!((volume - 1.5 * 1.0 * 1.0).abs() < 1e-12);
        assert_eq!(mesh.positions.len(), 4 * 3 * 3);
    }
}
