//! `IRFT`: per IRF its sample range and the palette entry it belongs to (required).

use crate::bytes::{exact, product, record, u32s, RECORD_SIZE};
use crate::sections::meta::Meta;
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::sections::{in_range, Portrait, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"IRFT");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

/// One IRF: its samples and the palette entry (excitation, or E + force) it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Irf {
    pub sample_first: u32,
    pub sample_count: u32,
    pub entry: u32,
}

pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<&'a [u32]> {
    u32s(exact(bytes, product(&[m.irf_count as u64, RECORD_SIZE as u64])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let m = p.meta();
    for j in 0..m.irf_count {
        let [sample_first, sample_count, entry, reserved] = record(p.irfs, j).ok_or(MALFORMED)?;
        if sample_count < 2 || !in_range(sample_first, sample_count, m.sample_count) || entry >= m.excitation_count + m.force_count || reserved != 0 {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

impl Portrait<'_> {
    pub fn irf(&self, index: u32) -> Option<Irf> {
        let [sample_first, sample_count, entry, _] = record(self.irfs, index)?;
        Some(Irf { sample_first, sample_count, entry })
    }

    /// Every IRF in `[first, first + count)` must belong to palette entry `entry`.
    pub(crate) fn check_entry(&self, first: u32, count: u32, entry: u32) -> QvResult<()> {
        (first..first.saturating_add(count)).try_for_each(|j| match self.irf(j) {
            Some(irf) if irf.entry == entry => Ok(()),
            _ => Err(MALFORMED),
        })
    }
}
