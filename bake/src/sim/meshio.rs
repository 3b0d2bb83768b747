//! Mesh input: tet meshes from Gmsh `.msh` (ASCII 2.2 and 4.1) and TetGen `.node`/`.ele`;
//! surface meshes from OBJ (tobj) and glTF (gltf), embedded in a voxel lattice chosen by
//! generalised winding numbers (robust for open, non-watertight surfaces), with every
//! render vertex carried barycentrically by a tet.

use std::path::{Path, PathBuf};

use glam::{DMat4, DVec3};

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

/// OBJ surface (all objects, polygons triangulated).
pub fn load_obj(path: &Path) -> Result<SurfaceMesh, MeshError> {
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj(path, &options).map_err(|e| error(path, None, format!("not a readable OBJ: {e}")))?;
    let mut surface = SurfaceMesh { positions: Vec::new(), triangles: Vec::new() };
    for m in models {
        let base = surface.positions.len();
        surface.positions.extend(m.mesh.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        surface.triangles.extend(m.mesh.indices.chunks_exact(3).map(|t| [base + t[0] as usize, base + t[1] as usize, base + t[2] as usize]));
    }
    check_surface(path, surface)
}

/// glTF 2.0 (`.glb`, or `.gltf` with buffers in files beside it): every triangle
/// primitive of the default scene, with node transforms applied. (Images are never
/// decoded, so the gltf crate's heavy `import` feature stays out of the build.)
pub fn load_gltf(path: &Path) -> Result<SurfaceMesh, MeshError> {
    let gltf = gltf::Gltf::open(path).map_err(|e| error(path, None, format!("not a readable glTF: {e}")))?;
    let mut buffers = Vec::new();
    for buffer in gltf.document.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| error(path, None, "buffer refers to a missing GLB binary chunk"))?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                return Err(error(path, None, "embedded base64 buffers are not supported; export as .glb or with a separate .bin"))
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                std::fs::read(&file).map_err(|e| error(&file, None, format!("cannot read buffer: {e}")))?
            }
        };
        if data.len() < buffer.length() {
            return Err(error(path, None, format!("buffer {} has {} bytes, the file says {}", buffer.index(), data.len(), buffer.length())));
        }
        buffers.push(data);
    }
    let document = gltf.document;
    let mut surface = SurfaceMesh { positions: Vec::new(), triangles: Vec::new() };
    let scene = document.default_scene().or_else(|| document.scenes().next()).ok_or_else(|| error(path, None, "no scene"))?;
    let mut stack: Vec<(gltf::Node, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|column| column.map(f64::from)));
        let world = parent * local;
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
                let Some(positions) = reader.read_positions() else { continue };
                let base = surface.positions.len();
                surface.positions.extend(positions.map(|p| world.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))));
                let count = surface.positions.len() - base;
                let indices: Vec<usize> = match reader.read_indices() {
                    Some(i) => i.into_u32().map(|i| i as usize).collect(),
                    None => (0..count).collect(),
                };
                if let Some(&bad) = indices.iter().find(|&&i| i >= count) {
                    return Err(error(path, None, format!("mesh {} index {bad} is past its {count} vertices", mesh.index())));
                }
                surface.triangles.extend(indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
            }
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    check_surface(path, surface)
}

fn check_surface(path: &Path, surface: SurfaceMesh) -> Result<SurfaceMesh, MeshError> {
    if surface.triangles.is_empty() {
        return Err(error(path, None, "no triangles"));
    }
    if surface.positions.iter().any(|p| !p.is_finite()) {
        return Err(error(path, None, "a vertex position is not finite"));
    }
    if let Some((t, &[a, b, c])) = surface.triangles.iter().enumerate().find(|(_, &[a, b, c])| a == b || b == c || a == c) {
        return Err(error(path, None, format!("triangle {t} (vertices {a}, {b}, {c}) repeats a corner: remove this zero-area triangle")));
    }
    Ok(surface)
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
