//! `BNDS`: extents for conservative bounds (optional, v1.1), f32: per mode the largest
//! |U_vi| per axis (r × 3), then a box (min xyz, max xyz) per force rest state (K × 6)
//! and per IRF over all its samples (N × 6), each as the player reconstructs them.

use crate::bytes::f32s;
use crate::sections::meta::Meta;
use crate::sections::{fourcc, slot, SectionInfo, Unbuilt};
use crate::sections::{plausible, Portrait, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"BNDS");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 1, built: cfg!(feature = "bounds"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

#[derive(Clone, Copy)]
pub struct Bounds<'a> {
    pub(crate) mode_extent: &'a [f32],
    force_boxes: &'a [f32],
    irf_boxes: &'a [f32],
}

/// Which stored box a state is measured from.
#[derive(Clone, Copy)]
pub enum Reference {
    /// The rest state of a force.
    Rest(u32),
    /// Sample `s` of IRF `j`.
    Sample { irf: u32, sample: u32 },
}

impl<'a> Bounds<'a> {
    fn layout(bytes: &'a [u8], m: &Meta) -> QvResult<Self> {
        let floats = f32s(bytes)?;
        let (r, k, n) = (m.reduced_dim as usize * 3, m.force_count as usize * 6, m.irf_count as usize * 6);
        if floats.len() != r + k + n {
            return Err(MALFORMED);
        }
        let (mode_extent, rest) = floats.split_at(r);
        let (force_boxes, irf_boxes) = rest.split_at(k);
        Ok(Self { mode_extent, force_boxes, irf_boxes })
    }

    /// The stored box (min xyz, max xyz) of `reference`.
    pub(crate) fn reference_box(&self, reference: Reference) -> Option<&'a [f32]> {
        let (table, index) = match reference {
            Reference::Rest(k) => (self.force_boxes, k),
            Reference::Sample { irf, .. } => (self.irf_boxes, irf),
        };
        let at = (index as usize).checked_mul(6)?;
        table.get(at..at.checked_add(6)?)
    }
}

/// Finite, extents ≥ 0, every box's min ≤ max.
fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let b = Bounds::layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    for &e in b.mode_extent {
        plausible(e)?;
        if e < 0.0 {
            return Err(MALFORMED);
        }
    }
    for corners in b.force_boxes.chunks_exact(6).chain(b.irf_boxes.chunks_exact(6)) {
        corners.iter().try_for_each(|&x| plausible(x))?;
        if (0..3).any(|a| corners[a] > corners[a + 3]) {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    /// Bake-time extents, when stored and built with `bounds`.
    pub fn bounds(&self) -> Option<Bounds<'a>> {
        if !INFO.built {
            return None;
        }
        Bounds::layout(self.slot(SLOT)?, &self.meta).ok()
    }
}
