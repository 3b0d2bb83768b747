//! What a renderer needs beyond positions, from optional sections: vertex normals from
//! the render triangles (`TRIS`) or the linear normal basis (`NBAS`), and conservative
//! bounds for culling from extents computed at bake time (`BNDS`). Both are allocation-free; a
//! build without the `normals` or `bounds` feature skips their sections and answers
//! `UNSUPPORTED_FEATURE`.

use glam::Vec3;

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
    let (lo, hi) = (vec3(stored.get(..3)).ok_or(MALFORMED)?, vec3(stored.get(3..6)).ok_or(MALFORMED)?);
    let q = q.get(..r).ok_or(MALFORMED)?;
    let (mut slack, mut scale) = (Vec3::ZERO, Vec3::ZERO);
    for (i, (&qi, extent)) in q.iter().zip(table.mode_extent.chunks_exact(3)).enumerate() {
        let q_ref = match reference {
            Reference::Rest(k) => portrait.force_rest(k).and_then(|rest| rest.get(i).copied()),
            Reference::Sample { irf, sample } => portrait.sample_value(irf, sample, i),
        }
        .ok_or(MALFORMED)?;
        let extent = vec3(Some(extent)).ok_or(MALFORMED)?;
        slack += libm::fabsf(qi - q_ref) * extent;
        scale += (libm::fabsf(qi) + libm::fabsf(q_ref)) * extent;
    }
    let rounding = 2.0 * (r as f32 + 2.0) * f32::EPSILON;
    let pad = slack + rounding * (lo.abs().max(hi.abs()) + scale);
    let (lo, hi) = (lo - pad, hi + pad);
    Ok([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z])
}

/// Three floats as a vector; `None` unless exactly three.
fn vec3(s: Option<&[f32]>) -> Option<Vec3> {
    match s? {
        &[x, y, z] => Some(Vec3::new(x, y, z)),
        _ => None,
    }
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

fn triangle_normals(
    portrait: &Portrait<'_>,
    triangles: &Triangles<'_>,
    q: &[f32],
    positions: Option<&[f32]>,
    range: core::ops::Range<u32>,
    out: &mut [f32],
) -> QvResult<()> {
    let position = |vertex: u32| -> QvResult<Vec3> {
        let at = 3 * vertex as usize;
        match positions {
            Some(all) => vec3(all.get(at..at + 3)).ok_or(MALFORMED),
            None => {
                let mut p = [0.0f32; 3];
                reconstruct(portrait, q, vertex, 1, &mut p)?;
                Ok(Vec3::from_array(p))
            }
        }
    };
    let vertices = portrait.meta().vertex_count as usize;
    if 4 * range.len() < vertices {
        // A small range: each vertex's own triangles.
        for (vertex, n) in range.zip(out.chunks_exact_mut(3)) {
            let mut sum = Vec3::ZERO;
            for &t in triangles.around(vertex as usize).unwrap_or(&[]) {
                let [a, b, c] = triangles.corners(t).ok_or(MALFORMED)?;
                let pa = position(a)?;
                sum += (position(b)? - pa).cross(position(c)? - pa);
            }
            n.copy_from_slice(&sum.normalize_or_zero().to_array());
        }
        return Ok(());
    }
    // Most of the mesh: every triangle's normal once, added to its corners in the range,
    // in triangle order: the order of each vertex's own (ascending) list, so the sums are
    // the same bits as above. A corner repeated in a degenerate triangle counts once, as
    // it is listed once.
    out.fill(0.0);
    if let (Some(all), true) = (positions, range.start == 0 && range.len() == vertices) {
        return all_normals(triangles, all.get(..3 * vertices).ok_or(MALFORMED)?, out);
    }
    for t in 0..triangles.count() as u32 {
        let [a, b, c] = triangles.corners(t).ok_or(MALFORMED)?;
        let inside = |v: u32| range.contains(&v);
        if !(inside(a) || inside(b) || inside(c)) {
            continue;
        }
        let pa = position(a)?;
        let n = (position(b)? - pa).cross(position(c)? - pa);
        for (k, corner) in [a, b, c].into_iter().enumerate() {
            if inside(corner) && ![a, b, c][..k].contains(&corner) {
                let at = 3 * (corner - range.start) as usize;
                let sum = out.get_mut(at..at + 3).ok_or(MALFORMED)?;
                sum[0] += n.x;
                sum[1] += n.y;
                sum[2] += n.z;
            }
        }
    }
    normalize_sums(out);
    Ok(())
}

/// `triangle_normals` over the whole mesh from its positions: the same sums with the
/// range tests hoisted out.
fn all_normals(triangles: &Triangles<'_>, positions: &[f32], out: &mut [f32]) -> QvResult<()> {
    let at = |v: u32| -> QvResult<Vec3> { vec3(positions.get(3 * v as usize..3 * v as usize + 3)).ok_or(MALFORMED) };
    for corners in triangles.indices().chunks_exact(3) {
        let [a, b, c] = [corners[0], corners[1], corners[2]];
        let pa = at(a)?;
        let n = (at(b)? - pa).cross(at(c)? - pa);
        for (k, corner) in [a, b, c].into_iter().enumerate() {
            if k == 0 || (k == 1 && corner != a) || (k == 2 && corner != a && corner != b) {
                let sum = out.get_mut(3 * corner as usize..3 * corner as usize + 3).ok_or(MALFORMED)?;
                sum[0] += n.x;
                sum[1] += n.y;
                sum[2] += n.z;
            }
        }
    }
    normalize_sums(out);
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
        let mut sum = Vec3::new(n0[0], n0[1], n0[2]);
        for (d, &qi) in row.chunks_exact(3).zip(q) {
            sum += Vec3::new(d[0], d[1], d[2]) * qi;
        }
        n.copy_from_slice(&sum.normalize_or_zero().to_array());
    }
    Ok(())
}

/// Each xyz sum of triangle normals in `out` to its unit vector (zero stays zero).
fn normalize_sums(out: &mut [f32]) {
    for n in out.chunks_exact_mut(3) {
        let unit = Vec3::new(n[0], n[1], n[2]).normalize_or_zero();
        n.copy_from_slice(&unit.to_array());
    }
}
