//! `MATL`: the render asset's primitives and material names (optional, v1.9): which
//! triangles and vertices each primitive of the source owns and the material it is drawn
//! with, so an engine rebuilds the asset's sub-meshes and puts its materials back.
//! `[P: u32][M: u32][B: u32][0: u32]`, P records of 8 `u32` (first triangle, triangle
//! count, first vertex, vertex count, material or `NO_MATERIAL`, 0, 0, 0), `u32
//! offsets[M + 1]`, then B bytes of UTF-8 names.

use crate::bytes::{u32_at, u32s};
use crate::sections::{fourcc, slot, SectionInfo, Unbuilt};
use crate::sections::{Portrait, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"MATL");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 9, built: cfg!(feature = "render-mesh"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// A primitive drawn with the renderer's default material.
pub const NO_MATERIAL: u32 = u32::MAX;

/// Most primitives and materials a portrait holds.
pub const MAX_PRIMITIVES: u32 = 1 << 16;

const RECORD_WORDS: usize = 8;

/// One primitive of the render asset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Primitive {
    pub first_triangle: u32,
    pub triangle_count: u32,
    pub first_vertex: u32,
    pub vertex_count: u32,
    /// Index into the material names, or `NO_MATERIAL`.
    pub material: u32,
}

#[derive(Clone, Copy)]
pub struct Materials<'a> {
    records: &'a [u32],
    offsets: &'a [u32],
    names: &'a [u8],
}

impl<'a> Materials<'a> {
    fn layout(bytes: &'a [u8]) -> QvResult<Self> {
        let (p, m, b) = (u32_at(bytes, 0)?, u32_at(bytes, 4)?, u32_at(bytes, 8)? as usize);
        if p == 0 || p > MAX_PRIMITIVES || m > MAX_PRIMITIVES || u32_at(bytes, 12)? != 0 {
            return Err(MALFORMED);
        }
        let words = p as usize * RECORD_WORDS + m as usize + 1;
        if bytes.len() != 16 + 4 * words + b {
            return Err(MALFORMED);
        }
        let table = u32s(bytes.get(16..16 + 4 * words).ok_or(MALFORMED)?)?;
        let (records, offsets) = table.split_at(p as usize * RECORD_WORDS);
        Ok(Self { records, offsets, names: bytes.get(16 + 4 * words..).ok_or(MALFORMED)? })
    }

    pub fn primitive_count(&self) -> u32 {
        (self.records.len() / RECORD_WORDS) as u32
    }

    pub fn material_count(&self) -> u32 {
        (self.offsets.len() - 1) as u32
    }

    pub fn primitive(&self, index: u32) -> Option<Primitive> {
        let at = (index as usize).checked_mul(RECORD_WORDS)?;
        match self.records.get(at..at.checked_add(5)?)? {
            &[first_triangle, triangle_count, first_vertex, vertex_count, material] => {
                Some(Primitive { first_triangle, triangle_count, first_vertex, vertex_count, material })
            }
            _ => None,
        }
    }

    /// Material `index`'s name, UTF-8 (empty when the source had none).
    pub fn name(&self, index: u32) -> Option<&'a str> {
        let (start, end) = (*self.offsets.get(index as usize)? as usize, *self.offsets.get(index as usize + 1)? as usize);
        core::str::from_utf8(self.names.get(start..end)?).ok()
    }
}

/// Needs `TRIS` (the triangles it ranges over). Primitives tile the triangles and the
/// vertices in order, each triangle's corners lie in its primitive's vertices, materials
/// are in range or `NO_MATERIAL`, name offsets ascend from 0 to B over valid UTF-8 free
/// of NUL, and the reserved words are zero.
fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let m = Materials::layout(p.slot(SLOT).ok_or(MALFORMED)?)?;
    // `TRIS` starts with its triangle count and its corners, whether or not this build
    // reads the rest of it.
    let tris = p.section(crate::sections::triangles::TAG).ok_or(MALFORMED)?;
    let t = u32_at(tris, 0)?;
    let corners = u32s(tris)?.get(1..).and_then(|w| w.get(..(t as usize).checked_mul(3)?)).ok_or(MALFORMED)?;
    let (mut triangle, mut vertex) = (0u32, 0u32);
    for i in 0..m.primitive_count() {
        let prim = m.primitive(i).ok_or(MALFORMED)?;
        let reserved = m.records.get(i as usize * RECORD_WORDS + 5..(i as usize + 1) * RECORD_WORDS).ok_or(MALFORMED)?;
        if prim.first_triangle != triangle || prim.first_vertex != vertex || reserved.iter().any(|&w| w != 0) {
            return Err(MALFORMED);
        }
        if prim.material != NO_MATERIAL && prim.material >= m.material_count() {
            return Err(MALFORMED);
        }
        triangle = triangle.checked_add(prim.triangle_count).ok_or(MALFORMED)?;
        vertex = vertex.checked_add(prim.vertex_count).ok_or(MALFORMED)?;
        let own = corners.get(3 * prim.first_triangle as usize..3 * triangle as usize).ok_or(MALFORMED)?;
        if own.iter().any(|&c| c < prim.first_vertex || c >= vertex) {
            return Err(MALFORMED);
        }
    }
    if triangle != t || vertex != p.meta().vertex_count {
        return Err(MALFORMED);
    }
    if m.offsets.first() != Some(&0) || m.offsets.last().map(|&b| b as usize) != Some(m.names.len()) || m.offsets.windows(2).any(|w| w[0] > w[1]) {
        return Err(MALFORMED);
    }
    for i in 0..m.material_count() {
        if m.name(i).is_none_or(|n| n.contains('\0')) {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    /// The render asset's primitives and material names, when stored and built with
    /// `render-mesh`.
    pub fn materials(&self) -> Option<Materials<'a>> {
        if !INFO.built {
            return None;
        }
        Materials::layout(self.slot(SLOT)?).ok()
    }
}
