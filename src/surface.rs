//! What a renderer needs beyond positions, from two optional sections (format v1.1):
//! vertex normals from the render triangles (`TRIS`), and conservative bounds for
//! culling from extents computed at bake time (`BNDS`). Both are allocation-free; a
//! build without the `normals` or `bounds` feature skips their sections and answers
//! `UNSUPPORTED_FEATURE`.

use crate::bytes::{f32s, u32_at, u32s};
use crate::player::reconstruct;
use crate::portrait::{plausible, Portrait};
use crate::status::{QvResult, Status};

const MALFORMED: Status = Status::QV_ERROR_MALFORMED;

/// The `TRIS` section: `[T: u32][indices: 3T u32][offsets: V + 1 u32][incident: 3T u32]`.
/// Vertex v's triangles are `incident[offsets[v]..offsets[v + 1]]`.
#[derive(Clone, Copy)]
pub struct Triangles<'a> {
    indices: &'a [u32],
    offsets: &'a [u32],
    incident: &'a [u32],
}

impl<'a> Triangles<'a> {
    pub(crate) fn layout(bytes: &'a [u8], vertex_count: u32) -> QvResult<Self> {
        let t = u32_at(bytes, 0)? as usize;
        let v = vertex_count as usize;
        let words = u32s(bytes)?;
        let corners = t.checked_mul(3).ok_or(MALFORMED)?;
        let need = corners.checked_mul(2).and_then(|n| n.checked_add(v + 2)).ok_or(MALFORMED)?;
        if words.len() != need {
            return Err(MALFORMED);
        }
        let (indices, rest) = words[1..].split_at(corners);
        let (offsets, incident) = rest.split_at(v + 1);
        Ok(Self { indices, offsets, incident })
    }

    /// Every index in range, offsets ascending from 0 to 3T, and every incident triangle
    /// really has that vertex as a corner.
    pub(crate) fn check(&self) -> QvResult<()> {
        let v = self.offsets.len() - 1;
        let t = self.indices.len() / 3;
        if self.indices.iter().any(|&i| i as usize >= v) || self.offsets.first() != Some(&0) || self.offsets.last().copied() != Some(self.incident.len() as u32) {
            return Err(MALFORMED);
        }
        for (vertex, pair) in self.offsets.windows(2).enumerate() {
            let list = self.incident.get(pair[0] as usize..pair[1] as usize).ok_or(MALFORMED)?;
            for &tri in list {
                let corners = self.corners(tri).filter(|_| (tri as usize) < t).ok_or(MALFORMED)?;
                if !corners.contains(&(vertex as u32)) {
                    return Err(MALFORMED);
                }
            }
        }
        Ok(())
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

    fn around(&self, vertex: usize) -> Option<&'a [u32]> {
        let (start, end) = (*self.offsets.get(vertex)? as usize, *self.offsets.get(vertex.checked_add(1)?)? as usize);
        self.incident.get(start..end)
    }
}

/// The `BNDS` section, f32: per mode i the largest |U_vi| per axis over all vertices
/// (r × 3), then a box (min xyz, max xyz) per force rest state (K × 6) and per IRF over
/// all its samples (N × 6), each as the player reconstructs them.
#[derive(Clone, Copy)]
pub struct Bounds<'a> {
    mode_extent: &'a [f32],
    force_boxes: &'a [f32],
    irf_boxes: &'a [f32],
}

/// Which stored box the current state is measured from.
#[derive(Clone, Copy)]
pub enum Reference {
    /// The rest state of a force.
    Rest(u32),
    /// Sample `s` of IRF `j`.
    Sample { irf: u32, sample: u32 },
}

