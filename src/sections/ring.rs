//! `RING`: each vertex's ring (optional, v1.9): the triangles around it once its
//! duplicates at UV seams are welded, within its smoothing group (corners at its rest
//! position whose rest normals agree, so a hard edge stays hard), each as the pair of
//! its other two corners counter-clockwise. Normals and tangents computed from these
//! over deformed positions (`frames`, `bindings/shaders`) hold at any rotation.
//! `[P: u32][0: u32][0: u32][0: u32]`, `offsets: u32[V + 1]`, `pairs: u32[2P]`.

use crate::bytes::{u32_at, u32s};
use crate::sections::{fourcc, slot, SectionInfo, Unbuilt};
use crate::sections::{Portrait, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"RING");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 9, built: cfg!(feature = "normals"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// Vertex v's ring is `pairs[2 offsets[v] .. 2 offsets[v + 1]]`.
#[derive(Clone, Copy)]
pub struct Ring<'a> {
    pub offsets: &'a [u32],
    pub pairs: &'a [u32],
}

impl<'a> Ring<'a> {
    fn layout(bytes: &'a [u8], vertex_count: u32) -> QvResult<Self> {
        let p = u32_at(bytes, 0)? as usize;
        if u32_at(bytes, 4)? != 0 || u32_at(bytes, 8)? != 0 || u32_at(bytes, 12)? != 0 {
            return Err(MALFORMED);
        }
        let words = u32s(bytes.get(16..).ok_or(MALFORMED)?)?;
        let v = vertex_count as usize;
        if words.len() != p.checked_mul(2).and_then(|n| n.checked_add(v + 1)).ok_or(MALFORMED)? {
            return Err(MALFORMED);
        }
        let (offsets, pairs) = words.split_at(v + 1);
        Ok(Self { offsets, pairs })
    }

    /// The other two corners of each triangle around `vertex`, flattened.
    pub fn around(&self, vertex: usize) -> Option<&'a [u32]> {
        let (start, end) = (*self.offsets.get(vertex)? as usize, *self.offsets.get(vertex.checked_add(1)?)? as usize);
        self.pairs.get(2 * start..2 * end)
    }
}

/// Offsets ascend from 0 to P, every corner is a vertex.
fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let v = p.meta().vertex_count;
    let ring = Ring::layout(p.slot(SLOT).ok_or(MALFORMED)?, v)?;
    let ascending = ring.offsets.windows(2).all(|w| w[0] <= w[1]);
    if ring.offsets.first() != Some(&0)
        || ring.offsets.last().map(|&e| 2 * e as usize) != Some(ring.pairs.len())
        || !ascending
        || ring.pairs.iter().any(|&c| c >= v)
    {
        return Err(MALFORMED);
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    /// Each vertex's welded ring, when stored and built with `normals`.
    pub fn ring(&self) -> Option<Ring<'a>> {
        if !INFO.built {
            return None;
        }
        Ring::layout(self.slot(SLOT)?, self.meta.vertex_count).ok()
    }
}
