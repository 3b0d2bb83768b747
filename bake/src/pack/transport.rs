//! `LTRN`: each force's linear dynamics, for mismatches carried forward in time.

use super::{f32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::transport::TAG, key: "transport", scene_default: Choice::On, accepts_auto: false, encode };

/// Written only when every force has its dynamics (the simulator could linearise).
fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let forces = &cx.data.forces;
    if forces.iter().any(|f| f.transport.is_empty()) {
        return Ok(None);
    }
    Ok(Some(f32_bytes(&forces.iter().flat_map(|f| f.transport.iter().copied()).collect::<Vec<f32>>())))
}