impl<'a> Bounds<'a> {
    pub(crate) fn layout(bytes: &'a [u8], r: u32, forces: u32, irfs: u32) -> QvResult<Self> {
        let floats = f32s(bytes)?;
        let (r, k, n) = (r as usize * 3, forces as usize * 6, irfs as usize * 6);
        if floats.len() != r + k + n {
            return Err(MALFORMED);
        }
        let (mode_extent, rest) = floats.split_at(r);
        let (force_boxes, irf_boxes) = rest.split_at(k);
        Ok(Self { mode_extent, force_boxes, irf_boxes })
    }

    pub(crate) fn check(&self) -> QvResult<()> {
        for &e in self.mode_extent {
            plausible(e)?;
            if e < 0.0 {
                return Err(MALFORMED);
            }
        }
        for b in self.force_boxes.chunks_exact(6).chain(self.irf_boxes.chunks_exact(6)) {
            b.iter().try_for_each(|&x| plausible(x))?;
            if (0..3).any(|a| b[a] > b[a + 3]) {
                return Err(MALFORMED);
            }
        }
        Ok(())
    }

    fn reference_box(&self, reference: Reference) -> Option<&'a [f32]> {
        let (table, index) = match reference {
            Reference::Rest(k) => (self.force_boxes, k),
            Reference::Sample { irf, .. } => (self.irf_boxes, irf),
        };
        let at = (index as usize).checked_mul(6)?;
        table.get(at..at.checked_add(6)?)
    }
}

/// An axis-aligned box (min xyz, max xyz) that contains every vertex `reconstruct` gives
/// for state `q`: the reference's stored box widened by Σᵢ |qᵢ − q_refᵢ| · extentᵢ per
/// axis (p = p_ref + U (q − q_ref)), plus the rounding of f32 reconstruction.
pub fn bounds(portrait: &Portrait<'_>, q: &[f32], reference: Reference) -> QvResult<[f32; 6]> {
    if !cfg!(feature = "bounds") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    let table = portrait.bounds().ok_or(Status::QV_ERROR_MISSING_SECTION)?;
    let r = portrait.reduced_dim();
    let stored = table.reference_box(reference).ok_or(MALFORMED)?;
    let q = q.get(..r).ok_or(MALFORMED)?;
    let (mut slack, mut scale) = ([0.0f32; 3], [0.0f32; 3]);
    for (i, (&qi, extent)) in q.iter().zip(table.mode_extent.chunks_exact(3)).enumerate() {
        let q_ref = match reference {
            Reference::Rest(k) => portrait.force_rest(k).and_then(|rest| rest.get(i).copied()),
            Reference::Sample { irf, sample } => portrait.sample_value(irf, sample, i),
        }
        .ok_or(MALFORMED)?;
        for a in 0..3 {
            slack[a] += libm::fabsf(qi - q_ref) * extent[a];
            scale[a] += (libm::fabsf(qi) + libm::fabsf(q_ref)) * extent[a];
        }
    }
    let rounding = 2.0 * (r as f32 + 2.0) * f32::EPSILON;
    let mut out = [0.0f32; 6];
    for a in 0..3 {
        let magnitude = libm::fabsf(stored[a]).max(libm::fabsf(stored[a + 3]));
        let pad = slack[a] + rounding * (magnitude + scale[a]);
        out[a] = stored[a] - pad;
        out[a + 3] = stored[a + 3] + pad;
    }
    Ok(out)
}

