//! glTF 2.0 import (`.glb`, or `.gltf` with buffers and images in files beside it or in
//! `data:` URIs): the default scene's nodes depth first in the order they are listed,
//! each node's mesh's triangle primitives in order, vertex order kept, node transforms
//! applied (normals by the inverse transpose, winding reversed under a mirroring one).

use std::path::{Path, PathBuf};

use base64::Engine;
use glam::{DMat3, DMat4, DVec3};
use quaver::sections::meta::UpAxis;

use super::{error, unit, Asset, GltfTextures, Material, MaterialSource, Primitive};
use crate::sim::meshio::MeshError;

/// The bytes of a `data:` URI with base64 content.
fn data_uri(path: &Path, uri: &str, what: &str) -> Result<Vec<u8>, MeshError> {
    let Some((head, body)) = uri.split_once(',') else { return Err(error(path, None, format!("{what}: a data URI without a ',' before its data"))) };
    if !head.ends_with(";base64") {
        return Err(error(path, None, format!("{what}: only base64 data URIs are read")));
    }
    base64::engine::general_purpose::STANDARD.decode(body).map_err(|e| error(path, None, format!("{what}: its data URI is not valid base64: {e}")))
}

/// A relative URI's file beside the glTF (percent-escapes decoded).
fn beside(path: &Path, uri: &str) -> PathBuf {
    let mut decoded = Vec::with_capacity(uri.len());
    let bytes = uri.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if let (b'%', Some(hi), Some(lo)) = (bytes[i], bytes.get(i + 1).copied().and_then(hex), bytes.get(i + 2).copied().and_then(hex)) {
            decoded.push((hi * 16 + lo) as u8);
            i += 3;
        } else {
            decoded.push(bytes[i]);
            i += 1;
        }
    }
    path.parent().unwrap_or(Path::new(".")).join(String::from_utf8_lossy(&decoded).as_ref())
}

fn read_file(file: &Path, what: &str) -> Result<Vec<u8>, MeshError> {
    std::fs::read(file).map_err(|e| error(file, None, format!("cannot read {what}: {e}")))
}

