//! `TVEL`: q̇ samples in the trajectory's encoding, for cubic playback.

use super::{core, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::velocities::TAG, key: "velocities", scene_default: Choice::On, accepts_auto: false, encode };

fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    Ok(Some(core::samples(cx, |irf| &irf.qdot)))
}
