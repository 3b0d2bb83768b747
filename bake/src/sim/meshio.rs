//! Mesh input: tet meshes from Gmsh `.msh` (ASCII 2.2 and 4.1) and TetGen `.node`/`.ele`;
//! surfaces (render assets, read by `crate::asset`) embedded in a voxel lattice chosen by
//! generalised winding numbers (robust for open, non-watertight surfaces), with every
//! render vertex carried barycentrically by a tet.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::mesh::{Lattice, TetMesh};

/// A mesh file that could not be read: the file, the line (when known) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshError {
    pub path: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.path.display(), self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for MeshError {}

fn error(path: &Path, line: Option<usize>, message: impl Into<String>) -> MeshError {
    MeshError { path: path.to_path_buf(), line, message: message.into() }
}

/// A triangle surface (render mesh).
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[usize; 3]>,
}

/// Each render vertex as barycentric weights on the four corners of one tet:
/// p = Σ wᵢ x_cᵢ.
#[derive(Clone, Debug, PartialEq)]
pub struct Embedding {
    /// Simulation-vertex indices of each render vertex's tet.
    pub corners: Vec<[usize; 4]>,
    pub weights: Vec<[f64; 4]>,
}

impl Embedding {
    /// Render-vertex positions from simulation-vertex positions.
    pub fn apply(&self, x: &[DVec3]) -> Vec<DVec3> {
        self.corners.iter().zip(&self.weights).map(|(c, w)| c.iter().zip(w).map(|(&v, &wi)| x[v] * wi).sum()).collect()
    }

    /// The same map applied to a field of 3 values per simulation vertex (a mode).
    pub fn apply_field(&self, field: &[f64], axis: usize, render_vertex: usize) -> f64 {
        self.corners[render_vertex].iter().zip(&self.weights[render_vertex]).map(|(&v, wi)| wi * field[3 * v + axis]).sum()
    }
}

/// Whitespace-separated lines with their 1-based numbers, skipping blanks and `#` comments.
fn lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.split('#').next().unwrap_or("").trim();
        (!l.is_empty()).then(|| (i + 1, l.split_whitespace().collect()))
    })
}

fn read(path: &Path) -> Result<String, MeshError> {
    std::fs::read_to_string(path).map_err(|e| error(path, None, format!("cannot read: {e}")))
}

fn number<T: std::str::FromStr>(path: &Path, line: usize, token: Option<&&str>, what: &str) -> Result<T, MeshError> {
    let token = token.ok_or_else(|| error(path, Some(line), format!("missing {what}")))?;
    token.parse().map_err(|_| error(path, Some(line), format!("{what} '{token}' is not a number")))
}

fn finish(path: &Path, positions: Vec<DVec3>, tets: Vec<[usize; 4]>) -> Result<TetMesh, MeshError> {
    if tets.is_empty() {
        return Err(error(path, None, "no tetrahedra in file"));
    }
    let mut mesh = TetMesh { positions, tets };
    mesh.orient();
    mesh.compact();
    mesh.validate().map_err(|e| error(path, None, e))?;
    Ok(mesh)
}

/// The four node tags at the start of `tokens`, as vertex indices.
fn tet_nodes(path: &Path, line: usize, tokens: &[&str], ids: &std::collections::HashMap<usize, usize>) -> Result<[usize; 4], MeshError> {
    let mut tet = [0; 4];
    for (j, slot) in tet.iter_mut().enumerate() {
        let id: usize = number(path, line, tokens.get(j), "node of tetrahedron")?;
        *slot = *ids.get(&id).ok_or_else(|| error(path, Some(line), format!("element refers to unknown node {id}")))?;
    }
    Ok(tet)
}