/// Unit normals of vertices [first, first + count), written to `out` (3 per vertex).
///
/// From the render triangles (`TRIS`) when the portrait stores them: the area-weighted
/// sum of the normals of each vertex's triangles, normalised (zero for a vertex on no
/// triangle, such as an interior tet vertex), exact for the reconstructed mesh. Corner
/// positions come from `positions` (all vertices, xyz, as `reconstruct` gave them for
/// `q`) when given, else are reconstructed from `q`.
///
/// Otherwise from the linear normal basis (`NBAS`): normalise(n_rest + Σᵢ qᵢ Nᵢ), which
/// costs about as much as positions and ignores `positions`.
pub fn normals(portrait: &Portrait<'_>, q: &[f32], positions: Option<&[f32]>, first: u32, count: u32, out: &mut [f32]) -> QvResult<()> {
    if !cfg!(feature = "normals") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    let v = portrait.meta().vertex_count;
    let end = first.checked_add(count).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
    if end > v {
        return Err(Status::QV_ERROR_OUT_OF_RANGE);
    }
    if let Some(p) = positions {
        if p.len() < 3 * v as usize {
            return Err(Status::QV_ERROR_BUFFER_TOO_SMALL);
        }
    }
    let out = out.get_mut(..3 * count as usize).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
    // Every argument error is caught above, before `out` is written; below only bytes
    // that `Portrait::open` rejected could fail.
    match (portrait.triangles(), portrait.normal_basis()) {
        (Some(triangles), _) => triangle_normals(portrait, &triangles, q, positions, first..end, out),
        (None, Some(basis)) => basis_normals(portrait.reduced_dim(), basis, q, first..end, out),
        (None, None) => Err(Status::QV_ERROR_MISSING_SECTION),
    }
}

fn normalized(n: [f32; 3]) -> [f32; 3] {
    let length = libm::sqrtf(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    let inv = if length > 0.0 && length.is_finite() { 1.0 / length } else { 0.0 };
    [n[0] * inv, n[1] * inv, n[2] * inv]
}

fn triangle_normals(portrait: &Portrait<'_>, triangles: &Triangles<'_>, q: &[f32], positions: Option<&[f32]>, range: core::ops::Range<u32>, out: &mut [f32]) -> QvResult<()> {
    let position = |vertex: u32| -> QvResult<[f32; 3]> {
        let at = 3 * vertex as usize;
        match positions.map(|all| all.get(at..at + 3)) {
            Some(Some(&[x, y, z])) => Ok([x, y, z]),
            Some(_) => Err(MALFORMED),
            None => {
                let mut p = [0.0f32; 3];
                reconstruct(portrait, q, vertex, 1, &mut p)?;
                Ok(p)
            }
        }
    };
    for (vertex, n) in range.zip(out.chunks_exact_mut(3)) {
        let mut sum = [0.0f32; 3];
        for &t in triangles.around(vertex as usize).unwrap_or(&[]) {
            let [a, b, c] = triangles.corners(t).ok_or(MALFORMED)?;
            let (pa, pb, pc) = (position(a)?, position(b)?, position(c)?);
            let e1 = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
            let e2 = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
            sum[0] += e1[1] * e2[2] - e1[2] * e2[1];
            sum[1] += e1[2] * e2[0] - e1[0] * e2[2];
            sum[2] += e1[0] * e2[1] - e1[1] * e2[0];
        }
        n.copy_from_slice(&normalized(sum));
    }
    Ok(())
}

/// normalise(n_rest + Σᵢ qᵢ Nᵢ) per vertex: the area-weighted normal sum linearised at the
/// rest shape (exact to first order; the baker takes the derivative exactly).
fn basis_normals(r: usize, (rest, derivatives): (&[f32], &[f32]), q: &[f32], range: core::ops::Range<u32>, out: &mut [f32]) -> QvResult<()> {
    let q = q.get(..r).ok_or(MALFORMED)?;
    let (first, count) = (range.start as usize, range.len());
    let rest = rest.get(3 * first..3 * (first + count)).ok_or(MALFORMED)?;
    let rows = derivatives.get(3 * r * first..3 * r * (first + count)).ok_or(MALFORMED)?;
    for ((n, n0), row) in out.chunks_exact_mut(3).zip(rest.chunks_exact(3)).zip(rows.chunks_exact(3 * r)) {
        let mut sum = [n0[0], n0[1], n0[2]];
        for (d, &qi) in row.chunks_exact(3).zip(q) {
            sum[0] += d[0] * qi;
            sum[1] += d[1] * qi;
            sum[2] += d[2] * qi;
        }
        n.copy_from_slice(&normalized(sum));
    }
    Ok(())
}
