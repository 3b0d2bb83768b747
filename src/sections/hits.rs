//! `HITS`: where each excitation lands and what it moves (optional, since v1.10), so a
//! game's contact (a point and an impulse) chooses what plays (`crate::hit`).
//!
//! ```text
//! [E] × (f32 center[3], f32 radius, f32 direction[3], f32 momentum)
//!     center: the impulse's centroid at rest (weighted by |I| per vertex), radius: the
//!     farthest struck vertex from it, direction: the unit total impulse Σ I, momentum:
//!     |Σ I| in N·s at strength 1 (the designer's Δv)
//! ```
//!
//! Validation: every float finite and plausible, radius and momentum ≥ 0, the direction
//! a unit vector (within 10⁻³) where the momentum is positive and zero where it is zero.

use crate::bytes::{exact, f32s, product};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, fourcc, slot, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"HITS");

/// Without it (or in a build without `hits`) `qv_player_hit` answers
/// MISSING_SECTION (UNSUPPORTED_FEATURE); playback does not depend on it.
pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 10, built: cfg!(feature = "hits"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

const RECORD: usize = 8;

/// Where excitation e lands and what it moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landing {
    pub center: [f32; 3],
    pub radius_m: f32,
    pub direction: [f32; 3],
    /// |Σ I| at strength 1, N·s.
    pub momentum_n_s: f32,
}

fn layout<'a>(bytes: &'a [u8], m: &Meta) -> QvResult<&'a [f32]> {
    f32s(exact(Some(bytes), product(&[m.excitation_count as u64, 4 * RECORD as u64])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let values = layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    all_plausible(values)?;
    for record in values.chunks_exact(RECORD) {
        let &[_, _, _, radius, dx, dy, dz, momentum] = record else { return Err(MALFORMED) };
        let length = libm::sqrtf(dx * dx + dy * dy + dz * dz);
        let direction_ok = if momentum > 0.0 { (length - 1.0).abs() <= 1e-3 } else { length == 0.0 };
        if radius < 0.0 || momentum < 0.0 || !direction_ok {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

impl Portrait<'_> {
    /// Where excitation `index` lands, when `HITS` is stored and built.
    pub fn landing(&self, index: u32) -> Option<Landing> {
        if !INFO.built {
            return None;
        }
        let values = layout(self.slot(SLOT)?, &self.meta).ok()?;
        let at = (index as usize).checked_mul(RECORD)?;
        match values.get(at..at.checked_add(RECORD)?)? {
            &[cx, cy, cz, radius_m, dx, dy, dz, momentum_n_s] => Some(Landing { center: [cx, cy, cz], radius_m, direction: [dx, dy, dz], momentum_n_s }),
            _ => None,
        }
    }

    /// Whether the portrait stores landings (and this build reads them).
    pub fn has_landings(&self) -> bool {
        INFO.built && self.slot(SLOT).is_some()
    }
}
