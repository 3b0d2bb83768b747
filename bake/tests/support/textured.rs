//! A textured test asset made here, never copied from elsewhere: a soft jelly column
//! (+Y up, standing on y = 0) in two primitives, the textured sides and bottom
//! (material "skin", a generated checker PNG) and the top cap (material "cap", a plain
//! colour), each with NORMAL, TANGENT, TEXCOORD_0 and COLOR_0, a UV seam down the side
//! and a hard edge at both rims. Written as a `.gltf` with its `.bin` and `.png` beside
//! it, as a `.gltf` with everything in `data:` URIs, and as an `.obj` with its `.mtl`.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use base64::Engine;

pub const RADIUS_M: f32 = 0.06;
pub const HEIGHT_M: f32 = 0.2;
const SEGMENTS: usize = 24;
const RINGS: usize = 8;

/// One primitive's vertex arrays and triangles.
#[derive(Default, Clone)]
pub struct Part {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub tangents: Vec<[f32; 4]>,
    pub uvs: Vec<[f32; 2]>,
    pub colors: Vec<[f32; 4]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Part {
    fn vertex(&mut self, p: [f32; 3], n: [f32; 3], t: [f32; 4], uv: [f32; 2]) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        self.tangents.push(t);
        self.uvs.push(uv);
        self.colors.push([0.9, 0.9 - 0.4 * p[1] / HEIGHT_M, 0.8, 1.0]);
        (self.positions.len() - 1) as u32
    }

    /// A disc at height `y` facing `facing` (±1 along y), UVs planar in x and z.
    fn disc(&mut self, y: f32, facing: f32) {
        let n = [0.0, facing, 0.0];
        // dP/du is +x; dP/dv is +z: w makes w · n × t = +z.
        let w = -facing;
        let center = self.vertex([0.0, y, 0.0], n, [1.0, 0.0, 0.0, w], [0.5, 0.5]);
        let rim: Vec<u32> = (0..SEGMENTS)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / SEGMENTS as f32;
                let (x, z) = (RADIUS_M * a.cos(), RADIUS_M * a.sin());
                self.vertex([x, y, z], n, [1.0, 0.0, 0.0, w], [0.5 + 0.5 * a.cos(), 0.5 + 0.5 * a.sin()])
            })
            .collect();
        for i in 0..SEGMENTS {
            let (a, b) = (rim[i], rim[(i + 1) % SEGMENTS]);
            self.triangles.push(if facing > 0.0 { [center, b, a] } else { [center, a, b] });
        }
    }
}

/// The two primitives: sides and bottom ("skin"), then the top ("cap").
pub fn parts() -> [Part; 2] {
    let mut skin = Part::default();
    let mut grid = vec![vec![0u32; RINGS + 1]; SEGMENTS + 1];
    for (i, column) in grid.iter_mut().enumerate() {
        // The seam's second column (u = 1) is the first's position and normal, bit for
        // bit, as a DCC tool writes a UV seam.
        let a = std::f32::consts::TAU * (i % SEGMENTS) as f32 / SEGMENTS as f32;
        for (j, slot) in column.iter_mut().enumerate() {
            let y = HEIGHT_M * j as f32 / RINGS as f32;
            let n = [a.cos(), 0.0, a.sin()];
            *slot =
                skin.vertex([RADIUS_M * a.cos(), y, RADIUS_M * a.sin()], n, [-a.sin(), 0.0, a.cos(), 1.0], [i as f32 / SEGMENTS as f32, 1.0 - y / HEIGHT_M]);
        }
    }
    for i in 0..SEGMENTS {
        for j in 0..RINGS {
            let (a, b, c, d) = (grid[i][j], grid[i][j + 1], grid[i + 1][j], grid[i + 1][j + 1]);
            skin.triangles.push([a, b, c]);
            skin.triangles.push([c, b, d]);
        }
    }
    skin.disc(0.0, -1.0);
    let mut cap = Part::default();
    cap.disc(HEIGHT_M, 1.0);
    [skin, cap]
}

