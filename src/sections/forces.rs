//! `FORC`: per force k a record (its continuation IRFs), then the reduced rest states
//! R_k, f32 [K][r] (required).

use crate::bytes::{exact, f32s, product, record, u32s, RECORD_SIZE};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, in_range, Portrait, MALFORMED};
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"FORC");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

/// (records, rest states).
pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<(&'a [u32], &'a [f32])> {
    let k = m.force_count as u64;
    let table = product(&[k, RECORD_SIZE as u64])?;
    let body = exact(bytes, table + product(&[k, m.reduced_dim as u64, 4])?)?;
    let (records, rest) = body.split_at(table);
    Ok((u32s(records)?, f32s(rest)?))
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    all_plausible(p.force_rest)?;
    let m = p.meta();
    for k in 0..m.force_count {
        let [first, count, reserved_a, reserved_b] = record(p.forces, k).ok_or(MALFORMED)?;
        if !in_range(first, count, m.irf_count) || reserved_a != 0 || reserved_b != 0 {
            return Err(MALFORMED);
        }
        p.check_entry(first, count, m.excitation_count + k)?;
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    /// Continuation IRFs of force k: (first, count).
    pub fn continuations(&self, force: u32) -> Option<(u32, u32)> {
        let [first, count, _, _] = record(self.forces, force)?;
        Some((first, count))
    }

    /// Reduced rest state q of force k (its velocity is zero).
    pub fn force_rest(&self, force: u32) -> Option<&'a [f32]> {
        let r = self.reduced_dim();
        let start = (force as usize).checked_mul(r)?;
        self.force_rest.get(start..start.checked_add(r)?)
    }
}