/// Gmsh `.msh`, ASCII format 2.2 or 4.1; 4-node tetrahedra (type 4) are kept.
pub fn load_msh(path: &Path) -> Result<TetMesh, MeshError> {
    let text = read(path)?;
    let all: Vec<(usize, Vec<&str>)> = lines(&text).collect();
    let section = |name: &str| all.iter().position(|(_, t)| t.first() == Some(&name));
    let format_at = section("$MeshFormat").ok_or_else(|| error(path, None, "no $MeshFormat section: not a Gmsh file"))?;
    let (fline, ftoks) = all.get(format_at + 1).ok_or_else(|| error(path, None, "truncated $MeshFormat"))?;
    let version: f64 = number(path, *fline, ftoks.first(), "format version")?;
    if ftoks.get(1) != Some(&"0") {
        return Err(error(path, Some(*fline), "binary .msh is not supported; export as ASCII"));
    }
    let nodes_at = section("$Nodes").ok_or_else(|| error(path, None, "no $Nodes section"))?;
    let elements_at = section("$Elements").ok_or_else(|| error(path, None, "no $Elements section"))?;
    let mut ids = std::collections::HashMap::new();
    let mut positions = Vec::new();
    let mut tets = Vec::new();
    let get = |i: usize| all.get(i).ok_or_else(|| error(path, None, "file ends inside a section"));
    if (2.0..3.0).contains(&version) {
        let (l, t) = get(nodes_at + 1)?;
        let n: usize = number(path, *l, t.first(), "node count")?;
        for k in 0..n {
            let (l, t) = get(nodes_at + 2 + k)?;
            let id: usize = number(path, *l, t.first(), "node id")?;
            let p = DVec3::new(number(path, *l, t.get(1), "x")?, number(path, *l, t.get(2), "y")?, number(path, *l, t.get(3), "z")?);
            ids.insert(id, positions.len());
            positions.push(p);
        }
        let (l, t) = get(elements_at + 1)?;
        let n: usize = number(path, *l, t.first(), "element count")?;
        for k in 0..n {
            let (l, t) = get(elements_at + 2 + k)?;
            let kind: usize = number(path, *l, t.get(1), "element type")?;
            let tags: usize = number(path, *l, t.get(2), "tag count")?;
            if kind == 4 {
                tets.push(tet_nodes(path, *l, &t[(3 + tags).min(t.len())..], &ids)?);
            }
        }
    } else if (4.0..5.0).contains(&version) {
        let (l, t) = get(nodes_at + 1)?;
        let blocks: usize = number(path, *l, t.first(), "entity block count")?;
        let mut at = nodes_at + 2;
        for _ in 0..blocks {
            let (l, t) = get(at)?;
            let count: usize = number(path, *l, t.get(3), "nodes in block")?;
            let tags: Vec<usize> = (0..count).map(|k| get(at + 1 + k).and_then(|(l, t)| number(path, *l, t.first(), "node tag"))).collect::<Result<_, _>>()?;
            for (k, id) in tags.into_iter().enumerate() {
                let (l, t) = get(at + 1 + count + k)?;
                let p = DVec3::new(number(path, *l, t.first(), "x")?, number(path, *l, t.get(1), "y")?, number(path, *l, t.get(2), "z")?);
                ids.insert(id, positions.len());
                positions.push(p);
            }
            at += 1 + 2 * count;
        }
        let (l, t) = get(elements_at + 1)?;
        let blocks: usize = number(path, *l, t.first(), "entity block count")?;
        let mut at = elements_at + 2;
        for _ in 0..blocks {
            let (l, t) = get(at)?;
            let kind: usize = number(path, *l, t.get(2), "element type")?;
            let count: usize = number(path, *l, t.get(3), "elements in block")?;
            for k in 0..count {
                let (l, t) = get(at + 1 + k)?;
                if kind == 4 {
                    tets.push(tet_nodes(path, *l, &t[1.min(t.len())..], &ids)?);
                }
            }
            at += 1 + count;
        }
    } else {
        return Err(error(path, Some(*fline), format!("unsupported .msh version {version} (2.2 and 4.1 are read)")));
    }
    finish(path, positions, tets)
}

/// TetGen `X.node` and its sibling `X.ele` (0- or 1-based indices).
pub fn load_tetgen(node_path: &Path) -> Result<TetMesh, MeshError> {
    let ele_path = node_path.with_extension("ele");
    let node_text = read(node_path)?;
    let ele_text = read(&ele_path)?;
    let mut node_lines = lines(&node_text);
    let (l, header) = node_lines.next().ok_or_else(|| error(node_path, None, "empty file"))?;
    let n: usize = number(node_path, l, header.first(), "node count")?;
    let dim: usize = number(node_path, l, header.get(1), "dimension")?;
    if dim != 3 {
        return Err(error(node_path, Some(l), format!("dimension is {dim}, expected 3")));
    }
    let mut first_index = None;
    let mut positions = Vec::with_capacity(n);
    for _ in 0..n {
        let (l, t) = node_lines.next().ok_or_else(|| error(node_path, None, format!("file ends after {} of {n} nodes", positions.len())))?;
        let id: usize = number(node_path, l, t.first(), "node index")?;
        let base = *first_index.get_or_insert(id);
        if id != base + positions.len() {
            return Err(error(node_path, Some(l), format!("node index {id} out of sequence")));
        }
        positions.push(DVec3::new(number(node_path, l, t.get(1), "x")?, number(node_path, l, t.get(2), "y")?, number(node_path, l, t.get(3), "z")?));
    }
    let base = first_index.unwrap_or(0);
    let mut ele_lines = lines(&ele_text);
    let (l, header) = ele_lines.next().ok_or_else(|| error(&ele_path, None, "empty file"))?;
    let count: usize = number(&ele_path, l, header.first(), "tetrahedron count")?;
    let per: usize = number(&ele_path, l, header.get(1), "nodes per tetrahedron")?;
    if per != 4 {
        return Err(error(&ele_path, Some(l), format!("{per} nodes per tetrahedron; only linear (4-node) tets are supported")));
    }
    let mut tets = Vec::with_capacity(count);
    for _ in 0..count {
        let (l, t) = ele_lines.next().ok_or_else(|| error(&ele_path, None, format!("file ends after {} of {count} tetrahedra", tets.len())))?;
        let mut tet = [0; 4];
        for (j, slot) in tet.iter_mut().enumerate() {
            let id: usize = number(&ele_path, l, t.get(1 + j), "vertex index")?;
            *slot = id
                .checked_sub(base)
                .filter(|&v| v < n)
                .ok_or_else(|| error(&ele_path, Some(l), format!("vertex index {id} is not a node of {}", node_path.display())))?;
        }
        tets.push(tet);
    }
    finish(node_path, positions, tets)
}

