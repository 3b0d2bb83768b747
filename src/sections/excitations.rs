//! `EXCI`: per excitation its force, its IRF range and its duration (required).

use crate::bytes::{exact, product, record, u32s, RECORD_SIZE};
use crate::sections::meta::Meta;
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::sections::{in_range, Portrait, MALFORMED};
use crate::status::{QvResult, Status};

pub const TAG: u32 = fourcc(b"EXCI");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

/// One excitation: the force it switches to and its IRFs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Excitation {
    pub force: u32,
    pub irf_first: u32,
    pub irf_count: u32,
}

pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<&'a [u32]> {
    u32s(exact(bytes, product(&[m.excitation_count as u64, RECORD_SIZE as u64])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let m = p.meta();
    for x in 0..m.excitation_count {
        let ex = p.excitation(x).ok_or(MALFORMED)?;
        let duration = p.excitation_duration_s(x).ok_or(MALFORMED)?;
        if ex.force >= m.force_count || ex.irf_count == 0 || !in_range(ex.irf_first, ex.irf_count, m.irf_count) {
            return Err(MALFORMED);
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(Status::QV_ERROR_NOT_FINITE);
        }
        p.check_entry(ex.irf_first, ex.irf_count, x)?;
    }
    Ok(())
}

impl Portrait<'_> {
    pub fn excitation(&self, index: u32) -> Option<Excitation> {
        let [force, irf_first, irf_count, _] = record(self.excitations, index)?;
        Some(Excitation { force, irf_first, irf_count })
    }

    /// The designer's duration T_e of an excitation, in seconds.
    pub fn excitation_duration_s(&self, index: u32) -> Option<f32> {
        record(self.excitations, index).map(|rec| f32::from_bits(rec[3]))
    }
}
