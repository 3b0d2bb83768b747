//! `XFER`: radiance transfer (AO, bent normals) as a basis and a map from q.

use super::{f32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::transfer::TAG, key: "transfer", scene_default: Choice::Off, accepts_auto: false, encode };

/// Written when the bake computed transfer (`[output] transfer = true` and triangles).
fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let Some(t) = &cx.data.transfer else { return Ok(None) };
    let mut bytes: Vec<u8> = [t.channels as u32, t.rank as u32, t.order as u32, 0].iter().flat_map(|x| x.to_le_bytes()).collect();
    for part in [&t.q0, &t.rest, &t.basis, &t.map] {
        bytes.extend(f32_bytes(part));
    }
    Ok(Some(bytes))
}
