//! `NBAS`: the linear normal basis, f32 `normal_rest[V][3]` then `normal_basis[V][r][3]`
//! (optional, v1.2): a vertex's normal is normalize(n_rest + N q).

use crate::bytes::{exact, f32s, product};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, Portrait, MALFORMED};
use crate::sections::{fourcc, slot, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"NBAS");

/// Minor 2: it came after v1.1 readers had shipped (the golden `v1.1-nbas.qvp` was
/// written before the registry and still says 1.1).
pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 2, built: cfg!(feature = "normals"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

fn layout<'a>(bytes: &'a [u8], m: &Meta) -> QvResult<(&'a [f32], &'a [f32])> {
    let v = m.vertex_count as u64;
    let floats = f32s(exact(Some(bytes), product(&[v, m.reduced_dim as u64 + 1, 3, 4])?)?)?;
    Ok(floats.split_at(3 * v as usize))
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let (rest, derivatives) = layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    all_plausible(rest)?;
    all_plausible(derivatives)
}

impl<'a> Portrait<'a> {
    /// The linear normal basis: raw rest normals [V][3] and their derivatives per mode
    /// [V][r][3], when stored and built with `normals`.
    pub fn normal_basis(&self) -> Option<(&'a [f32], &'a [f32])> {
        if !INFO.built {
            return None;
        }
        layout(self.slot(SLOT)?, &self.meta).ok()
    }
}