/// A 64 × 64 checker with a gradient, so a flipped or shifted UV shows.
pub fn checker_png() -> Vec<u8> {
    let (w, h) = (64u32, 64u32);
    let mut pixels = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            let on = ((x / 8) + (y / 8)) % 2 == 0;
            let g = (255 * y / h) as u8;
            pixels.extend(if on { [230, g, 60] } else { [40, 90, 200 - g / 2] });
        }
    }
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.write_header().unwrap().write_image_data(&pixels).unwrap();
    }
    out
}

/// The files of the asset, written into one directory.
pub struct Files {
    pub dir: PathBuf,
    /// `.gltf` with `jelly.bin` and `checker.png` beside it.
    pub gltf: PathBuf,
    /// `.gltf` with its buffer and image in `data:` URIs.
    pub embedded: PathBuf,
    /// `.obj` with `jelly.mtl` (and the same `checker.png`).
    pub obj: PathBuf,
}

fn floats<const N: usize>(values: &[[f32; N]]) -> Vec<u8> {
    values.iter().flatten().flat_map(|v| v.to_le_bytes()).collect()
}

/// The glTF JSON of the asset with buffer and image URIs as given, and its buffer.
fn gltf_json(buffer_uri: Option<&str>, image_uri: &str) -> (serde_json::Value, Vec<u8>) {
    use serde_json::json;
    let mut bin = Vec::new();
    let (mut views, mut accessors, mut primitives) = (Vec::new(), Vec::new(), Vec::new());
    let mut push = |bytes: Vec<u8>, accessor: serde_json::Value, bin: &mut Vec<u8>| {
        views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() }));
        bin.extend(bytes);
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    for (material, part) in parts().iter().enumerate() {
        let count = part.positions.len();
        let (lo, hi) = part
            .positions
            .iter()
            .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| (std::array::from_fn(|a| lo[a].min(p[a])), std::array::from_fn(|a| hi[a].max(p[a]))));
        let position = push(floats(&part.positions), json!({ "componentType": 5126, "count": count, "type": "VEC3", "min": lo, "max": hi }), &mut bin);
        let normal = push(floats(&part.normals), json!({ "componentType": 5126, "count": count, "type": "VEC3" }), &mut bin);
        let tangent = push(floats(&part.tangents), json!({ "componentType": 5126, "count": count, "type": "VEC4" }), &mut bin);
        let uv = push(floats(&part.uvs), json!({ "componentType": 5126, "count": count, "type": "VEC2" }), &mut bin);
        let color = push(floats(&part.colors), json!({ "componentType": 5126, "count": count, "type": "VEC4" }), &mut bin);
        let indices: Vec<u8> = part.triangles.iter().flatten().flat_map(|&i| (i as u16).to_le_bytes()).collect();
        let index = push(indices, json!({ "componentType": 5123, "count": 3 * part.triangles.len(), "type": "SCALAR" }), &mut bin);
        primitives.push(json!({
            "attributes": { "POSITION": position, "NORMAL": normal, "TANGENT": tangent, "TEXCOORD_0": uv, "COLOR_0": color },
            "indices": index,
            "material": material,
        }));
    }
    let mut buffer = json!({ "byteLength": bin.len() });
    if let Some(uri) = buffer_uri {
        buffer["uri"] = json!(uri);
    }
    let json = json!({
        "asset": { "version": "2.0", "generator": "quaver tests (support/textured.rs)" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "name": "jelly", "mesh": 0 }],
        "meshes": [{ "name": "jelly", "primitives": primitives }],
        "materials": [
            { "name": "skin", "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 }, "metallicFactor": 0.0, "roughnessFactor": 0.6 } },
            { "name": "cap", "pbrMetallicRoughness": { "baseColorFactor": [0.9, 0.3, 0.3, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.4 } }
        ],
        "textures": [{ "sampler": 0, "source": 0 }],
        "samplers": [{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }],
        "images": [{ "uri": image_uri, "mimeType": "image/png" }],
        "buffers": [buffer],
        "bufferViews": views,
        "accessors": accessors,
    });
    (json, bin)
}

