//! `MIXW`: mix levels (optional, since v1.8). A hit between two excitations of one force,
//! (1 − w) Δv_a + w Δv_b, may be baked at a few weights w as extra palette entries
//! (appended after the declared ones); this section says which entries those are.
//!
//! ```text
//! [E] × (u32 a, u32 b, f32 w)   per excitation: for a mix level, the two entries it
//!                               mixes and the weight of b it was baked with; for
//!                               any other entry (NO_MIX, NO_MIX, 0)
//! ```
//!
//! Validation: at most `MAX_ENTRIES` excitations; a level's a and b are distinct
//! entries that are not levels themselves, under the level's force; w is finite, in
//! (0, 1), and no two levels of one pair (in either order: (b, a, 1 − w) is the same
//! point) share it. The player finds the two levels around a requested weight by a scan
//! of the E records, so the cap bounds that work and the quadratic check on open.

use crate::bytes::{exact, product, u32s};
use crate::sections::meta::Meta;
use crate::sections::{fourcc, slot, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::{QvResult, Status};

pub const TAG: u32 = fourcc(b"MIXW");

/// Without it (or in a build without `mixes`) `excite_mix` blends the two excitations'
/// own responses: playback stays valid.
pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 8, built: cfg!(feature = "mixes"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// The `a` and `b` of an entry that is not a mix level.
pub const NO_MIX: u32 = u32::MAX;

/// Most excitations a portrait with mix levels may have.
pub const MAX_ENTRIES: u32 = 1024;

fn layout<'a>(bytes: &'a [u8], m: &Meta) -> QvResult<&'a [u32]> {
    u32s(exact(Some(bytes), product(&[m.excitation_count as u64, 12])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let table = layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    let e = p.meta().excitation_count;
    if e > MAX_ENTRIES {
        return Err(MALFORMED);
    }
    let record = |x: u32| -> (u32, u32, f32) {
        let at = 3 * x as usize;
        (table[at], table[at + 1], f32::from_bits(table[at + 2]))
    };
    let force = |i: u32| p.excitation(i).map(|ex| ex.force);
    for x in 0..e {
        let (a, b, w) = record(x);
        if (a, b) == (NO_MIX, NO_MIX) {
            if w.to_bits() != 0 {
                return Err(MALFORMED);
            }
            continue;
        }
        if !w.is_finite() {
            return Err(Status::QV_ERROR_NOT_FINITE);
        }
        if !(w > 0.0 && w < 1.0) || a >= e || b >= e || a == b || record(a).0 != NO_MIX || record(b).0 != NO_MIX {
            return Err(MALFORMED);
        }
        if force(a) != force(x) || force(b) != force(x) {
            return Err(MALFORMED);
        }
        let twin = (0..x).any(|y| {
            let (c, d, v) = record(y);
            (c, d, v) == (a, b, w) || (c, d, v) == (b, a, 1.0 - w)
        });
        if twin {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

/// The baked weights around a requested one, between two entries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MixBracket {
    /// The entry at the nearest baked weight at or below the request (a itself at 0),
    /// and the one at or above it (b itself at 1).
    pub below: u32,
    pub above: u32,
    /// Weight of `above` in a linear blend between the two.
    pub weight: f32,
}

impl Portrait<'_> {
    /// (a, b, w) of a mix level; `None` for any other entry (and without `MIXW`).
    pub fn mix_of(&self, index: u32) -> Option<(u32, u32, f32)> {
        let table = self.mixes()?;
        let at = (index as usize).checked_mul(3)?;
        match table.get(at..at.checked_add(3)?)? {
            &[a, b, w] if a != NO_MIX => Some((a, b, f32::from_bits(w))),
            _ => None,
        }
    }

    /// The entries whose baked weights bracket `weight` (in [0, 1]) on the way from
    /// `a` (weight 0) to `b` (weight 1): the two ends alone without levels of the pair.
    pub fn mix_bracket(&self, a: u32, b: u32, weight: f32) -> MixBracket {
        let (mut below, mut above) = ((a, 0.0f32), (b, 1.0f32));
        for (x, record) in (0u32..).zip(self.mixes().unwrap_or(&[]).chunks_exact(3)) {
            // Plain entries hold NO_MIX, which names no entry, so they never match.
            let &[c, d, w] = record else { continue };
            let w = if (c, d) == (a, b) {
                f32::from_bits(w)
            } else if (c, d) == (b, a) {
                1.0 - f32::from_bits(w)
            } else {
                continue;
            };
            if w <= weight && w > below.1 {
                below = (x, w);
            }
            if w >= weight && w < above.1 {
                above = (x, w);
            }
        }
        let local = if above.1 > below.1 { (weight - below.1) / (above.1 - below.1) } else { 0.0 };
        MixBracket { below: below.0, above: above.0, weight: local.clamp(0.0, 1.0) }
    }

    fn mixes(&self) -> Option<&[u32]> {
        if !INFO.built {
            return None;
        }
        layout(self.slot(SLOT)?, &self.meta).ok()
    }
}
