//! `NAME`: excitation names, `u32 offsets[E + 1]` then UTF-8 bytes (optional). Used by
//! `qv_portrait_find_excitation` and `qv_portrait_excitation_name`.

use crate::bytes::u32_at;
use crate::sections::{fourcc, slot, SectionInfo, Unbuilt};
use crate::sections::{Portrait, MALFORMED};
use crate::status::{QvResult, Status};

pub const TAG: u32 = fourcc(b"NAME");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 0, built: cfg!(feature = "names"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// Offsets contiguous from 0, every name non-empty, free of NUL and valid UTF-8.
fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let e = p.meta().excitation_count;
    let names = p.names().ok_or(MALFORMED)?;
    if names.len() < (e as usize + 1) * 4 {
        return Err(MALFORMED);
    }
    let mut previous = 0;
    for x in 0..e {
        let name = p.name_bytes(x).ok_or(MALFORMED)?;
        let start = p.name_offset(x).ok_or(MALFORMED)?;
        if start != previous || name.is_empty() || name.contains(&0) || core::str::from_utf8(name).is_err() {
            return Err(MALFORMED);
        }
        previous = start + name.len();
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    fn names(&self) -> Option<&'a [u8]> {
        if INFO.built {
            self.slot(SLOT)
        } else {
            None
        }
    }

    /// Name of excitation `index`, if the portrait stores names.
    pub fn name(&self, index: u32) -> Option<&'a str> {
        core::str::from_utf8(self.name_bytes(index)?).ok()
    }

    /// Index of the excitation called `name`. `Err(MISSING_SECTION)` without names.
    pub fn find_excitation(&self, name: &[u8]) -> QvResult<u32> {
        if !INFO.built {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        if self.names().is_none() {
            return Err(Status::QV_ERROR_MISSING_SECTION);
        }
        (0..self.meta.excitation_count).find(|&x| self.name_bytes(x) == Some(name)).ok_or(Status::QV_ERROR_NOT_FOUND)
    }

    fn name_offset(&self, index: u32) -> Option<usize> {
        u32_at(self.names()?, (index as usize).checked_mul(4)?).ok().map(|o| o as usize)
    }

    fn name_bytes(&self, index: u32) -> Option<&'a [u8]> {
        let names = self.names()?;
        let table = (self.meta.excitation_count as usize).checked_add(1)?.checked_mul(4)?;
        let start = self.name_offset(index)?;
        let end = u32_at(names, (index as usize).checked_add(1)?.checked_mul(4)?).ok()? as usize;
        names.get(table..)?.get(start..end)
    }
}
