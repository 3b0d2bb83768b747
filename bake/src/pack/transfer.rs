//! `XFER`: radiance transfer (AO, bent normals) as a basis and a map from q.

use super::{f32_bytes, Choice, Context, PackError, Section, Writer};

/// Largest transfer rank a portrait may store (the player's stack holds its coordinates).
pub const MAX_RANK: usize = quaver::sections::transfer::MAX_RANK as usize;

/// What `XFER` stores: transfer(q) = rest + basis · c, c = map · φ(q − q0) with φ the
/// monomials of `order` ≤ 2 (`features`).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferData {
    /// Values per vertex: 1 (AO) or 4 (AO, bent normal xyz).
    pub channels: usize,
    pub rank: usize,
    pub order: usize,
    /// The expansion point: force 0's rest state, where transfer is `rest` exactly.
    pub q0: Vec<f32>,
    /// [channel][vertex], ray-cast at q0.
    pub rest: Vec<f32>,
    /// [channel][mode][vertex].
    pub basis: Vec<f32>,
    /// [rank][feature_count(r, order)].
    pub map: Vec<f32>,
}

/// Monomials of degree 1 to `order` (≤ 2) in r variables: the map's columns.
pub fn feature_count(r: usize, order: usize) -> usize {
    if order == 2 {
        r + r * (r + 1) / 2
    } else {
        r
    }
}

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
