//! `TRIS`: render triangles and vertex-to-triangle adjacency, for normals (optional,
//! v1.1): `[T: u32][corners: 3T u32][offsets: V + 1 u32][incident: 3T u32]`.

use crate::bytes::{u32_at, u32s};
use crate::sections::{fourcc, slot, SectionInfo, Unbuilt};
use crate::sections::{Portrait, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"TRIS");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 1, built: cfg!(feature = "normals"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

/// Vertex v's triangles are `incident[offsets[v]..offsets[v + 1]]`.
#[derive(Clone, Copy)]
pub struct Triangles<'a> {
    indices: &'a [u32],
    offsets: &'a [u32],
    incident: &'a [u32],
}

impl<'a> Triangles<'a> {
    fn layout(bytes: &'a [u8], vertex_count: u32) -> QvResult<Self> {
        let t = u32_at(bytes, 0)? as usize;
        let v = vertex_count as usize;
        let words = u32s(bytes)?;
        let corners = t.checked_mul(3).ok_or(MALFORMED)?;
        let need = corners.checked_mul(2).and_then(|n| n.checked_add(v + 2)).ok_or(MALFORMED)?;
        if words.len() != need {
            return Err(MALFORMED);
        }
        let (indices, rest) = words.get(1..).ok_or(MALFORMED)?.split_at(corners);
        let (offsets, incident) = rest.split_at(v + 1);
        Ok(Self { indices, offsets, incident })
    }

    pub fn count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Corners of every triangle, 3 per triangle: the render mesh's index buffer.
    pub fn indices(&self) -> &'a [u32] {
        self.indices
    }

    /// Vertex indices of triangle `t`, counter-clockwise seen from outside.
    pub fn corners(&self, t: u32) -> Option<[u32; 3]> {
        let at = (t as usize).checked_mul(3)?;
        match self.indices.get(at..at.checked_add(3)?)? {
            &[a, b, c] => Some([a, b, c]),
            _ => None,
        }
    }

    /// Each vertex's triangles: vertex v's are `incident[offsets[v]..offsets[v + 1]]`.
    pub fn adjacency(&self) -> (&'a [u32], &'a [u32]) {
        (self.offsets, self.incident)
    }

    /// The triangles around `vertex`.
    pub fn around(&self, vertex: usize) -> Option<&'a [u32]> {
        let (start, end) = (*self.offsets.get(vertex)? as usize, *self.offsets.get(vertex.checked_add(1)?)? as usize);
        self.incident.get(start..end)
    }
}

/// Every index in range, offsets ascending from 0 to 3T, every vertex's list strictly
/// ascending, and every incident triangle really has that vertex as a corner. With 3T
/// entries in all, that makes every list complete (each triangle listed once for each of
/// its corners, and so no triangle with a repeated corner): the order in which
/// `qv_player_normals` adds each vertex's triangles, whichever path it takes.
fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let bytes = p.slot(SLOT).ok_or(MALFORMED)?;
    let tris = Triangles::layout(bytes, p.meta().vertex_count)?;
    let v = tris.offsets.len() - 1;
    let t = tris.count();
    if tris.indices.iter().any(|&i| i as usize >= v) || tris.offsets.first() != Some(&0) || tris.offsets.last().copied() != Some(tris.incident.len() as u32) {
        return Err(MALFORMED);
    }
    for (vertex, pair) in tris.offsets.windows(2).enumerate() {
        let list = tris.incident.get(pair[0] as usize..pair[1] as usize).ok_or(MALFORMED)?;
        if list.windows(2).any(|w| w[0] >= w[1]) {
            return Err(MALFORMED);
        }
        for &tri in list {
            let corners = tris.corners(tri).filter(|_| (tri as usize) < t).ok_or(MALFORMED)?;
            if !corners.contains(&(vertex as u32)) {
                return Err(MALFORMED);
            }
        }
    }
    Ok(())
}

impl<'a> Portrait<'a> {
    /// Render triangles and adjacency, when stored and built with `normals`.
    pub fn triangles(&self) -> Option<Triangles<'a>> {
        if !INFO.built {
            return None;
        }
        Triangles::layout(self.slot(SLOT)?, self.meta.vertex_count).ok()
    }
}
