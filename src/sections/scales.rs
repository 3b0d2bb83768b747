//! `QSCL`: per-IRF dequantisation scales, f32 [N][2][r] (r for q, then r for q̇);
//! present exactly when the encoding is fixed16, and then required.

use crate::bytes::{exact, f32s, product};
use crate::format::Encoding;
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, plausible, Portrait, MALFORMED};
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"QSCL");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<&'a [f32]> {
    match (m.encoding, bytes) {
        (Encoding::Fixed16, scales) => f32s(exact(scales, product(&[m.irf_count as u64, 2, m.reduced_dim as u64, 4])?)?),
        (_, None) => Ok(&[]),
        (_, Some(_)) => Err(MALFORMED),
    }
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    all_plausible(p.scales)?;
    // The largest decoded value is 32768 × scale.
    p.scales.iter().try_for_each(|&s| plausible(s * 32768.0))
}

impl<'a> Portrait<'a> {
    pub(crate) fn scale_row(&self, j: u32, velocity: bool) -> Option<&'a [f32]> {
        let r = self.reduced_dim();
        let base = (j as usize).checked_mul(2 * r)?.checked_add(if velocity { r } else { 0 })?;
        self.scales.get(base..base.checked_add(r)?)
    }
}
