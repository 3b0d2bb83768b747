//! `STRN`: which palette entries are one excitation baked at several strengths.

use super::{Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::strengths::TAG, key: "strengths", scene_default: Choice::On, accepts_auto: false, encode };

/// Written only when some excitation has a strength family.
fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let excitations = &cx.data.excitations;
    if excitations.iter().all(|x| x.strength.is_none()) {
        return Ok(None);
    }
    let mut bytes = Vec::with_capacity(8 * excitations.len());
    for (i, x) in excitations.iter().enumerate() {
        let (family, strength) = x.strength.unwrap_or((i as u32, 1.0));
        bytes.extend_from_slice(&family.to_le_bytes());
        bytes.extend_from_slice(&strength.to_le_bytes());
    }
    Ok(Some(bytes))
}
