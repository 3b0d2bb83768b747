//! OBJ import with its MTL: `v` (with an optional RGB colour), `vt`, `vn`, `f` (polygons
//! split into fans, negative indices counted back), `usemtl` and `mtllib`.
//!
//! Render vertices: one primitive per material, in the order of each material's first
//! `usemtl` (faces before any `usemtl` form a first primitive without material). A
//! primitive's vertices are the distinct `v/vt/vn` corners of its faces in the order
//! they first appear in the file; its triangles keep the file's order. UVs are stored in
//! glTF's convention: (u, 1 − v).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::DVec3;
use quaver::sections::meta::UpAxis;

use super::{computed_normals, error, unit, Asset, Material, MaterialSource, Primitive};
use crate::sim::meshio::MeshError;

/// A face corner: 0-based indices of its `v`, `vt` and `vn`.
type Corner = (usize, Option<usize>, Option<usize>);

/// One primitive being gathered: its corners' vertex numbers and triangles.
struct Group {
    material: Option<String>,
    vertex_of: HashMap<Corner, u32>,
    corners: Vec<Corner>,
    triangles: Vec<[u32; 3]>,
    /// The first line of a face with a corner lacking `vt` (`vn`).
    missing_uv: Option<usize>,
    missing_normal: Option<usize>,
}

impl Group {
    fn new(material: Option<String>) -> Self {
        Self { material, vertex_of: HashMap::new(), corners: Vec::new(), triangles: Vec::new(), missing_uv: None, missing_normal: None }
    }

    fn vertex(&mut self, corner: Corner) -> u32 {
        let next = self.corners.len() as u32;
        *self.vertex_of.entry(corner).or_insert_with(|| {
            self.corners.push(corner);
            next
        })
    }
}

/// An index of an OBJ statement: 1-based, or negative from the end of those so far.
fn index(path: &Path, line: usize, token: &str, count: usize, what: &str) -> Result<usize, MeshError> {
    let i: i64 = token.parse().map_err(|_| error(path, Some(line), format!("{what} index '{token}' is not a number")))?;
    let at = if i > 0 { i - 1 } else { count as i64 + i };
    if i == 0 || at < 0 || at as usize >= count {
        return Err(error(path, Some(line), format!("{what} index {i} refers to none of the {count} {what}s defined before it")));
    }
    Ok(at as usize)
}

fn floats(path: &Path, line: usize, tokens: &[&str], what: &str) -> Result<Vec<f64>, MeshError> {
    tokens
        .iter()
        .map(|t| match t.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(error(path, Some(line), format!("{what} value '{t}' is not finite"))),
            Err(_) => Err(error(path, Some(line), format!("{what} value '{t}' is not a number"))),
        })
        .collect()
}

