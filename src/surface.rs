//! What a renderer needs beyond positions, from optional sections: vertex normals from
//! the render triangles (`TRIS`) or the linear normal basis (`NBAS`), and conservative
//! bounds for culling from extents computed at bake time (`BNDS`). Both are allocation-free; a
//! build without the `normals` or `bounds` feature skips their sections and answers
//! `UNSUPPORTED_FEATURE`.

use crate::reconstruct::reconstruct;
use crate::sections::bounds::Reference;
use crate::sections::triangles::Triangles;
use crate::sections::{Portrait, MALFORMED};
use crate::status::{QvResult, Status};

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

fn triangle_normals(
    portrait: &Portrait<'_>,
    triangles: &Triangles<'_>,
    q: &[f32],
    positions: Option<&[f32]>,
    range: core::ops::Range<u32>,
    out: &mut [f32],
) -> QvResult<()> {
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
