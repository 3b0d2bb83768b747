//! The export's materials: a glTF source's as it wrote them (textures, samplers and
//! extensions with them, images embedded in the buffer), an MTL source's as
//! metallic-roughness materials, or, without a source, the portrait's material names.

use serde_json::{json, Value};

use super::document::Buffer;
use crate::asset::{Asset, MaterialSource};
use crate::error::{Error, Result};

/// The texture tables to add to the document.
#[derive(Default)]
pub(super) struct Textures {
    textures: Vec<Value>,
    samplers: Vec<Value>,
    images: Vec<Value>,
    extensions_used: Vec<String>,
}

impl Textures {
    pub fn insert_into(&self, root: &mut Value) {
        for (key, table) in [("textures", &self.textures), ("samplers", &self.samplers), ("images", &self.images)] {
            if !table.is_empty() {
                root[key] = json!(table);
            }
        }
        if !self.extensions_used.is_empty() {
            root["extensionsUsed"] = json!(self.extensions_used);
        }
    }
}

/// The materials of the export, in the portrait's material order.
pub(super) fn carry(names: &[String], asset: Option<&Asset>, buffer: &mut Buffer) -> Result<(Vec<Value>, Textures)> {
    let Some(asset) = asset else {
        return Ok((names.iter().map(|n| json!({ "name": n })).collect(), Textures::default()));
    };
    let theirs: Vec<&str> = asset.materials.iter().map(|m| m.name.as_str()).collect();
    if theirs != names.iter().map(String::as_str).collect::<Vec<_>>() {
        return Err(Error::Mismatch(format!(
            "{}: its materials ({}) are not the portrait's ({}): is it the asset the portrait was baked from?",
            asset.path.display(),
            theirs.join(", "),
            names.join(", ")
        )));
    }
    let mut out = Textures::default();
    let mut materials = Vec::new();
    if let Some(source) = &asset.gltf {
        out.textures = source.textures.clone();
        out.samplers = source.samplers.clone();
        for (i, (bytes, mime)) in source.images.iter().enumerate() {
            let view = buffer.view(bytes, None);
            out.images.push(json!({ "name": format!("image {i}"), "bufferView": view, "mimeType": mime }));
        }
        for m in &asset.materials {
            if let MaterialSource::Gltf(value) = &m.definition {
                materials.push(value.clone());
            }
        }
        // Only the extensions the copied objects name.
        let text = serde_json::to_string(&(&materials, &out.textures, &out.samplers)).unwrap_or_default();
        out.extensions_used = source.extensions_used.iter().filter(|e| text.contains(&format!("\"{e}\""))).cloned().collect();
        return Ok((materials, out));
    }
    for m in &asset.materials {
        let MaterialSource::Mtl { base_color, base_color_texture, roughness } = &m.definition else { continue };
        let mut pbr = json!({ "baseColorFactor": base_color, "metallicFactor": 0.0, "roughnessFactor": roughness });
        if let Some(file) = base_color_texture {
            let bytes = crate::error::read(file)?;
            let mime = if bytes.starts_with(b"\x89PNG") {
                "image/png"
            } else if bytes.starts_with(&[0xFF, 0xD8]) {
                "image/jpeg"
            } else {
                return Err(Error::Mismatch(format!("{}: a texture must be a PNG or a JPEG for glTF", file.display())));
            };
            let view = buffer.view(&bytes, None);
            out.images.push(json!({ "name": file.file_name().and_then(|n| n.to_str()).unwrap_or("texture"), "bufferView": view, "mimeType": mime }));
            if out.samplers.is_empty() {
                out.samplers.push(json!({ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }));
            }
            out.textures.push(json!({ "sampler": 0, "source": out.images.len() - 1 }));
            pbr["baseColorTexture"] = json!({ "index": out.textures.len() - 1 });
        }
        let mut material = json!({ "name": m.name, "pbrMetallicRoughness": pbr });
        if base_color[3] < 1.0 {
            material["alphaMode"] = json!("BLEND");
        }
        materials.push(material);
    }
    Ok((materials, out))
}