/// Loads an OBJ asset and the MTL files it names.
pub fn load_obj(path: &Path) -> Result<Asset, MeshError> {
    let text = std::fs::read_to_string(path).map_err(|e| error(path, None, format!("cannot read: {e}")))?;
    let (mut v, mut colors, mut vt, mut vn) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut groups: Vec<Group> = vec![Group::new(None)];
    let mut current = 0;
    let mut materials: Vec<Material> = Vec::new();
    let mut notes = Vec::new();
    let mut skipped: HashMap<&str, usize> = HashMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        let mut tokens = content.split_whitespace();
        let Some(keyword) = tokens.next() else { continue };
        let args: Vec<&str> = tokens.collect();
        match keyword {
            "v" => {
                let x = floats(path, line, &args, "vertex")?;
                if x.len() < 3 {
                    return Err(error(path, Some(line), "a vertex needs x, y and z"));
                }
                v.push(DVec3::new(x[0], x[1], x[2]));
                colors.push((x.len() == 6).then(|| [x[3] as f32, x[4] as f32, x[5] as f32, 1.0]));
            }
            "vt" => {
                let x = floats(path, line, &args, "texture coordinate")?;
                let u = *x.first().ok_or_else(|| error(path, Some(line), "a texture coordinate needs u"))?;
                vt.push([u as f32, (1.0 - x.get(1).copied().unwrap_or(0.0)) as f32]);
            }
            "vn" => {
                let x = floats(path, line, &args, "normal")?;
                if x.len() != 3 {
                    return Err(error(path, Some(line), "a normal needs x, y and z"));
                }
                vn.push(unit([x[0] as f32, x[1] as f32, x[2] as f32]).ok_or_else(|| error(path, Some(line), "a normal of zero length"))?);
            }
            "f" => {
                if args.len() < 3 {
                    return Err(error(path, Some(line), format!("a face needs 3 corners, this one has {}", args.len())));
                }
                let mut corners = Vec::with_capacity(args.len());
                for token in &args {
                    let mut parts = token.split('/');
                    let p = index(path, line, parts.next().unwrap_or(""), v.len(), "vertex")?;
                    let t = match parts.next() {
                        Some(s) if !s.is_empty() => Some(index(path, line, s, vt.len(), "texture coordinate")?),
                        _ => None,
                    };
                    let n = match parts.next() {
                        Some(s) if !s.is_empty() => Some(index(path, line, s, vn.len(), "normal")?),
                        _ => None,
                    };
                    corners.push((p, t, n));
                }
                let group = &mut groups[current];
                for c in &corners {
                    if c.1.is_none() {
                        group.missing_uv.get_or_insert(line);
                    }
                    if c.2.is_none() {
                        group.missing_normal.get_or_insert(line);
                    }
                }
                let vertices: Vec<u32> = corners.into_iter().map(|c| group.vertex(c)).collect();
                for k in 1..vertices.len() - 1 {
                    let t = [vertices[0], vertices[k], vertices[k + 1]];
                    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                        return Err(error(path, Some(line), "a face repeats a corner: remove this zero-area triangle"));
                    }
                    group.triangles.push(t);
                }
            }
            "usemtl" => {
                let name = args.join(" ");
                current = match groups.iter().position(|g| g.material.as_deref() == Some(name.as_str())) {
                    Some(g) => g,
                    None => {
                        groups.push(Group::new(Some(name)));
                        groups.len() - 1
                    }
                };
            }
            "mtllib" => {
                for file in &args {
                    let mtl = path.parent().unwrap_or(Path::new(".")).join(file);
                    for m in load_mtl(&mtl)? {
                        if !materials.iter().any(|o| o.name == m.name) {
                            materials.push(m);
                        }
                    }
                }
            }
            "o" | "g" | "s" => {}
            "l" | "p" | "curv" | "curv2" | "surf" | "vp" | "cstype" => *skipped.entry(keyword).or_default() += 1,
            _ => {}
        }
    }
    for (keyword, count) in {
        let mut s: Vec<_> = skipped.into_iter().collect();
        s.sort();
        s
    } {
        notes.push(format!("{count} '{keyword}' statement(s) left out (only faces are baked)"));
    }
    let mut primitives = Vec::new();
    for group in groups.into_iter().filter(|g| !g.triangles.is_empty()) {
        let label = match &group.material {
            Some(name) => format!("usemtl {name}"),
            None => "faces without usemtl".to_string(),
        };
        let material = group.material.as_ref().map(|name| match materials.iter().position(|m| &m.name == name) {
            Some(m) => m,
            None => {
                notes.push(format!("{label}: no MTL defines material \"{name}\"; it is kept with a default look"));
                materials.push(Material {
                    name: name.clone(),
                    definition: MaterialSource::Mtl { base_color: [0.8, 0.8, 0.8, 1.0], base_color_texture: None, roughness: 0.5 },
                });
                materials.len() - 1
            }
        });
        let mut p = Primitive::new(label.clone(), material);
        p.positions = group.corners.iter().map(|c| v[c.0]).collect();
        p.triangles = group.triangles;
        let has_uv = group.corners.iter().any(|c| c.1.is_some());
        if has_uv {
            if let Some(line) = group.missing_uv {
                notes.push(format!("{label}: some corners have no vt (first at line {line}); they get UV (0, 0)"));
            }
            p.texcoords.push(group.corners.iter().map(|c| c.1.map_or([0.0, 1.0], |t| vt[t])).collect());
        }
        if group.corners.iter().any(|c| c.2.is_some()) {
            let computed = computed_normals(&p.positions, &p.triangles, DVec3::Y);
            if let Some(line) = group.missing_normal {
                notes.push(format!("{label}: some corners have no vn (first at line {line}); they get the normal of their triangles"));
            }
            p.normals = Some(group.corners.iter().zip(computed).map(|(c, n)| c.2.map_or(n, |k| vn[k])).collect());
        }
        if group.corners.iter().all(|c| colors[c.0].is_some()) {
            p.colors = Some(group.corners.iter().map(|c| colors[c.0].unwrap_or([1.0; 4])).collect());
        }
        primitives.push(p);
    }
    Ok(Asset { path: path.to_path_buf(), up: UpAxis::PosY, primitives, materials, gltf: None, notes })
}

/// The materials of an MTL file: `newmtl`, `Kd`, `d` (or `Tr`), `Ns` and `map_Kd`. A
/// texture file that is not there is an error naming it.
fn load_mtl(path: &Path) -> Result<Vec<Material>, MeshError> {
    let text = std::fs::read_to_string(path).map_err(|e| error(path, None, format!("cannot read the MTL file: {e}")))?;
    let mut out: Vec<Material> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        let mut tokens = content.split_whitespace();
        let Some(keyword) = tokens.next() else { continue };
        let args: Vec<&str> = tokens.collect();
        if keyword == "newmtl" {
            out.push(Material {
                name: args.join(" "),
                definition: MaterialSource::Mtl { base_color: [0.8, 0.8, 0.8, 1.0], base_color_texture: None, roughness: 0.5 },
            });
            continue;
        }
        let Some(Material { definition: MaterialSource::Mtl { base_color, base_color_texture, roughness }, .. }) = out.last_mut() else {
            continue;
        };
        match keyword {
            "Kd" => {
                let x = floats(path, line, &args, "Kd")?;
                if x.len() < 3 {
                    return Err(error(path, Some(line), "Kd needs r, g and b"));
                }
                base_color[..3].copy_from_slice(&[x[0] as f32, x[1] as f32, x[2] as f32]);
            }
            "d" => base_color[3] = *floats(path, line, &args, "d")?.first().ok_or_else(|| error(path, Some(line), "d needs a value"))? as f32,
            "Tr" => base_color[3] = 1.0 - *floats(path, line, &args, "Tr")?.first().ok_or_else(|| error(path, Some(line), "Tr needs a value"))? as f32,
            // Blinn-Phong exponent to roughness, as Blender's MTL importer maps it.
            "Ns" => {
                let ns = *floats(path, line, &args, "Ns")?.first().ok_or_else(|| error(path, Some(line), "Ns needs a value"))?;
                *roughness = (1.0 - (ns.clamp(0.0, 1000.0) / 1000.0).sqrt()) as f32;
            }
            "map_Kd" => {
                // Options (-s, -o, ...) come first; the file name is the last token.
                let name = args.last().ok_or_else(|| error(path, Some(line), "map_Kd needs a file name"))?;
                let file: PathBuf = path.parent().unwrap_or(Path::new(".")).join(name);
                if !file.is_file() {
                    return Err(error(&file, None, format!("the texture named by map_Kd at {}:{line} is not there", path.display())));
                }
                *base_color_texture = Some(file);
            }
            _ => {}
        }
    }
    Ok(out)
}
