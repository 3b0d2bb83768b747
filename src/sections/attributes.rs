//! The render asset's vertex attributes at rest (optional, v1.9), one section each:
//! `VNRM` normals, `VTAN` tangents, `VTEX` UV sets, `VCOL` colours. One layout:
//! `[sets: u32][components: u32][0: u32][0: u32]` then `f32[sets][V][components]`.

use crate::bytes::{f32s, u32_at};
use crate::sections::{all_plausible, fourcc, slot, SectionInfo, Unbuilt};
use crate::sections::{Portrait, MALFORMED};
use crate::status::QvResult;

/// Which attribute (the C ABI's `qv_attribute_kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    /// Unit normals, xyz.
    Normal = 0,
    /// Unit tangents xyz and the bitangent's sign w = ±1 (bitangent = w · n × t).
    Tangent = 1,
    /// UV sets in glTF's convention (origin at the image's top left).
    TexCoord = 2,
    /// Linear RGBA.
    Color = 3,
}

impl Kind {
    pub const ALL: [Kind; 4] = [Kind::Normal, Kind::Tangent, Kind::TexCoord, Kind::Color];

    pub fn from_u32(k: u32) -> Option<Self> {
        Self::ALL.get(k as usize).copied()
    }

    pub const fn tag(self) -> u32 {
        match self {
            Kind::Normal => NORMALS_TAG,
            Kind::Tangent => TANGENTS_TAG,
            Kind::TexCoord => TEXCOORDS_TAG,
            Kind::Color => COLORS_TAG,
        }
    }

    /// Floats per vertex.
    pub const fn components(self) -> usize {
        match self {
            Kind::Normal => 3,
            Kind::Tangent | Kind::Color => 4,
            Kind::TexCoord => 2,
        }
    }

    /// Sets a section may hold.
    pub const fn max_sets(self) -> u32 {
        match self {
            Kind::TexCoord => MAX_TEXCOORD_SETS,
            _ => 1,
        }
    }
}

pub const NORMALS_TAG: u32 = fourcc(b"VNRM");
pub const TANGENTS_TAG: u32 = fourcc(b"VTAN");
pub const TEXCOORDS_TAG: u32 = fourcc(b"VTEX");
pub const COLORS_TAG: u32 = fourcc(b"VCOL");

/// UV sets a portrait may hold (TEXCOORD_0 ..= TEXCOORD_7).
pub const MAX_TEXCOORD_SETS: u32 = 8;

/// Largest distance from 1 of a stored normal's or tangent's length.
pub const UNIT_TOLERANCE: f32 = 1.0e-3;

const BUILT: bool = cfg!(feature = "render-mesh");

pub const NORMALS_INFO: SectionInfo =
    SectionInfo { tag: NORMALS_TAG, required: false, minor: 9, built: BUILT, unbuilt: Unbuilt::Skip, validate: validate_normals };
pub const TANGENTS_INFO: SectionInfo =
    SectionInfo { tag: TANGENTS_TAG, required: false, minor: 9, built: BUILT, unbuilt: Unbuilt::Skip, validate: validate_tangents };
pub const TEXCOORDS_INFO: SectionInfo =
    SectionInfo { tag: TEXCOORDS_TAG, required: false, minor: 9, built: BUILT, unbuilt: Unbuilt::Skip, validate: validate_texcoords };
pub const COLORS_INFO: SectionInfo =
    SectionInfo { tag: COLORS_TAG, required: false, minor: 9, built: BUILT, unbuilt: Unbuilt::Skip, validate: validate_colors };

/// One attribute's values: `sets` arrays of V × `components` floats.
#[derive(Clone, Copy)]
pub struct Attribute<'a> {
    pub sets: u32,
    pub components: u32,
    values: &'a [f32],
}

impl<'a> Attribute<'a> {
    fn layout(bytes: &'a [u8], kind: Kind, vertex_count: u32) -> QvResult<Self> {
        let (sets, components) = (u32_at(bytes, 0)?, u32_at(bytes, 4)?);
        if !(1..=kind.max_sets()).contains(&sets) || components as usize != kind.components() || u32_at(bytes, 8)? != 0 || u32_at(bytes, 12)? != 0 {
            return Err(MALFORMED);
        }
        let values = f32s(bytes.get(16..).ok_or(MALFORMED)?)?;
        let need = (sets as usize).checked_mul(vertex_count as usize).and_then(|n| n.checked_mul(components as usize)).ok_or(MALFORMED)?;
        if values.len() != need {
            return Err(MALFORMED);
        }
        Ok(Self { sets, components, values })
    }

    /// Set `set`'s values, [vertex][component].
    pub fn set(&self, set: u32) -> Option<&'a [f32]> {
        if set >= self.sets {
            return None;
        }
        let per_set = self.values.len() / self.sets as usize;
        self.values.get(set as usize * per_set..(set as usize + 1) * per_set)
    }
}

/// The layout, and every value finite and plausible; the section's values.
fn validate<'a>(p: &Portrait<'a>, kind: Kind) -> QvResult<&'a [f32]> {
    let bytes = p.section(kind.tag()).ok_or(MALFORMED)?;
    let a = Attribute::layout(bytes, kind, p.meta().vertex_count)?;
    all_plausible(a.values)?;
    Ok(a.values)
}

/// A length within `UNIT_TOLERANCE` of 1.
fn unit(xyz: &[f32]) -> bool {
    let l2: f32 = xyz.iter().map(|x| x * x).sum();
    (libm::sqrtf(l2) - 1.0).abs() <= UNIT_TOLERANCE
}

fn validate_normals(p: &Portrait<'_>) -> QvResult<()> {
    if validate(p, Kind::Normal)?.chunks_exact(3).all(unit) {
        Ok(())
    } else {
        Err(MALFORMED)
    }
}

fn validate_tangents(p: &Portrait<'_>) -> QvResult<()> {
    if validate(p, Kind::Tangent)?.chunks_exact(4).all(|t| unit(&t[..3]) && (t[3] == 1.0 || t[3] == -1.0)) {
        Ok(())
    } else {
        Err(MALFORMED)
    }
}

fn validate_texcoords(p: &Portrait<'_>) -> QvResult<()> {
    validate(p, Kind::TexCoord).map(|_| ())
}

fn validate_colors(p: &Portrait<'_>) -> QvResult<()> {
    validate(p, Kind::Color).map(|_| ())
}

impl<'a> Portrait<'a> {
    /// A vertex attribute of the render asset, when stored and built with `render-mesh`.
    pub fn attribute(&self, kind: Kind) -> Option<Attribute<'a>> {
        if !BUILT {
            return None;
        }
        let bytes = self.slot(match kind {
            Kind::Normal => slot(NORMALS_TAG),
            Kind::Tangent => slot(TANGENTS_TAG),
            Kind::TexCoord => slot(TEXCOORDS_TAG),
            Kind::Color => slot(COLORS_TAG),
        })?;
        Attribute::layout(bytes, kind, self.meta.vertex_count).ok()
    }
}
