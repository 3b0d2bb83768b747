//! `NAME`: the excitation names, for lookup by name.

use super::{u32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::names::TAG, key: "names", scene_default: Choice::On, accepts_auto: false, encode };

fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let mut offsets = vec![0u32];
    let mut text = Vec::new();
    for x in &cx.data.excitations {
        text.extend_from_slice(x.name.as_bytes());
        offsets.push(text.len() as u32);
    }
    let mut out = u32_bytes(&offsets);
    out.extend(text);
    Ok(Some(out))
}
