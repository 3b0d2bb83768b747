//! The render asset's sections: `MATL` (primitives and material names) and the rest
//! attributes `VNRM`, `VTAN`, `VTEX`, `VCOL`, each written when the scene's asset has it
//! and its `[output]` key is not false.

use quaver::sections::attributes::{self, Kind};
use quaver::sections::materials::{self, NO_MATERIAL};

use super::{u32_bytes, Choice, Context, PackError, Section, Writer};

/// The render attributes of every vertex, primitives concatenated: what a portrait
/// stores beside the positions (each part only when the asset has it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderMesh {
    pub primitives: Vec<PrimitiveRange>,
    pub material_names: Vec<String>,
    pub normals: Option<Vec<[f32; 3]>>,
    pub tangents: Option<Vec<[f32; 4]>>,
    pub texcoords: Vec<Vec<[f32; 2]>>,
    pub colors: Option<Vec<[f32; 4]>>,
}

/// One primitive's triangles and vertices in the concatenated render mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrimitiveRange {
    pub first_triangle: u32,
    pub triangle_count: u32,
    pub first_vertex: u32,
    pub vertex_count: u32,
    /// Index into `material_names`; `None` for the renderer's default.
    pub material: Option<u32>,
}

impl RenderMesh {
    /// Every array's length and every range against `v` vertices and the triangles.
    pub(super) fn check(&self, v: usize, triangles: &[[u32; 3]]) -> Result<(), PackError> {
        let fail = |m: String| Err(PackError(format!("render mesh: {m}")));
        let (mut t, mut n) = (0u32, 0u32);
        for (i, p) in self.primitives.iter().enumerate() {
            if p.first_triangle != t || p.first_vertex != n {
                return fail(format!("primitive {i} does not start where primitive {} ends", i.saturating_sub(1)));
            }
            (t, n) = (t + p.triangle_count, n + p.vertex_count);
            let own = &triangles[(p.first_triangle as usize).min(triangles.len())..(t as usize).min(triangles.len())];
            if own.iter().flatten().any(|&c| c < p.first_vertex || c >= n) {
                return fail(format!("a triangle of primitive {i} uses a vertex of another primitive"));
            }
            if p.material.is_some_and(|m| m as usize >= self.material_names.len()) {
                return fail(format!("primitive {i} names material {:?} of {}", p.material, self.material_names.len()));
            }
        }
        if !self.primitives.is_empty() && (t as usize != triangles.len() || n as usize != v) {
            return fail(format!("primitives cover {t} triangles and {n} vertices of {} and {v}", triangles.len()));
        }
        let lens = [self.normals.as_ref().map(Vec::len), self.tangents.as_ref().map(Vec::len), self.colors.as_ref().map(Vec::len)];
        if lens.into_iter().flatten().chain(self.texcoords.iter().map(Vec::len)).any(|len| len != v) {
            return fail(format!("an attribute does not have one value for each of the {v} vertices"));
        }
        if self.texcoords.len() > attributes::MAX_TEXCOORD_SETS as usize {
            return fail(format!("{} UV sets; a portrait holds at most {}", self.texcoords.len(), attributes::MAX_TEXCOORD_SETS));
        }
        let unit = |xyz: &[f32]| ((xyz.iter().map(|&x| x as f64 * x as f64).sum::<f64>()).sqrt() - 1.0).abs() <= attributes::UNIT_TOLERANCE as f64 / 2.0;
        if self.normals.iter().flatten().any(|n| !unit(n)) || self.tangents.iter().flatten().any(|t| !unit(&t[..3]) || t[3].abs() != 1.0) {
            return fail("a normal or tangent is not of unit length (or a tangent's w is not ±1)".into());
        }
        let finite = self.texcoords.iter().flatten().flatten().chain(self.colors.iter().flatten().flatten()).all(|x| x.is_finite());
        if !finite {
            return fail("a UV or colour is not finite".into());
        }
        if self.material_names.iter().any(|n| n.contains('\0')) {
            return fail("a material name contains NUL".into());
        }
        Ok(())
    }

    /// The floats of one attribute, sets one after the other; `None` when absent.
    fn values(&self, kind: Kind) -> Option<(u32, Vec<f32>)> {
        match kind {
            Kind::Normal => self.normals.as_ref().map(|a| (1, a.iter().flatten().copied().collect())),
            Kind::Tangent => self.tangents.as_ref().map(|a| (1, a.iter().flatten().copied().collect())),
            Kind::Color => self.colors.as_ref().map(|a| (1, a.iter().flatten().copied().collect())),
            Kind::TexCoord => (!self.texcoords.is_empty()).then(|| (self.texcoords.len() as u32, self.texcoords.iter().flatten().flatten().copied().collect())),
        }
    }
}

pub(super) const MATERIALS: Writer =
    Writer { tag: materials::TAG, key: "materials", scene_default: Choice::Auto, accepts_auto: true, encode: encode_materials };
pub(super) const NORMALS: Writer = Writer {
    tag: attributes::NORMALS_TAG,
    key: "rest_normals",
    scene_default: Choice::On,
    accepts_auto: false,
    encode: |cx, _, _| encode_attribute(cx, Kind::Normal),
};
pub(super) const TANGENTS: Writer = Writer {
    tag: attributes::TANGENTS_TAG,
    key: "tangents",
    scene_default: Choice::On,
    accepts_auto: false,
    encode: |cx, _, _| encode_attribute(cx, Kind::Tangent),
};
pub(super) const TEXCOORDS: Writer = Writer {
    tag: attributes::TEXCOORDS_TAG,
    key: "uvs",
    scene_default: Choice::On,
    accepts_auto: false,
    encode: |cx, _, _| encode_attribute(cx, Kind::TexCoord),
};
pub(super) const COLORS: Writer =
    Writer { tag: attributes::COLORS_TAG, key: "colors", scene_default: Choice::On, accepts_auto: false, encode: |cx, _, _| encode_attribute(cx, Kind::Color) };

/// Written when the scene has a render asset and its triangles are stored (`TRIS`,
/// `[output] normals`): with `Auto` it is left out otherwise, with `On` that is an error.
fn encode_materials(cx: &Context<'_>, choice: Choice, written: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let Some(render) = cx.data.render.as_ref().filter(|r| !r.primitives.is_empty()) else { return Ok(None) };
    if !written.iter().any(|s| s.tag == quaver::sections::triangles::TAG) {
        return match choice {
            Choice::On => Err(PackError("output.materials needs the triangles it ranges over: output.normals = true".into())),
            _ => Ok(None),
        };
    }
    let mut words = vec![render.primitives.len() as u32, render.material_names.len() as u32, 0, 0];
    for p in &render.primitives {
        words.extend([p.first_triangle, p.triangle_count, p.first_vertex, p.vertex_count, p.material.unwrap_or(NO_MATERIAL), 0, 0, 0]);
    }
    let mut names = Vec::new();
    words.push(0);
    for name in &render.material_names {
        names.extend_from_slice(name.as_bytes());
        words.push(names.len() as u32);
    }
    words[2] = names.len() as u32;
    let mut bytes = u32_bytes(&words);
    bytes.extend(names);
    Ok(Some(bytes))
}

fn encode_attribute(cx: &Context<'_>, kind: Kind) -> Result<Option<Vec<u8>>, PackError> {
    let Some((sets, values)) = cx.data.render.as_ref().and_then(|r| r.values(kind)) else { return Ok(None) };
    let mut bytes = u32_bytes(&[sets, kind.components() as u32, 0, 0]);
    bytes.extend(super::f32_bytes(&values));
    Ok(Some(bytes))
}
