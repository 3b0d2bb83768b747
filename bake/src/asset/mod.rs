//! An artist's render asset as it comes in (glTF 2.0 or OBJ with its MTL): primitives in
//! file order, each with its vertices in the file's order and every attribute a renderer
//! needs (normals, tangents, UV sets, colours, its material), and the materials with the
//! files their textures name. The simulation embeds its positions (`surface`); the
//! portrait keeps the rest (`render`); the glTF export puts the materials back.

mod gltf_in;
mod obj_in;

use std::path::{Path, PathBuf};

use glam::DVec3;
use quaver::sections::meta::UpAxis;

use crate::pack::render::{PrimitiveRange, RenderMesh};
use crate::sim::meshio::{MeshError, SurfaceMesh};

pub use gltf_in::load_gltf;
pub use obj_in::load_obj;

/// One triangle primitive: a vertex array and triangles indexing into it.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    /// Where it came from, for reports: `mesh "name" primitive 0`, or an OBJ group.
    pub label: String,
    /// Index into `Asset::materials`; `None` for the renderer's default material.
    pub material: Option<usize>,
    pub positions: Vec<DVec3>,
    /// Unit normals, when the file has them.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Unit xyz and a handedness w of ±1, when the file has them.
    pub tangents: Option<Vec<[f32; 4]>>,
    /// UV sets in glTF's convention (origin at the image's top left), set 0 first.
    pub texcoords: Vec<Vec<[f32; 2]>>,
    /// Linear RGBA, when the file has colours.
    pub colors: Option<Vec<[f32; 4]>>,
    /// Corners counter-clockwise seen from outside, indexing `positions`.
    pub triangles: Vec<[u32; 3]>,
}

/// What a material of the source is, enough to carry it into an export.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub definition: MaterialSource,
}

#[derive(Clone, Debug, PartialEq)]
pub enum MaterialSource {
    /// A glTF material: its JSON object as the file has it (textures by index into
    /// `Asset::gltf`'s tables).
    Gltf(serde_json::Value),
    /// An MTL material, the parts a metallic-roughness material can say.
    Mtl { base_color: [f32; 4], base_color_texture: Option<PathBuf>, roughness: f32 },
}

/// The texture tables of a glTF source, for an export that keeps its materials.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfTextures {
    pub textures: Vec<serde_json::Value>,
    pub samplers: Vec<serde_json::Value>,
    /// Each image's bytes and MIME type, read from its file, data URI or buffer view.
    pub images: Vec<(Vec<u8>, String)>,
    /// The file's `extensionsUsed` that its materials and textures may need.
    pub extensions_used: Vec<String>,
}

/// A render asset, as loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct Asset {
    pub path: PathBuf,
    /// The format's up axis (glTF: +Y by its specification; OBJ: +Y, as DCC tools
    /// export it).
    pub up: UpAxis,
    pub primitives: Vec<Primitive>,
    pub materials: Vec<Material>,
    /// Present for a glTF source.
    pub gltf: Option<GltfTextures>,
    /// What the file holds that the bake does not use (skins, animations, morph
    /// targets, lines, points), one line each, for the report.
    pub notes: Vec<String>,
}

pub(crate) fn error(path: &Path, line: Option<usize>, message: impl Into<String>) -> MeshError {
    MeshError { path: path.to_path_buf(), line, message: message.into() }
}

/// Loads a `.gltf`, `.glb` or `.obj` asset.
pub fn load(path: &Path) -> Result<Asset, MeshError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let asset = match ext.as_str() {
        "obj" => load_obj(path)?,
        "gltf" | "glb" => load_gltf(path)?,
        _ => return Err(error(path, None, "expected a .obj, .gltf or .glb file")),
    };
    asset.check()?;
    Ok(asset)
}

impl Primitive {
    pub(crate) fn new(label: String, material: Option<usize>) -> Self {
        Self { label, material, positions: Vec::new(), normals: None, tangents: None, texcoords: Vec::new(), colors: None, triangles: Vec::new() }
    }
}

impl Asset {
    /// Every render vertex and triangle, primitives concatenated, for the embedding.
    pub fn surface(&self) -> SurfaceMesh {
        let mut surface = SurfaceMesh { positions: Vec::new(), triangles: Vec::new() };
        for p in &self.primitives {
            let base = surface.positions.len();
            surface.positions.extend(&p.positions);
            surface.triangles.extend(p.triangles.iter().map(|t| t.map(|i| base + i as usize)));
        }
        surface
    }

    /// Render vertices in all.
    pub fn vertex_count(&self) -> usize {
        self.primitives.iter().map(|p| p.positions.len()).sum()
    }