/// Generalised winding number of `surface` at `p` (Jacobson et al. 2013): the sum of the
/// signed solid angles of its triangles over 4π. ≈1 inside, ≈0 outside, and a smooth
/// in-between near holes, so open surfaces still have a usable inside.
pub fn winding_number(surface: &SurfaceMesh, p: &DVec3) -> f64 {
    let mut total = 0.0;
    for t in &surface.triangles {
        let a = surface.positions[t[0]] - p;
        let b = surface.positions[t[1]] - p;
        let c = surface.positions[t[2]] - p;
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        // Van Oosterom–Strackee solid angle.
        let numerator = a.dot(b.cross(c));
        let denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        total += 2.0 * numerator.atan2(denominator);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// A tet lattice of cell edge `cell_m` around `surface`: cells whose centre has winding
/// number ≥ ½, plus every cell holding a render vertex (so each is carried by a tet).
pub fn embed_surface(surface: &SurfaceMesh, cell_m: f64) -> Result<(TetMesh, Embedding), String> {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in &surface.positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let lo = lo - DVec3::splat(0.5 * cell_m);
    let lattice = Lattice::covering(lo, hi + DVec3::splat(0.5 * cell_m), cell_m);
    let [nx, ny, nz] = lattice.dims;
    if nx * ny * nz > 4_000_000 {
        return Err(format!("cell size {cell_m} m makes {} lattice cells; use a larger cell", nx * ny * nz));
    }
    let cell_of = |p: &DVec3| -> [usize; 3] {
        let c = (p - lattice.origin) / cell_m;
        [0, 1, 2].map(|a| (c[a].floor().max(0.0) as usize).min(lattice.dims[a] - 1))
    };
    let index = |c: [usize; 3]| c[0] + nx * (c[1] + ny * c[2]);
    let mut inside = vec![false; nx * ny * nz];
    for p in &surface.positions {
        inside[index(cell_of(p))] = true;
    }
    use rayon::prelude::*;
    let winding: Vec<bool> = (0..nx * ny * nz)
        .into_par_iter()
        .map(|i| {
            let c = [i % nx, (i / nx) % ny, i / (nx * ny)];
            winding_number(surface, &lattice.cell_center(c)) >= 0.5
        })
        .collect();
    for (flag, w) in inside.iter_mut().zip(winding) {
        *flag |= w;
    }
    let (mesh, tet_cells) = lattice.tetrahedralize_with_cells(|c| inside[index(c)]);
    let mut by_cell: std::collections::HashMap<[usize; 3], Vec<usize>> = std::collections::HashMap::new();
    for (t, c) in tet_cells.iter().enumerate() {
        by_cell.entry(*c).or_default().push(t);
    }
    let mut embedding = Embedding { corners: Vec::new(), weights: Vec::new() };
    for p in &surface.positions {
        let candidates = by_cell.get(&cell_of(p)).ok_or("a render vertex fell outside the lattice")?;
        // The tet that contains p best (largest smallest barycentric weight).
        let (tet, weights) =
            candidates.iter().map(|&t| (t, barycentric(&mesh, t, p))).max_by(|a, b| min4(&a.1).total_cmp(&min4(&b.1))).ok_or("empty lattice cell")?;
        embedding.corners.push(mesh.tets[tet]);
        embedding.weights.push(weights);
    }
    Ok((mesh, embedding))
}

fn min4(w: &[f64; 4]) -> f64 {
    w.iter().copied().fold(f64::INFINITY, f64::min)
}

fn barycentric(mesh: &TetMesh, t: usize, p: &DVec3) -> [f64; 4] {
    let v = mesh.tets[t].map(|i| mesh.positions[i]);
    let m = glam::DMat3::from_cols(v[1] - v[0], v[2] - v[0], v[3] - v[0]);
    let l = if m.determinant() != 0.0 { m.inverse() * (*p - v[0]) } else { DVec3::ZERO };
    [1.0 - l.x - l.y - l.z, l.x, l.y, l.z]
}
