//! `MIXW`: which palette entries are hits between two others, at which weight.

use quaver::sections::mixes::{NO_MIX, TAG};

use super::{Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: TAG, key: "mixes", scene_default: Choice::On, accepts_auto: false, encode };

/// Written only when some entry is a mix level.
fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let excitations = &cx.data.excitations;
    if excitations.iter().all(|x| x.mix.is_none()) {
        return Ok(None);
    }
    let mut bytes = Vec::with_capacity(12 * excitations.len());
    for x in excitations {
        let (a, b, w) = x.mix.unwrap_or((NO_MIX, NO_MIX, 0.0));
        for word in [a, b, w.to_bits()] {
            bytes.extend_from_slice(&word.to_le_bytes());
        }
    }
    Ok(Some(bytes))
}