    /// The attributes every primitive has, concatenated (an attribute some primitives
    /// lack is left out of all and named in `notes`), and the primitive ranges.
    pub fn render_mesh(&self) -> (RenderMesh, Vec<String>) {
        let mut notes = Vec::new();
        let mut data = RenderMesh { material_names: self.materials.iter().map(|m| m.name.clone()).collect(), ..Default::default() };
        let (mut triangle, mut vertex) = (0u32, 0u32);
        for p in &self.primitives {
            let (t, v) = (p.triangles.len() as u32, p.positions.len() as u32);
            data.primitives.push(PrimitiveRange {
                first_triangle: triangle,
                triangle_count: t,
                first_vertex: vertex,
                vertex_count: v,
                material: p.material.map(|m| m as u32),
            });
            (triangle, vertex) = (triangle + t, vertex + v);
        }
        fn gather<T: Clone>(all: &[Primitive], what: &str, get: impl Fn(&Primitive) -> Option<&Vec<T>>, notes: &mut Vec<String>) -> Option<Vec<T>> {
            let missing: Vec<&str> = all.iter().filter(|p| get(p).is_none()).map(|p| p.label.as_str()).collect();
            if missing.len() == all.len() {
                return None;
            }
            if !missing.is_empty() {
                notes.push(format!("{what} left out: {} of {} primitives have none ({})", missing.len(), all.len(), missing.join(", ")));
                return None;
            }
            Some(all.iter().flat_map(|p| get(p).cloned().unwrap_or_default()).collect())
        }
        data.normals = gather(&self.primitives, "NORMAL", |p| p.normals.as_ref(), &mut notes);
        data.tangents = gather(&self.primitives, "TANGENT", |p| p.tangents.as_ref(), &mut notes);
        data.colors = gather(&self.primitives, "COLOR_0", |p| p.colors.as_ref(), &mut notes);
        let sets = self.primitives.iter().map(|p| p.texcoords.len()).max().unwrap_or(0);
        for set in 0..sets {
            match gather(&self.primitives, &format!("TEXCOORD_{set}"), |p| p.texcoords.get(set), &mut notes) {
                Some(uv) => data.texcoords.push(uv),
                None => break,
            }
        }
        (data, notes)
    }

    /// One line per primitive (vertices, triangles, material, attributes), for reports.
    pub fn describe(&self) -> Vec<String> {
        self.primitives
            .iter()
            .map(|p| {
                let mut attributes = vec!["POSITION".to_string()];
                if p.normals.is_some() {
                    attributes.push("NORMAL".into());
                }
                if p.tangents.is_some() {
                    attributes.push("TANGENT".into());
                }
                attributes.extend((0..p.texcoords.len()).map(|s| format!("TEXCOORD_{s}")));
                if p.colors.is_some() {
                    attributes.push("COLOR_0".into());
                }
                let material = match p.material {
                    Some(m) => format!("material \"{}\"", self.materials[m].name),
                    None => "no material".into(),
                };
                format!("{}: {} vertices, {} triangles, {material}, {}", p.label, p.positions.len(), p.triangles.len(), attributes.join(" "))
            })
            .collect()
    }

    /// Every index in range, every value finite, no triangle repeating a corner.
    fn check(&self) -> Result<(), MeshError> {
        let fail = |message: String| Err(error(&self.path, None, message));
        if self.primitives.iter().all(|p| p.triangles.is_empty()) {
            return fail("no triangles".into());
        }
        for p in &self.primitives {
            let n = p.positions.len();
            if let Some((t, tri)) = p.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= n)) {
                return fail(format!("{}: triangle {t} index {} is past its {n} vertices", p.label, tri.iter().max().copied().unwrap_or(0)));
            }
            if let Some((t, &[a, b, c])) = p.triangles.iter().enumerate().find(|(_, &[a, b, c])| a == b || b == c || a == c) {
                return fail(format!("{}: triangle {t} (vertices {a}, {b}, {c}) repeats a corner: remove this zero-area triangle", p.label));
            }
            let finite = |name: &str, values: Vec<f64>| match values.iter().position(|x| !x.is_finite()) {
                Some(at) => fail(format!("{}: {name} has a value that is not finite (vertex {at})", p.label)),
                None => Ok(()),
            };
            finite("POSITION", p.positions.iter().map(|v| v.x + v.y + v.z).collect())?;
            let lens = |k: usize| n == k;
            let per_vertex = |name: &str, len: usize| if lens(len) { Ok(()) } else { fail(format!("{}: {name} has {len} values for {n} vertices", p.label)) };
            if let Some(a) = &p.normals {
                per_vertex("NORMAL", a.len())?;
                finite("NORMAL", a.iter().map(|v| v.iter().map(|&x| x as f64).sum()).collect())?;
            }
            if let Some(a) = &p.tangents {
                per_vertex("TANGENT", a.len())?;
                finite("TANGENT", a.iter().map(|v| v.iter().map(|&x| x as f64).sum()).collect())?;
            }
            for (s, a) in p.texcoords.iter().enumerate() {
                per_vertex(&format!("TEXCOORD_{s}"), a.len())?;
                finite(&format!("TEXCOORD_{s}"), a.iter().map(|v| (v[0] + v[1]) as f64).collect())?;
            }
            if let Some(a) = &p.colors {
                per_vertex("COLOR_0", a.len())?;
                finite("COLOR_0", a.iter().map(|v| v.iter().map(|&x| x as f64).sum()).collect())?;
            }
        }
        Ok(())
    }
}

/// A unit vector, or `None` for a zero or non-finite one.
pub(crate) fn unit(v: [f32; 3]) -> Option<[f32; 3]> {
    let l = (v[0] as f64).hypot(v[1] as f64).hypot(v[2] as f64);
    (l > 0.0 && l.is_finite()).then(|| v.map(|x| (x as f64 / l) as f32))
}

/// Area-weighted vertex normals of a primitive's triangles (for a primitive whose file
/// gives none while the others do). Unused vertices get +up.
pub(crate) fn computed_normals(positions: &[DVec3], triangles: &[[u32; 3]], up: DVec3) -> Vec<[f32; 3]> {
    let mut sum = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        t.iter().for_each(|&i| sum[i as usize] += n);
    }
    sum.iter().map(|n| n.try_normalize().unwrap_or(up).as_vec3().to_array()).collect()
}
