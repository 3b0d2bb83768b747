//! `STRN`: strength families (optional, since v1.6). A parametric excitation is baked as
//! several palette entries, one per sampled strength: the designer's entry and extra
//! entries appended after the declared ones. This section ties them together.
//!
//! ```text
//! [E] × (u32 family, f32 strength)   per excitation: the index of its family's first
//!                                    entry (itself for an excitation alone) and the
//!                                    multiple of the designer's Δv it was baked with
//! ```
//!
//! Validation: at most `MAX_ENTRIES` excitations; every family index names an entry
//! that is its own family; a family's entries share one force; strengths are finite,
//! positive, at most 10⁶ and distinct within a family. The player finds the two sampled
//! strengths around a requested one by a scan of the E records (a palette: tens of
//! entries), so the cap bounds that work and the quadratic check on open.

use crate::bytes::{exact, product, u32s};
use crate::sections::meta::Meta;
use crate::sections::{fourcc, slot, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::{QvResult, Status};

pub const TAG: u32 = fourcc(b"STRN");

/// Without it (or in a build without `strengths`) every excitation has the one strength
/// 1 and `excite_scaled` clamps to it: playback stays valid.
pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 6, built: cfg!(feature = "strengths"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// Largest strength a portrait may store.
const MAX_STRENGTH: f32 = 1.0e6;

/// Most excitations a portrait with strength families may have.
pub const MAX_ENTRIES: u32 = 1024;

fn layout<'a>(bytes: &'a [u8], m: &Meta) -> QvResult<&'a [u32]> {
    u32s(exact(Some(bytes), product(&[m.excitation_count as u64, 8])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let table = layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    let e = p.meta().excitation_count;
    if e > MAX_ENTRIES {
        return Err(MALFORMED);
    }
    for x in 0..e {
        let (family, strength) = p.strength_of(x).ok_or(MALFORMED)?;
        if !strength.is_finite() {
            return Err(Status::QV_ERROR_NOT_FINITE);
        }
        if !(strength > 0.0 && strength <= MAX_STRENGTH) || family >= e || p.strength_of(family).map(|(f, _)| f) != Some(family) {
            return Err(MALFORMED);
        }
        let force = |i: u32| p.excitation(i).map(|ex| ex.force);
        if force(x) != force(family) {
            return Err(MALFORMED);
        }
        let twin = table.chunks_exact(2).take(x as usize).any(|rec| rec[0] == family && f32::from_bits(rec[1]) == strength);
        if twin {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

/// The sampled strengths around a requested one, within one family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracket {
    /// The entry at the nearest sampled strength at or below the request (after
    /// clamping), and the one at or above it; equal when the request hits a sample.
    pub below: u32,
    pub above: u32,
    /// Weight of `above` in a linear blend: (s − s_below) / (s_above − s_below), 0 when
    /// the two are one entry.
    pub weight: f32,
    /// The request clamped to the family's range [lowest, highest sampled strength].
    pub strength: f32,
}

impl Portrait<'_> {
    /// (family, strength) of excitation `index`: (index, 1) without `STRN`.
    pub fn strength_of(&self, index: u32) -> Option<(u32, f32)> {
        if index >= self.meta.excitation_count {
            return None;
        }
        let Some(table) = self.strengths() else {
            return Some((index, 1.0));
        };
        let at = (index as usize).checked_mul(2)?;
        match table.get(at..at.checked_add(2)?)? {
            &[family, bits] => Some((family, f32::from_bits(bits))),
            _ => None,
        }
    }

    /// The lowest and highest strength excitation `index`'s family was baked with.
    pub fn strength_range(&self, index: u32) -> Option<(f32, f32)> {
        let (family, _) = self.strength_of(index)?;
        let mut range = (f32::INFINITY, f32::NEG_INFINITY);
        for x in 0..self.meta.excitation_count {
            let (f, s) = self.strength_of(x)?;
            if f == family {
                range = (range.0.min(s), range.1.max(s));
            }
        }
        Some(range)
    }

    /// The family entries whose strengths bracket `strength` (clamped to the family's
    /// range), for a finite, non-negative request.
    pub fn bracket(&self, index: u32, strength: f32) -> Option<Bracket> {
        let (family, _) = self.strength_of(index)?;
        let (lo, hi) = self.strength_range(index)?;
        let s = strength.clamp(lo, hi);
        let (mut below, mut above) = ((family, f32::NEG_INFINITY), (family, f32::INFINITY));
        for x in 0..self.meta.excitation_count {
            let (f, sx) = self.strength_of(x)?;
            if f != family {
                continue;
            }
            if sx <= s && sx > below.1 {
                below = (x, sx);
            }
            if sx >= s && sx < above.1 {
                above = (x, sx);
            }
        }
        let weight = if above.1 > below.1 { (s - below.1) / (above.1 - below.1) } else { 0.0 };
        Some(Bracket { below: below.0, above: above.0, weight: weight.clamp(0.0, 1.0), strength: s })
    }

    fn strengths(&self) -> Option<&[u32]> {
        if !INFO.built {
            return None;
        }
        layout(self.slot(SLOT)?, &self.meta).ok()
    }
}
