//! `TVEL`: trajectory samples of q̇, shaped and encoded like `TRAJ` (optional). With it
//! the player interpolates cubic Hermite; without it, linear.

use crate::sections::trajectory::check_samples;
use crate::sections::Portrait;
use crate::sections::{fourcc, SectionInfo, Unbuilt};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"TVEL");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 0, built: cfg!(feature = "velocities"), unbuilt: Unbuilt::Refuse, validate };

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    match p.velocities {
        Some(v) => check_samples(v, p.meta().encoding),
        None => Ok(()),
    }
}
