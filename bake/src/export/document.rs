//! The glTF document of an export: one node, one mesh with a primitive per primitive of
//! the render asset (its own vertex range, so each keeps its vertices in the source's
//! order), r morph targets, the materials, and an optional `weights` animation.

use quaver::sections::attributes::Kind;
use quaver::sections::meta::UpAxis;
use quaver::Portrait;
use serde_json::{json, Value};

use super::{materials, Options};
use crate::error::{Error, Result};

/// A glTF document and its one binary buffer.
#[derive(Clone, Debug)]
pub struct Gltf {
    pub json: Value,
    pub bin: Vec<u8>,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// The binary buffer and the accessors and views into it, one view per accessor.
#[derive(Default)]
pub(super) struct Buffer {
    pub bin: Vec<u8>,
    pub views: Vec<Value>,
    pub accessors: Vec<Value>,
}

impl Buffer {
    /// A buffer view of `bytes` (4-byte aligned), with `target` when it holds vertex or
    /// index data; its index.
    pub fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let mut view = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    /// A float accessor of `components` per element (`min`/`max` written when asked:
    /// the specification requires them on POSITION and animation inputs).
    pub fn floats(&mut self, values: &[f32], components: usize, bounds: bool, target: Option<u32>) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let kind = match components {
            1 => "SCALAR",
            2 => "VEC2",
            3 => "VEC3",
            _ => "VEC4",
        };
        let mut accessor = json!({ "bufferView": view, "componentType": FLOAT, "count": values.len() / components, "type": kind });
        if bounds {
            let (mut lo, mut hi) = (vec![f32::INFINITY; components], vec![f32::NEG_INFINITY; components]);
            for element in values.chunks_exact(components) {
                for (c, &x) in element.iter().enumerate() {
                    lo[c] = lo[c].min(x);
                    hi[c] = hi[c].max(x);
                }
            }
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// An index accessor, 16-bit when every index fits.
    fn indices(&mut self, indices: &[u32]) -> usize {
        let (bytes, kind): (Vec<u8>, u32) = if indices.iter().all(|&i| i < u16::MAX as u32) {
            (indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(), UNSIGNED_SHORT)
        } else {
            (indices.iter().flat_map(|i| i.to_le_bytes()).collect(), UNSIGNED_INT)
        };
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        self.accessors.push(json!({ "bufferView": view, "componentType": kind, "count": indices.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }
}

/// Per mode, the power of two s with every stored |q_i| at most s (the player's
/// `morph::weight_scales` is 1 / s): weight i = q_i / s lies within [−1, 1] over the
/// library, and target i's deltas are U_i · s.
pub fn weight_scales(portrait: &Portrait<'_>) -> Vec<f32> {
    let mut inverse = vec![1.0f32; portrait.reduced_dim()];
    let _ = quaver::morph::weight_scales(portrait, &mut inverse);
    inverse.iter().map(|w| 1.0 / w).collect()
}

/// The rotation (a unit quaternion x, y, z, w) that stands a portrait of `up` on glTF's
/// +Y; `None` when it already is.
fn up_rotation(up: UpAxis) -> Option<[f32; 4]> {
    let h = std::f32::consts::FRAC_1_SQRT_2;
    match up {
        UpAxis::PosY => None,
        UpAxis::PosZ => Some([-h, 0.0, 0.0, h]),
        UpAxis::NegZ => Some([h, 0.0, 0.0, h]),
        UpAxis::PosX => Some([0.0, 0.0, h, h]),
        UpAxis::NegX => Some([0.0, 0.0, -h, h]),
        UpAxis::NegY => Some([1.0, 0.0, 0.0, 0.0]),
    }
}

/// One primitive's range of the render mesh.
struct Range {
    first_triangle: usize,
    triangle_count: usize,
    first_vertex: usize,
    vertex_count: usize,
    material: Option<usize>,
}

/// The glTF of `portrait` (its bytes are `bytes`, for the checksum).
pub fn build(bytes: &[u8], options: Options<'_>) -> Result<Gltf> {
    let portrait = Portrait::open(bytes).map_err(|s| Error::player("portrait", s))?;
    let m = portrait.meta();
    let (v, r) = (m.vertex_count as usize, portrait.reduced_dim());
    let corners: Vec<u32> = portrait.triangles().map(|t| t.indices().to_vec()).unwrap_or_default();
    if corners.is_empty() {
        return Err(Error::Mismatch("the portrait stores no triangles ([output] normals = true writes them): a glTF mesh needs them".into()));
    }
    let ranges: Vec<Range> = match portrait.materials() {
        Some(mats) => (0..mats.primitive_count())
            .filter_map(|i| mats.primitive(i))
            .map(|p| Range {
                first_triangle: p.first_triangle as usize,
                triangle_count: p.triangle_count as usize,
                first_vertex: p.first_vertex as usize,
                vertex_count: p.vertex_count as usize,
                material: (p.material != quaver::sections::materials::NO_MATERIAL).then_some(p.material as usize),
            })
            .collect(),
        None => vec![Range { first_triangle: 0, triangle_count: corners.len() / 3, first_vertex: 0, vertex_count: v, material: None }],
    };
    let material_names: Vec<String> =
        portrait.materials().map_or_else(Vec::new, |mats| (0..mats.material_count()).map(|i| mats.name(i).unwrap_or("").to_string()).collect());
    let mut buffer = Buffer::default();
    let (materials_json, textures) = materials::carry(&material_names, options.asset, &mut buffer)?;
    let scales = weight_scales(&portrait);
    let scales = &scales[..];
    let rest = portrait.rest_positions();
    let column = &|i: usize, first: usize, count: usize| -> Vec<f32> {
        (first..first + count).flat_map(|vertex| (0..3).map(move |a| portrait.basis_value(vertex, i, a).unwrap_or(0.0) * scales[i])).collect()
    };
    // Rest normals: the asset's, else the area-weighted normals of the triangles.
    let geometric = area_normals(rest, &corners, m.up.vector());
    let normals: Vec<f32> = match portrait.attribute(Kind::Normal).and_then(|a| a.set(0)) {
        Some(n) => n.to_vec(),
        None => geometric.iter().flatten().copied().collect(),
    };
    // NORMAL deltas from the linear normal basis: the derivative of the rest normal sum
    // over its length.
    let normal_deltas = portrait.normal_basis().map(|(n0, dn)| {
        (0..r)
            .map(|i| {
                (0..v)
                    .flat_map(|vertex| {
                        let length = (0..3).map(|a| n0[3 * vertex + a] * n0[3 * vertex + a]).sum::<f32>().sqrt().max(f32::MIN_POSITIVE);
                        (0..3).map(move |a| dn[(vertex * r + i) * 3 + a] / length * scales[i])
                    })
                    .collect::<Vec<f32>>()
            })
            .collect::<Vec<_>>()
    });
    let mut primitives = Vec::new();
    for range in &ranges {
        let (f, n) = (range.first_vertex, range.vertex_count);
        let mut attributes = serde_json::Map::new();
        attributes.insert("POSITION".into(), json!(buffer.floats(&rest[3 * f..3 * (f + n)], 3, true, Some(ARRAY_BUFFER))));
        attributes.insert("NORMAL".into(), json!(buffer.floats(&normals[3 * f..3 * (f + n)], 3, false, Some(ARRAY_BUFFER))));
        if let Some(t) = portrait.attribute(Kind::Tangent).and_then(|a| a.set(0)) {
            attributes.insert("TANGENT".into(), json!(buffer.floats(&t[4 * f..4 * (f + n)], 4, false, Some(ARRAY_BUFFER))));
        }
        if let Some(uv) = portrait.attribute(Kind::TexCoord) {
            for set in 0..uv.sets {
                let values = uv.set(set).unwrap_or(&[]);
                attributes.insert(format!("TEXCOORD_{set}"), json!(buffer.floats(&values[2 * f..2 * (f + n)], 2, false, Some(ARRAY_BUFFER))));
            }
        }
        if let Some(c) = portrait.attribute(Kind::Color).and_then(|a| a.set(0)) {
            attributes.insert("COLOR_0".into(), json!(buffer.floats(&c[4 * f..4 * (f + n)], 4, false, Some(ARRAY_BUFFER))));
        }
        let local: Vec<u32> = corners[3 * range.first_triangle..3 * (range.first_triangle + range.triangle_count)].iter().map(|&c| c - f as u32).collect();
        let indices = buffer.indices(&local);
        let targets: Vec<Value> = (0..r)
            .map(|i| {
                let mut target = json!({ "POSITION": buffer.floats(&column(i, f, n), 3, true, Some(ARRAY_BUFFER)) });
                if let Some(deltas) = &normal_deltas {
                    target["NORMAL"] = json!(buffer.floats(&deltas[i][3 * f..3 * (f + n)], 3, false, Some(ARRAY_BUFFER)));
                }
                target
            })
            .collect();
        let mut primitive = json!({ "attributes": attributes, "indices": indices, "mode": 4, "targets": targets });
        if let Some(material) = range.material {
            primitive["material"] = json!(material);
        }
        primitives.push(primitive);
    }
    // A viewer without a player shows the body at rest under force 0.
    let rest_weights: Vec<f32> = portrait.force_rest(0).unwrap_or(&[]).iter().zip(scales).map(|(q, s)| q / s).collect();
    let checksum = u32::from_le_bytes(bytes[quaver::format::header::CHECKSUM..quaver::format::header::CHECKSUM + 4].try_into().unwrap_or([0; 4]));
    let names: Vec<String> = (0..r).map(|i| format!("q{i}")).collect();
    let mesh = json!({
        "name": "quaver",
        "primitives": primitives,
        "weights": rest_weights,
        "extras": {
            "targetNames": names,
            "quaver": {
                "portrait_checksum": format!("{checksum:08x}"),
                "reduced_dim": r,
                "weight_scale": scales.iter().map(|s| 1.0 / s).collect::<Vec<f32>>(),
                "weights": "weight i = q_i * weight_scale[i], q from qv_player_reduced_state",
                "up": m.up.name(),
            }
        }
    });
    let mut node = json!({ "name": "quaver", "mesh": 0 });
    if let Some(rotation) = up_rotation(m.up) {
        node["rotation"] = json!(rotation);
    }
    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("quaver export ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [node],
        "meshes": [mesh],
    });
    if let Some(played) = options.animation {
        let frames = played.q.len();
        if frames >= 2 {
            let times: Vec<f32> = (0..frames).map(|k| (k as f64 / played.fps) as f32).collect();
            let weights: Vec<f32> = played.q.iter().flat_map(|q| q.iter().zip(scales).map(|(x, s)| x / s)).collect();
            let input = buffer.floats(&times, 1, true, None);
            let output = buffer.floats(&weights, 1, false, None);
            root["animations"] = json!([{
                "name": "script",
                "samplers": [{ "input": input, "output": output, "interpolation": "LINEAR" }],
                "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }],
            }]);
        }
    }
    if !materials_json.is_empty() {
        root["materials"] = json!(materials_json);
    }
    textures.insert_into(&mut root);
    while buffer.bin.len() % 4 != 0 {
        buffer.bin.push(0);
    }
    root["buffers"] = json!([{ "byteLength": buffer.bin.len() }]);
    root["bufferViews"] = json!(buffer.views);
    root["accessors"] = json!(buffer.accessors);
    Ok(Gltf { json: root, bin: buffer.bin })
}

/// Unit area-weighted normals of the triangles at `positions`; `up` where a vertex has
/// none.
fn area_normals(positions: &[f32], corners: &[u32], up: [f32; 3]) -> Vec<[f32; 3]> {
    let p = |i: u32| glam::Vec3::from_slice(&positions[3 * i as usize..]);
    let mut sum = vec![glam::Vec3::ZERO; positions.len() / 3];
    for t in corners.chunks_exact(3) {
        let n = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        t.iter().for_each(|&i| sum[i as usize] += n);
    }
    sum.iter().map(|n| n.try_normalize().map_or(up, |n| n.to_array())).collect()
}
