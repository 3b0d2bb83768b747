//! The displacement basis U, in one of two required sections: `BASI`, f32 [V][r][3]
//! vertex-major (since v1.0), or `BBLK` (since v1.4), blocks of 8 vertices with each
//! mode's x, y and z lanes contiguous, [⌈V/8⌉][r][3][8], f32 or f16, the last block
//! padded with zeros: the layout SIMD reconstruction reads with one vector per axis and
//! mode. A portrait holds exactly one of them.

use crate::bytes::{exact, f16_to_f32, f32s, product, u16s, u32_at};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, fourcc, plausible, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"BASI");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

pub const BLOCKED_TAG: u32 = fourcc(b"BBLK");

pub const BLOCKED_INFO: SectionInfo =
    SectionInfo { tag: BLOCKED_TAG, required: true, minor: 4, built: true, unbuilt: Unbuilt::Refuse, validate: validate_blocked };

/// Vertices per block of `BBLK`.
pub const BLOCK: usize = 8;

/// Bytes of the `BBLK` header: u32 block (8), u32 element (0 f32, 1 f16), u32 0, u32 0.
pub const BLOCKED_HEADER: usize = 16;

/// Element types of a blocked basis.
pub const ELEMENT_F32: u32 = 0;
pub const ELEMENT_F16: u32 = 1;

/// The basis as stored.
#[derive(Clone, Copy)]
pub enum Basis<'a> {
    /// [V][r][3].
    Vertex(&'a [f32]),
    /// [⌈V/8⌉][r][3][8].
    Blocked(Blocks<'a>),
}

/// Blocked basis elements.
#[derive(Clone, Copy)]
pub enum Blocks<'a> {
    F32(&'a [f32]),
    F16(&'a [u16]),
}

/// The basis of a portrait from whichever of the two sections it has.
pub(crate) fn layout<'a>(vertex: Option<&'a [u8]>, blocked: Option<&'a [u8]>, m: &Meta) -> QvResult<Basis<'a>> {
    let (v, r) = (m.vertex_count as u64, m.reduced_dim as u64);
    match (vertex, blocked) {
        (Some(_), None) => Ok(Basis::Vertex(f32s(exact(vertex, product(&[v, r, 3, 4])?)?)?)),
        (None, Some(b)) => {
            if u32_at(b, 0)? as usize != BLOCK || u32_at(b, 8)? != 0 || u32_at(b, 12)? != 0 {
                return Err(MALFORMED);
            }
            let blocks = v.div_ceil(BLOCK as u64);
            let data = b.get(BLOCKED_HEADER..).ok_or(MALFORMED)?;
            match u32_at(b, 4)? {
                ELEMENT_F32 => Ok(Basis::Blocked(Blocks::F32(f32s(exact(Some(data), product(&[blocks, r, 3, BLOCK as u64, 4])?)?)?))),
                ELEMENT_F16 if !cfg!(feature = "quantized") => Err(crate::status::Status::QV_ERROR_UNSUPPORTED_FEATURE),
                ELEMENT_F16 => Ok(Basis::Blocked(Blocks::F16(u16s(exact(Some(data), product(&[blocks, r, 3, BLOCK as u64, 2])?)?)?))),
                _ => Err(MALFORMED),
            }
        }
        _ => Err(MALFORMED),
    }
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    match p.basis {
        Basis::Vertex(values) => all_plausible(values),
        Basis::Blocked(_) => Err(MALFORMED),
    }
}

/// Finite, plausible values; the padding lanes of the last block zero.
fn validate_blocked(p: &Portrait<'_>) -> QvResult<()> {
    let Basis::Blocked(blocks) = p.basis else { return Err(MALFORMED) };
    let (v, r) = (p.meta().vertex_count as usize, p.reduced_dim());
    let padding = |index: usize| -> bool {
        let block = index / (r * 3 * BLOCK);
        block * BLOCK + index % BLOCK >= v
    };
    match blocks {
        Blocks::F32(values) => values.iter().enumerate().try_for_each(|(i, &x)| if padding(i) && x != 0.0 { Err(MALFORMED) } else { plausible(x) }),
        Blocks::F16(values) => {
            values.iter().enumerate().try_for_each(|(i, &h)| if padding(i) && h & 0x7FFF != 0 { Err(MALFORMED) } else { plausible(f16_to_f32(h)) })
        }
    }
}

impl<'a> Portrait<'a> {
    /// The basis as stored.
    pub fn basis(&self) -> Basis<'a> {
        self.basis
    }

    /// Element U[vertex][mode][axis], decoded.
    pub fn basis_value(&self, vertex: usize, mode: usize, axis: usize) -> Option<f32> {
        let r = self.reduced_dim();
        if mode >= r || axis >= 3 || vertex >= self.meta.vertex_count as usize {
            return None;
        }
        match self.basis {
            Basis::Vertex(values) => values.get((vertex * r + mode) * 3 + axis).copied(),
            Basis::Blocked(blocks) => {
                let at = (((vertex / BLOCK) * r + mode) * 3 + axis) * BLOCK + vertex % BLOCK;
                match blocks {
                    Blocks::F32(values) => values.get(at).copied(),
                    Blocks::F16(values) => values.get(at).map(|&h| f16_to_f32(h)),
                }
            }
        }
    }

    /// Basis rows of `count` vertices from `first`, [vertex][mode][xyz], when the basis
    /// is stored vertex-major.
    pub fn basis_rows(&self, first: usize, count: usize) -> Option<&'a [f32]> {
        let Basis::Vertex(values) = self.basis else { return None };
        let row = self.reduced_dim().checked_mul(3)?;
        let start = first.checked_mul(row)?;
        let end = first.checked_add(count)?.checked_mul(row)?;
        values.get(start..end)
    }
}
