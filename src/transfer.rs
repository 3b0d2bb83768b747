//! Radiance transfer at a reduced state, from `XFER`: transfer coordinates
//! c = W φ(q − q0), then per vertex rest + basis · c.

use crate::sections::transfer::{Transfer, MAX_RANK};
use crate::sections::{in_range, Portrait};
use crate::status::{QvResult, Status};

/// The transfer coordinates c at `q` (the first `rank` entries of the result), or zeros
/// (the rest transfer) where they would not be finite.
pub fn coordinates(t: &Transfer<'_>, q: &[f32]) -> [f32; MAX_RANK as usize] {
    let mut c = [0.0f32; MAX_RANK as usize];
    let features = t.map.len() / t.rank as usize;
    for (ck, row) in c.iter_mut().zip(t.map.chunks_exact(features)) {
        let d = |i: usize| q[i] - t.q0[i];
        let mut acc = 0.0f32;
        for (i, w) in row.iter().take(t.q0.len()).enumerate() {
            acc += w * d(i);
        }
        if t.order == 2 {
            let mut w = row[t.q0.len()..].iter();
            for i in 0..t.q0.len() {
                let di = d(i);
                for j in i..t.q0.len() {
                    acc += w.next().copied().unwrap_or(0.0) * (di * d(j));
                }
            }
        }
        *ck = acc;
    }
    if c.iter().any(|x| !x.is_finite()) {
        c = [0.0; MAX_RANK as usize];
    }
    c
}

/// Which values `transfer` writes per vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channels {
    /// Every stored channel: AO, or AO and the bent normal xyz.
    All,
    /// AO alone, one float per vertex (reads a quarter of a 4-channel basis).
    AmbientOcclusion,
}

/// Vertices per tile: a tile's sums stay in registers or L1 while each mode's column
/// streams past.
const TILE: usize = 64;

/// Transfer of vertices `first .. first + count` at reduced state `q` into `out`,
/// per vertex the `channels` asked for; `out` is untouched on error.
pub fn transfer(portrait: &Portrait<'_>, q: &[f32], first: u32, count: u32, channels: Channels, out: &mut [f32]) -> QvResult<()> {
    if !cfg!(feature = "transfer") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    let t = portrait.transfer().ok_or(Status::QV_ERROR_MISSING_SECTION)?;
    let v = portrait.meta().vertex_count;
    if !in_range(first, count, v) {
        return Err(Status::QV_ERROR_OUT_OF_RANGE);
    }
    let ch = match channels {
        Channels::All => t.channels as usize,
        Channels::AmbientOcclusion => 1,
    };
    let out = out.get_mut(..count as usize * ch).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
    let c = coordinates(&t, q);
    let (v, rank, first, count) = (v as usize, t.rank as usize, first as usize, count as usize);
    let mut sums = [0.0f32; TILE];
    for k in 0..ch {
        let (rest, basis) = (&t.rest[k * v..][..v], &t.basis[k * rank * v..][..rank * v]);
        let mut start = first;
        while start < first + count {
            let n = TILE.min(first + count - start);
            let sums = &mut sums[..n];
            sums.copy_from_slice(&rest[start..start + n]);
            // Mode by mode over the tile: the same additions in the same order for
            // every vertex, whatever vector width the compiler picks.
            for (column, &cj) in basis.chunks_exact(v).zip(&c[..rank]) {
                for (s, u) in sums.iter_mut().zip(&column[start..start + n]) {
                    *s += u * cj;
                }
            }
            for (i, s) in sums.iter().enumerate() {
                out[(start - first + i) * ch + k] = *s;
            }
            start += n;
        }
    }
    for cell in out.chunks_exact_mut(ch) {
        cell[0] = cell[0].clamp(0.0, 1.0);
        if ch == 4 {
            let n2 = cell[1] * cell[1] + cell[2] * cell[2] + cell[3] * cell[3];
            if n2 > 0.0 && n2.is_finite() {
                let inv = 1.0 / libm::sqrtf(n2);
                cell[1..].iter_mut().for_each(|x| *x *= inv);
            } else {
                cell[1..].iter_mut().for_each(|x| *x = 0.0);
            }
        }
    }
    Ok(())
}
