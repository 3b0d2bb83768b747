//! `quaver export PORTRAIT --gltf OUT.glb`: a portrait as a glTF 2.0 asset whose r morph
//! targets are the basis columns, so any engine that plays blend shapes plays it with the
//! player handing over r weights a frame. The render asset's primitives, UVs, normals,
//! tangents, colours and materials (textures embedded) come back as the artist made them;
//! `--script` adds the weights the real player produced for a script of hits as a glTF
//! animation, a fallback that needs no player at all.
//!
//! Weight i is q_i · `weight_scale[i]` (mesh extras) and target i's deltas are the basis
//! column over that scale, both powers of two chosen so that every weight of the library
//! lies in [−1, 1] (Blender's shape keys stop at ±10, Unity's sliders show 0–100 %); a
//! power of two scales exactly, so wᵢ · (Uᵢ / scaleᵢ) is qᵢ Uᵢ to the bit.

mod document;
mod materials;

use std::path::{Path, PathBuf};

use crate::asset::Asset;
use crate::error::{Error, Result};

pub use document::{build, weight_scales, Gltf};

/// What to export beside the portrait.
#[derive(Clone, Copy, Debug, Default)]
pub struct Options<'a> {
    /// The render asset the portrait was baked from: its materials and textures.
    pub asset: Option<&'a Asset>,
    /// q at each frame of a script (frame k at k / fps s), for a `weights` animation.
    pub animation: Option<&'a crate::hits::Played>,
}

/// `quaver export`: the portrait at `portrait_path` as a glTF at `out`, with the
/// materials of the asset of `scene_path` (a surface scene) and the animation of
/// `script_path`. Returns the files written.
pub fn run(portrait_path: &Path, out: &Path, scene_path: Option<&Path>, script_path: Option<&Path>, log: &mut dyn FnMut(&str)) -> Result<Vec<PathBuf>> {
    let bytes = crate::aligned::AlignedBytes::new(&crate::error::read(portrait_path)?);
    let portrait = quaver::Portrait::open(&bytes).map_err(|s| Error::player(portrait_path.display().to_string(), s))?;
    let asset = match scene_path {
        Some(path) => crate::scene::Scene::load(path)?.asset(path.parent().unwrap_or(Path::new(".")))?,
        None => None,
    };
    let played = match script_path {
        Some(path) => {
            let script = crate::hits::HitScript::load(path)?;
            let calls = script.calls(&crate::hits::names(&portrait), path)?;
            Some(crate::hits::play(&portrait, &calls, script.fps, script.frames())?)
        }
        None => None,
    };
    let gltf = build(&bytes, Options { asset: asset.as_ref(), animation: played.as_ref() })?;
    let files = write(out, &gltf)?;
    let r = portrait.reduced_dim();
    log(&format!(
        "wrote {}: {} vertices, {} morph targets (weight i = q_i × weight_scale[i], in the mesh's extras){}{}",
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" and "),
        portrait.meta().vertex_count,
        r,
        match &asset {
            Some(a) => format!(", the materials of {}", a.path.display()),
            None => String::new(),
        },
        match &played {
            Some(p) => format!(", an animation of {} frames at {} fps", p.q.len(), p.fps),
            None => String::new(),
        }
    ));
    Ok(files)
}

/// Writes `gltf` to `path`: one `.glb`, or a `.gltf` and its `.bin` beside it. Each file
/// is written whole under a temporary name and then renamed, so a failure leaves no
/// partial output.
pub fn write(path: &Path, gltf: &Gltf) -> Result<Vec<PathBuf>> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "glb" => {
            let json = serde_json::to_vec(&gltf.json).map_err(|e| Error::Mismatch(format!("glTF JSON: {e}")))?;
            let glb = gltf::binary::Glb {
                header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
                json: std::borrow::Cow::Owned(json),
                bin: Some(std::borrow::Cow::Borrowed(&gltf.bin)),
            };
            let bytes = glb.to_vec().map_err(|e| Error::Mismatch(format!("GLB container: {e}")))?;
            write_whole(path, &bytes)?;
            Ok(vec![path.to_path_buf()])
        }
        "gltf" => {
            let bin_path = path.with_extension("bin");
            let name = bin_path.file_name().and_then(|n| n.to_str()).ok_or_else(|| Error::Mismatch(format!("{}: not a file name", path.display())))?;
            let mut json = gltf.json.clone();
            json["buffers"][0]["uri"] = serde_json::Value::String(name.to_string());
            write_whole(&bin_path, &gltf.bin)?;
            let text = serde_json::to_vec_pretty(&json).map_err(|e| Error::Mismatch(format!("glTF JSON: {e}")))?;
            write_whole(path, &text).inspect_err(|_| {
                let _ = std::fs::remove_file(&bin_path);
            })?;
            Ok(vec![path.to_path_buf(), bin_path])
        }
        _ => Err(Error::Mismatch(format!("{}: the export is a .glb or a .gltf", path.display()))),
    }
}

fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    let partial = path.with_extension(format!("{}.partial", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    crate::error::write(&partial, bytes)?;
    std::fs::rename(&partial, path).map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        Error::io(path, e)
    })
}