/// Loads a glTF asset. Images are read (for the export) but never decoded.
pub fn load_gltf(path: &Path) -> Result<Asset, MeshError> {
    let bytes = read_file(path, "the glTF file")?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| error(path, None, format!("not a readable glTF: {e}")))?;
    let mut buffers = Vec::new();
    for buffer in gltf.document.buffers() {
        let what = format!("buffer {}", buffer.index());
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => {
                gltf.blob.clone().ok_or_else(|| error(path, None, format!("{what} refers to a GLB binary chunk the file does not have")))?
            }
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => data_uri(path, uri, &what)?,
            gltf::buffer::Source::Uri(uri) => read_file(&beside(path, uri), &what)?,
        };
        if data.len() < buffer.length() {
            return Err(error(path, None, format!("{what} has {} bytes, the file says {}", data.len(), buffer.length())));
        }
        buffers.push(data);
    }
    let document = &gltf.document;
    let mut notes = Vec::new();
    let images = document
        .images()
        .map(|image| {
            let what = format!("image {}", image.index());
            match image.source() {
                gltf::image::Source::View { view, mime_type } => {
                    let data = &buffers[view.buffer().index()];
                    Ok((data[view.offset()..view.offset() + view.length()].to_vec(), mime_type.to_string()))
                }
                gltf::image::Source::Uri { uri, mime_type } => {
                    let (data, guess) = if uri.starts_with("data:") {
                        let mime = uri.trim_start_matches("data:").split([';', ',']).next().unwrap_or("").to_string();
                        (data_uri(path, uri, &what)?, mime)
                    } else {
                        let file = beside(path, uri);
                        let data = read_file(&file, &format!("{what} (a texture)"))?;
                        let mime = if uri.to_ascii_lowercase().ends_with(".png") { "image/png" } else { "image/jpeg" };
                        (data, mime.to_string())
                    };
                    Ok((data, mime_type.map(str::to_string).unwrap_or(guess)))
                }
            }
        })
        .collect::<Result<Vec<_>, MeshError>>()?;
    // The materials and texture tables as the file writes them (extensions and extras
    // included), to carry into an export verbatim.
    let raw: serde_json::Value = {
        let text = if bytes.starts_with(b"glTF") { gltf::Glb::from_slice(&bytes).map(|g| g.json.into_owned()).unwrap_or_default() } else { bytes.clone() };
        serde_json::from_slice(&text).map_err(|e| error(path, None, format!("not readable JSON: {e}")))?
    };
    let table = |key: &str| raw.get(key).and_then(|v| v.as_array()).cloned().unwrap_or_default();
    let materials = table("materials")
        .into_iter()
        .enumerate()
        .map(|(i, m)| Material {
            name: m.get("name").and_then(|n| n.as_str()).map_or_else(|| format!("material {i}"), str::to_string),
            definition: MaterialSource::Gltf(m),
        })
        .collect();
    let textures = GltfTextures {
        textures: table("textures"),
        samplers: table("samplers"),
        images,
        extensions_used: table("extensionsUsed").into_iter().filter_map(|e| e.as_str().map(str::to_string)).collect(),
    };
    if document.animations().len() > 0 {
        notes.push(format!("{} animation(s) left out: the bake simulates the mesh in its rest pose", document.animations().len()));
    }
    let scene = document.default_scene().or_else(|| document.scenes().next()).ok_or_else(|| error(path, None, "no scene"))?;
    let mut primitives = Vec::new();
    fn visit<'a>(node: gltf::Node<'a>, parent: DMat4, out: &mut Vec<(gltf::Node<'a>, DMat4)>) {
        let world = parent * DMat4::from_cols_array_2d(&node.transform().matrix().map(|column| column.map(f64::from)));
        out.push((node.clone(), world));
        node.children().for_each(|c| visit(c, world, out));
    }
    let mut nodes = Vec::new();
    scene.nodes().for_each(|n| visit(n, DMat4::IDENTITY, &mut nodes));
    for (node, world) in nodes {
        let Some(mesh) = node.mesh() else { continue };
        let mesh_name = mesh.name().map_or_else(|| format!("mesh {}", mesh.index()), |n| format!("mesh \"{n}\""));
        if node.skin().is_some() {
            notes.push(format!("{mesh_name}: its skin is left out (the mesh bakes in its bind pose)"));
        }
        let linear = DMat3::from_mat4(world);
        let normal_matrix = linear.inverse().transpose();
        let mirrored = linear.determinant() < 0.0;
        for primitive in mesh.primitives() {
            let label = format!("{mesh_name} primitive {}", primitive.index());
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                notes.push(format!("{label}: mode {:?} left out (only triangle lists are baked)", primitive.mode()));
                continue;
            }
            if primitive.morph_targets().len() > 0 {
                notes.push(format!("{label}: its {} morph target(s) are left out", primitive.morph_targets().len()));
            }
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let Some(positions) = reader.read_positions() else {
                notes.push(format!("{label}: no POSITION, left out"));
                continue;
            };
            let mut p = Primitive::new(label.clone(), primitive.material().index());
            p.positions = positions.map(|v| world.transform_point3(DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64))).collect();
            let n = p.positions.len();
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(error(path, None, format!("{label}: index {bad} is past its {n} vertices")));
            }
            if indices.len() % 3 != 0 {
                return Err(error(path, None, format!("{label}: {} indices is not a whole number of triangles", indices.len())));
            }
            p.triangles = indices.chunks_exact(3).map(|t| if mirrored { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] }).collect();
            if let Some(normals) = reader.read_normals() {
                let normals: Vec<[f32; 3]> = normals.collect();
                let mut out = Vec::with_capacity(n);
                for (v, nv) in normals.iter().enumerate() {
                    let m = normal_matrix * DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64);
                    out.push(unit(m.as_vec3().to_array()).ok_or_else(|| error(path, None, format!("{label}: NORMAL of vertex {v} is zero or not finite")))?);
                }
                p.normals = Some(out);
            }
            if let Some(tangents) = reader.read_tangents() {
                let mut out = Vec::with_capacity(n);
                for (v, t) in tangents.enumerate() {
                    let m = linear * DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
                    let xyz = unit(m.as_vec3().to_array()).ok_or_else(|| error(path, None, format!("{label}: TANGENT of vertex {v} is zero or not finite")))?;
                    let w = if t[3] < 0.0 { -1.0 } else { 1.0 } * if mirrored { -1.0 } else { 1.0 };
                    out.push([xyz[0], xyz[1], xyz[2], w]);
                }
                p.tangents = Some(out);
            }
            let mut set = 0;
            while let Some(uv) = reader.read_tex_coords(set) {
                p.texcoords.push(uv.into_f32().collect());
                set += 1;
            }
            p.colors = reader.read_colors(0).map(|c| c.into_rgba_f32().collect());
            if reader.read_colors(1).is_some() {
                notes.push(format!("{label}: COLOR_1 and later colour sets are left out"));
            }
            if reader.read_joints(0).is_some() && node.skin().is_none() {
                notes.push(format!("{label}: JOINTS_0/WEIGHTS_0 without a skin are left out"));
            }
            primitives.push(p);
        }
    }
    Ok(Asset { path: path.to_path_buf(), up: UpAxis::PosY, primitives, materials, gltf: Some(textures), notes })
}
