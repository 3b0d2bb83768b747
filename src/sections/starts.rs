//! `STRT`: each IRF's start state (q, q̇), f32 [N][2r]: what the lookup compares with
//! (required).

use crate::bytes::{exact, f32s, product};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, Portrait};
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"STRT");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<&'a [f32]> {
    f32s(exact(bytes, product(&[m.irf_count as u64, 2, m.reduced_dim as u64, 4])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    all_plausible(p.starts)
}

impl<'a> Portrait<'a> {
    /// Start states of IRFs [first, first + count): (q, q̇) per IRF, 2r floats each.
    pub fn start_states(&self, first: u32, count: u32) -> Option<&'a [f32]> {
        let width = 2 * self.reduced_dim();
        let start = (first as usize).checked_mul(width)?;
        let end = (first as usize).checked_add(count as usize)?.checked_mul(width)?;
        self.starts.get(start..end)
    }
}
