//! `TRAJ`: trajectory samples of q, [S][r] in the portrait's encoding (required), and
//! the decoding of any stored sample (of `TRAJ`, or of `TVEL` for q̇).

use crate::bytes::{exact, f16_to_f32, f32s, product, u16s};
use crate::format::Encoding;
use crate::sections::meta::Meta;
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::sections::{plausible, Portrait};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"TRAJ");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate };

/// Stored trajectory values of one kind (positions q or velocities q̇).
#[derive(Clone, Copy)]
pub(crate) enum Samples<'a> {
    F32(&'a [f32]),
    /// f16 or fixed16, by `Meta::encoding`.
    Half(&'a [u16]),
}

/// Samples of `TRAJ` or `TVEL`: both are [S][r] values of the portrait's encoding.
pub(crate) fn layout<'a>(bytes: Option<&'a [u8]>, m: &Meta) -> QvResult<Samples<'a>> {
    let b = exact(bytes, product(&[m.sample_count as u64, m.reduced_dim as u64, m.encoding.value_size() as u64])?)?;
    Ok(match m.encoding {
        Encoding::F32 => Samples::F32(f32s(b)?),
        Encoding::F16 | Encoding::Fixed16 => Samples::Half(u16s(b)?),
    })
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    check_samples(p.trajectory, p.meta().encoding)
}

/// Every decoded value plausible (fixed16 is finite by construction; `QSCL` checks its
/// scales).
pub(crate) fn check_samples(samples: Samples<'_>, encoding: Encoding) -> QvResult<()> {
    match (samples, encoding) {
        (Samples::F32(values), _) => values.iter().try_for_each(|&x| plausible(x)),
        (Samples::Half(raw), Encoding::F16) => raw.iter().try_for_each(|&h| plausible(f16_to_f32(h))),
        (Samples::Half(_), _) => Ok(()),
    }
}

impl Portrait<'_> {
    /// True when the portrait stores velocity samples (cubic Hermite playback).
    pub fn has_velocities(&self) -> bool {
        self.velocities.is_some()
    }

    /// Writes sample `s` of IRF `j`'s q (or q̇, when `velocity`) into `out[..r]`.
    /// Returns false when the portrait has no such sample (or no velocities).
    pub fn sample(&self, j: u32, s: u32, velocity: bool, out: &mut [f32]) -> bool {
        let r = self.reduced_dim();
        let Some(irf) = self.irf(j) else { return false };
        if s >= irf.sample_count {
            return false;
        }
        let samples = if velocity { self.velocities } else { Some(self.trajectory) };
        let Some(samples) = samples else { return false };
        let Some(out) = out.get_mut(..r) else { return false };
        let Some(row) = (irf.sample_first as usize).checked_add(s as usize).and_then(|i| i.checked_mul(r)) else {
            return false;
        };
        let Some(end) = row.checked_add(r) else { return false };
        match samples {
            Samples::F32(values) => match values.get(row..end) {
                Some(src) => out.copy_from_slice(src),
                None => return false,
            },
            Samples::Half(raw) => {
                let Some(src) = raw.get(row..end) else { return false };
                match self.meta.encoding {
                    Encoding::F16 => out.iter_mut().zip(src).for_each(|(o, &h)| *o = f16_to_f32(h)),
                    _ => {
                        let Some(scale) = self.scale_row(j, velocity) else { return false };
                        for ((o, &h), &sc) in out.iter_mut().zip(src).zip(scale) {
                            *o = (h as i16) as f32 * sc;
                        }
                    }
                }
            }
        }
        true
    }

    /// Coordinate `k` of sample `s` of IRF `j`'s q, decoded as `sample` decodes it.
    pub fn sample_value(&self, j: u32, s: u32, k: usize) -> Option<f32> {
        let r = self.reduced_dim();
        let irf = self.irf(j)?;
        if s >= irf.sample_count || k >= r {
            return None;
        }
        let at = (irf.sample_first as usize).checked_add(s as usize)?.checked_mul(r)?.checked_add(k)?;
        match self.trajectory {
            Samples::F32(values) => values.get(at).copied(),
            Samples::Half(raw) => {
                let h = *raw.get(at)?;
                match self.meta.encoding {
                    Encoding::F16 => Some(f16_to_f32(h)),
                    _ => Some((h as i16) as f32 * *self.scale_row(j, false)?.get(k)?),
                }
            }
        }
    }
}
