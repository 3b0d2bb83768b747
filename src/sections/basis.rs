//! `BASI`: the displacement basis U, f32 [V][r][3], vertex-major (required).

use crate::bytes::{exact, f32s, product};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, Portrait};
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"BASI");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<&'a [f32]> {
    f32s(exact(bytes, product(&[m.vertex_count as u64, m.reduced_dim as u64, 3, 4])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    all_plausible(p.basis)
}

impl<'a> Portrait<'a> {
    /// Basis rows of `count` vertices from `first`: [vertex][mode][xyz].
    pub fn basis_rows(&self, first: usize, count: usize) -> Option<&'a [f32]> {
        let row = self.reduced_dim().checked_mul(3)?;
        let start = first.checked_mul(row)?;
        let end = first.checked_add(count)?.checked_mul(row)?;
        self.basis.get(start..end)
    }

    /// The whole basis, [vertex][mode][xyz] (for GPU upload).
    pub fn basis(&self) -> &'a [f32] {
        self.basis
    }
}