/// Writes every form of the asset into `dir`.
pub fn write(dir: &Path) -> Files {
    std::fs::create_dir_all(dir).unwrap();
    let png = checker_png();
    std::fs::write(dir.join("checker.png"), &png).unwrap();
    let (json, bin) = gltf_json(Some("jelly.bin"), "checker.png");
    std::fs::write(dir.join("jelly.bin"), &bin).unwrap();
    std::fs::write(dir.join("jelly.gltf"), serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    let b64 = base64::engine::general_purpose::STANDARD;
    let (json, bin) = gltf_json(None, &format!("data:image/png;base64,{}", b64.encode(&png)));
    let mut embedded = json;
    embedded["buffers"][0]["uri"] = serde_json::json!(format!("data:application/octet-stream;base64,{}", b64.encode(&bin)));
    std::fs::write(dir.join("jelly-embedded.gltf"), serde_json::to_vec(&embedded).unwrap()).unwrap();
    // OBJ: one v/vt/vn per vertex of the glTF, faces by material.
    let mut obj = String::from("# quaver tests: the jelly column\nmtllib jelly.mtl\n");
    let mut base = 0;
    let parts = parts();
    for part in &parts {
        for ((p, n), uv) in part.positions.iter().zip(&part.normals).zip(&part.uvs) {
            obj += &format!("v {} {} {}\nvn {} {} {}\nvt {} {}\n", p[0], p[1], p[2], n[0], n[1], n[2], uv[0], 1.0 - uv[1]);
        }
    }
    for (part, name) in parts.iter().zip(["skin", "cap"]) {
        obj += &format!("usemtl {name}\n");
        for t in &part.triangles {
            let c = t.map(|i| base + i + 1);
            obj += &format!("f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", c[0], c[1], c[2]);
        }
        base += part.positions.len() as u32;
    }
    std::fs::write(dir.join("jelly.obj"), obj).unwrap();
    std::fs::write(dir.join("jelly.mtl"), "newmtl skin\nKd 1 1 1\nNs 200\nmap_Kd checker.png\n\nnewmtl cap\nKd 0.9 0.3 0.3\nNs 400\n").unwrap();
    Files { dir: dir.to_path_buf(), gltf: dir.join("jelly.gltf"), embedded: dir.join("jelly-embedded.gltf"), obj: dir.join("jelly.obj") }
}

/// A scene for the asset at `mesh` (a path relative to the scene's directory): soft
/// (E = 3·10⁴ Pa), clamped at its base, pushed at the top and shoved sideways, small
/// enough to bake in seconds.
pub fn scene(mesh: &str) -> String {
    format!(
        r#"[mesh]
kind = "surface"
path = "{mesh}"
cell_m = 0.025

[material]
youngs_modulus_pa = 3.0e4
poisson_ratio = 0.4
density_kg_m3 = 1000.0
mass_damping_per_s = 1.0

[simulation]
dt_s = 0.02

[[fixed]]
shape = "box"
min = [-1.0, -1.0, -1.0]
max = [1.0, 0.015, 1.0]

[[excitations]]
name = "push"
region = {{ shape = "box", min = [-1.0, 0.12, -1.0], max = [1.0, 1.0, 1.0] }}
delta_velocity_m_s = [0.8, 0.0, 0.0]
duration_s = 0.8

[[excitations]]
name = "shove"
region = {{ shape = "all" }}
delta_velocity_m_s = [0.0, 0.0, 0.5]
duration_s = 0.8

[sampling]
walks = 2
hits_per_walk = 2
continuation_s = 0.4
max_chain = 4
tuning_scripts = 0
"#
    )
}
