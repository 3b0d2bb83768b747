//! `REST`: rest positions p_rest of the render vertices, f32 [V][3] (required).

use crate::bytes::{exact, f32s, product};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, Portrait};
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"REST");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<&'a [f32]> {
    f32s(exact(bytes, product(&[m.vertex_count as u64, 3, 4])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    all_plausible(p.rest)
}

impl<'a> Portrait<'a> {
    /// Rest positions, xyz per vertex.
    pub fn rest_positions(&self) -> &'a [f32] {
        self.rest
    }
}
