//! `XFER`: radiance transfer coparameterized with the deformation (optional, since
//! v1.7): ambient occlusion, optionally with a bent normal, per render vertex as an
//! affine function of a transfer basis whose coordinates are a polynomial in q.
//!
//! ```text
//! u32 channels      1 (AO) or 4 (AO, bent normal xyz)
//! u32 rank          r_t, 1..=MAX_RANK
//! u32 order         1: c = W (q − q0); 2: the products (q − q0)_i (q − q0)_j, i ≤ j,
//!                   i outer, follow the linear terms (r ≤ MAX_QUADRATIC_DIM)
//! u32 reserved      0
//! f32 q0[r]                         the expansion point (force 0's rest state)
//! f32 rest[channels][V]             the transfer at q0, channel by channel
//! f32 basis[channels][r_t][V]       mode by mode: AO alone reads the first block,
//!                                   each mode a contiguous multiply-add over vertices
//! f32 map[r_t][F]                   F = r, or r + r(r + 1)/2 for order 2
//! ```
//!
//! transfer(q) = rest + basis · (map · φ(q − q0)); AO is clamped to [0, 1] and the bent
//! normal normalised (left zero where it vanishes).

use crate::bytes::{exact, f32s, product, u32_at};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, fourcc, slot, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"XFER");

/// Without it playback is unchanged; `transfer` reports the feature or section missing.
pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 7, built: cfg!(feature = "transfer"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// Most transfer modes (the player keeps the coordinates on its stack).
pub const MAX_RANK: u32 = 64;

/// Largest r with a quadratic map (its F grows as r²/2).
pub const MAX_QUADRATIC_DIM: u32 = 64;

const HEADER: usize = 16;

/// The stored transfer, split into its arrays.
#[derive(Clone, Copy, Debug)]
pub struct Transfer<'a> {
    pub channels: u32,
    pub rank: u32,
    pub order: u32,
    pub q0: &'a [f32],
    /// [channels][V]
    pub rest: &'a [f32],
    /// [channels][rank][V]
    pub basis: &'a [f32],
    /// [rank][features]
    pub map: &'a [f32],
}

/// Terms of the map: r, or r + r(r + 1)/2 for order 2.
pub const fn feature_count(r: u32, order: u32) -> u64 {
    let r = r as u64;
    if order == 2 {
        r + r * (r + 1) / 2
    } else {
        r
    }
}

fn layout<'a>(bytes: &'a [u8], m: &Meta) -> QvResult<Transfer<'a>> {
    let (channels, rank, order) = (u32_at(bytes, 0)?, u32_at(bytes, 4)?, u32_at(bytes, 8)?);
    let r = m.reduced_dim;
    let shape_ok =
        matches!(channels, 1 | 4) && (1..=MAX_RANK).contains(&rank) && (order == 1 || (order == 2 && r <= MAX_QUADRATIC_DIM)) && u32_at(bytes, 12)? == 0;
    if !shape_ok {
        return Err(MALFORMED);
    }
    let v = m.vertex_count as u64;
    let (q0, rest, basis, map) =
        (r as u64, v * channels as u64, product(&[v, channels as u64, rank as u64])? as u64, product(&[rank as u64, feature_count(r, order)])? as u64);
    let floats = f32s(exact(bytes.get(HEADER..), product(&[q0 + rest + basis + map, 4])?)?)?;
    let (q0, floats) = floats.split_at(q0 as usize);
    let (rest, floats) = floats.split_at(rest as usize);
    let (basis, map) = floats.split_at(basis as usize);
    Ok(Transfer { channels, rank, order, q0, rest, basis, map })
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let t = layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    [t.q0, t.rest, t.basis, t.map].into_iter().try_for_each(all_plausible)
}

impl<'a> Portrait<'a> {
    /// The stored transfer, when present and built with `transfer`.
    pub fn transfer(&self) -> Option<Transfer<'a>> {
        if !INFO.built {
            return None;
        }
        layout(self.slot(SLOT)?, &self.meta).ok()
    }
}
