//! Radiance transfer at a reduced state, from `XFER`: transfer coordinates
//! c = W φ(q − q0), then per vertex rest + basis · c.

use crate::sections::transfer::{Transfer, MAX_RANK};
use crate::sections::{in_range, Portrait};
use crate::status::{QvResult, Status};

/// The portrait's transfer, or why there is none: the section missing, or the player
/// built without `transfer`.
pub fn stored<'a>(portrait: &Portrait<'a>) -> QvResult<Transfer<'a>> {
    if !cfg!(feature = "transfer") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    portrait.transfer().ok_or(Status::QV_ERROR_MISSING_SECTION)
}

/// Most terms a map may have: r ≤ 1024 linear ones, or 64 + 64·65/2 quadratic ones.
const MAX_FEATURES: usize = 2144;

/// The transfer coordinates c at `q` (the first `rank` entries of the result), or zeros
/// (the rest transfer) where they would not be finite.
pub fn coordinates(t: &Transfer<'_>, q: &[f32]) -> [f32; MAX_RANK as usize] {
    let mut c = [0.0f32; MAX_RANK as usize];
    let r = t.q0.len();
    let features = t.map.len() / t.rank as usize;
    // φ = (d, then d_i d_j for i ≤ j), d = q − q0, as `XFER` orders the map's columns.
    let mut phi = [0.0f32; MAX_FEATURES];
    let Some(phi) = phi.get_mut(..features) else { return c };
    for ((p, a), b) in phi.iter_mut().zip(q).zip(t.q0) {
        *p = a - b;
    }
    if t.order == 2 {
        let (d, products) = phi.split_at_mut(r);
        let mut at = products.iter_mut();
        for i in 0..r {
            for j in i..r {
                if let Some(p) = at.next() {
                    *p = d[i] * d[j];
                }
            }
        }
    }
    for (ck, row) in c.iter_mut().zip(t.map.chunks_exact(features)) {
        *ck = dot(row, phi);
    }
    if c.iter().any(|x| !x.is_finite()) {
        c = [0.0; MAX_RANK as usize];
    }
    c
}

/// Σ a_i b_i in eight running sums (lane i mod 8), added in a fixed order at the end:
/// independent chains a compiler can vectorise, the same result at every vector width.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (a8, b8) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = a8.remainder().iter().zip(b8.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in a8.zip(b8) {
        for l in 0..8 {
            lanes[l] += x[l] * y[l];
        }
    }
    ((lanes[0] + lanes[4]) + (lanes[1] + lanes[5])) + ((lanes[2] + lanes[6]) + (lanes[3] + lanes[7])) + tail
}

/// Which values `transfer` writes per vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channels {
    /// Every stored channel: AO, or AO and the bent normal xyz.
    All,
    /// AO alone, one float per vertex (reads a quarter of a 4-channel basis).
    AmbientOcclusion,
}

/// Vertices per tile: a tile's sums stay in vector registers while each mode's column
/// streams past.
const TILE: usize = 16;

/// rest + Σ_j column_j · c_j for `rest.len()` ≤ TILE vertices, mode by mode in order (the
/// same additions for every vertex, whatever vector width the compiler picks).
#[inline(always)]
fn tile(rest: &[f32], columns: &[f32], stride: usize, start: usize, c: &[f32], out: &mut [f32; TILE]) {
    let n = rest.len();
    if n == TILE {
        let mut acc = [0.0f32; TILE];
        acc.copy_from_slice(rest);
        for (j, &cj) in c.iter().enumerate() {
            if let Some(col) = columns.get(j * stride + start..j * stride + start + TILE) {
                for l in 0..TILE {
                    acc[l] += col[l] * cj;
                }
            }
        }
        *out = acc;
    } else {
        out[..n].copy_from_slice(rest);
        for (j, &cj) in c.iter().enumerate() {
            if let Some(col) = columns.get(j * stride + start..j * stride + start + n) {
                for (s, u) in out[..n].iter_mut().zip(col) {
                    *s += u * cj;
                }
            }
        }
    }
}

/// Transfer of vertices `first .. first + count` at reduced state `q` into `out`,
/// per vertex the `channels` asked for; `out` is untouched on error.
pub fn transfer(portrait: &Portrait<'_>, q: &[f32], first: u32, count: u32, channels: Channels, out: &mut [f32]) -> QvResult<()> {
    let t = stored(portrait)?;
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
            tile(&rest[start..start + n], basis, v, start, &c[..rank], &mut sums);
            for (i, s) in sums[..n].iter().enumerate() {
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
