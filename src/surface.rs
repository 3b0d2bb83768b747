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
    // in triangle order: the order of each vertex's own list (ascending and complete in a
    // validated portrait), so the sums are the same bits as above.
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
/// range tests hoisted out, each triangle's normal added to its corners as xyz triples
/// (in vector lanes on x86-64), then every sum normalised.
fn all_normals(triangles: &Triangles<'_>, positions: &[f32], out: &mut [f32]) -> QvResult<()> {
    lanes::add_triangle_normals(triangles.indices(), positions, out)?;
    normalize_sums(out);
    Ok(())
}

/// Each triangle's (pb − pa) × (pc − pa) added to the sums of its distinct corners, in
/// triangle order, one xyz triple at a time.
#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
fn add_triangle_normals(indices: &[u32], positions: &[f32], out: &mut [f32]) -> QvResult<()> {
    let point = |v: u32| vec3(positions.get(3 * v as usize..3 * v as usize + 3)).ok_or(MALFORMED);
    let mut add = |v: u32, n: Vec3| -> QvResult<()> {
        let sum = out.get_mut(3 * v as usize..3 * v as usize + 3).ok_or(MALFORMED)?;
        for (s, x) in sum.iter_mut().zip(n.to_array()) {
            *s += x;
        }
        Ok(())
    };
    for corners in indices.chunks_exact(3) {
        let &[a, b, c] = corners else { return Err(MALFORMED) };
        let pa = point(a)?;
        let n = (point(b)? - pa).cross(point(c)? - pa);
        add(a, n)?;
        if b != a {
            add(b, n)?;
        }
        if c != a && c != b {
            add(c, n)?;
        }
    }
    Ok(())
}

/// normalise(n_rest + Σᵢ qᵢ Nᵢ) per vertex: the area-weighted normal sum linearised at the
/// rest shape (exact to first order; the baker takes the derivative exactly). The sums
/// first (in vector lanes on x86-64), then all of them normalised.
fn basis_normals(r: usize, (rest, derivatives): (&[f32], &[f32]), q: &[f32], range: core::ops::Range<u32>, out: &mut [f32]) -> QvResult<()> {
    let q = q.get(..r).ok_or(MALFORMED)?;
    let (first, count) = (range.start as usize, range.len());
    let rest = rest.get(3 * first..3 * (first + count)).ok_or(MALFORMED)?;
    // The range's rows and every float after them (the vector loads read one past a row).
    let rows = derivatives.get(3 * r * first..).filter(|rows| rows.len() >= 3 * r * count).ok_or(MALFORMED)?;
    let out = out.get_mut(..3 * count).ok_or(MALFORMED)?;
    lanes::add_basis_normals(q, rest, rows, out);
    normalize_sums(out);
    Ok(())
}

/// n_rest + Σᵢ qᵢ Nᵢ into `out`, vertex by vertex (`rest` and `out` hold the same number
/// of xyz triples, `rows` at least 3r floats for each).
#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
fn add_basis_normals(q: &[f32], rest: &[f32], rows: &[f32], out: &mut [f32]) {
    for ((n, n0), row) in out.chunks_exact_mut(3).zip(rest.chunks_exact(3)).zip(rows.chunks_exact(3 * q.len().max(1))) {
        let mut sum = Vec3::new(n0[0], n0[1], n0[2]);
        for (d, &qi) in row.chunks_exact(3).zip(q) {
            sum += Vec3::new(d[0], d[1], d[2]) * qi;
        }
        n.copy_from_slice(&sum.to_array());
    }
}

/// Each xyz sum of triangle normals in `out` to its unit vector (zero stays zero), rounded
/// as `Vec3::normalize_or_zero` rounds it: n × 1/√(n·n) with the square root correctly
/// rounded, or zero where that reciprocal is not finite and positive. Four vertices at a
/// time: in SSE2 lanes on x86-64, one after another on other targets.
fn normalize_sums(out: &mut [f32]) {
    let mut quads = out.chunks_exact_mut(12);
    for quad in &mut quads {
        if let Ok(quad) = <&mut [f32; 12]>::try_from(quad) {
            lanes::normalize4(quad);
        }
    }
    quads.into_remainder().chunks_exact_mut(3).for_each(normalize_one);
}

/// One xyz sum to its unit vector, in place.
fn normalize_one(n: &mut [f32]) {
    if let [x, y, z] = n {
        let unit = Vec3::new(*x, *y, *z).normalize_or_zero();
        (*x, *y, *z) = (unit.x, unit.y, unit.z);
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod lanes {
    pub(super) use super::{add_basis_normals, add_triangle_normals};

    /// Four vertices' xyz, in place, one after another.
    #[inline(always)]
    pub(super) fn normalize4(quad: &mut [f32; 12]) {
        quad.chunks_exact_mut(3).for_each(super::normalize_one);
    }
}

#[cfg(target_arch = "x86_64")]
mod lanes {
    use core::arch::x86_64::*;

    use crate::sections::MALFORMED;
    use crate::status::QvResult;

    /// `super::add_triangle_normals` with each point loaded as one vector [x y z next-x]
    /// (a triangle on the last vertex of `positions` as three floats each) and the cross
    /// product in three shuffles: the same products and differences as `Vec3::cross`, so
    /// the same bits. The fourth lane is never stored.
    pub(super) fn add_triangle_normals(indices: &[u32], positions: &[f32], out: &mut [f32]) -> QvResult<()> {
        if crate::reconstruct::cpu::has_avx_f16c() {
            // SAFETY: the CPU and the OS support AVX (checked just above).
            return unsafe { add_avx(indices, positions, out) };
        }
        add(indices, positions, out)
    }

    /// # Safety
    /// The CPU supports AVX.
    #[target_feature(enable = "avx")]
    unsafe fn add_avx(indices: &[u32], positions: &[f32], out: &mut [f32]) -> QvResult<()> {
        add(indices, positions, out)
    }

    #[inline(always)]
    fn add(indices: &[u32], positions: &[f32], out: &mut [f32]) -> QvResult<()> {
        let vertices = (positions.len() / 3).min(out.len() / 3);
        // Vertices below this have a float after their z inside `positions`.
        let whole = (positions.len().saturating_sub(1) / 3).min(vertices);
        let (points, sums) = (positions.as_ptr(), out.as_mut_ptr());
        // Runs of triangles whose corners all lie below `whole` (the usual mesh but for
        // the triangles on its last vertex) go through the loop without a test, after
        // one vectorised pass for their largest corner.
        for run in indices.chunks(3 * 64) {
            if run.iter().fold(0, |m, &i| m.max(i)) < whole as u32 {
                for corners in run.chunks_exact(3) {
                    let corners = [corners[0] as usize, corners[1] as usize, corners[2] as usize];
                    // SAFETY: SSE2 is in the x86-64 baseline. Every corner v < whole, so
                    // floats 3v .. 3v + 4 are inside `positions` and 3v .. 3v + 3 inside
                    // `out` (unaligned loads).
                    unsafe { add_one(corners, corners.map(|v| _mm_loadu_ps(points.add(3 * v))), sums) };
                }
                continue;
            }
            for corners in run.chunks_exact(3) {
                let corners = [corners[0] as usize, corners[1] as usize, corners[2] as usize];
                let last = corners.into_iter().fold(0, usize::max);
                // SAFETY: SSE2 is in the x86-64 baseline. Every corner v < vertices (the
                // branches return before any access otherwise), so floats 3v .. 3v + 3
                // are inside `positions` and `out`, and 3v + 3 inside `positions` too
                // when v < whole.
                unsafe {
                    let three = |v: usize| {
                        let p = points.add(3 * v);
                        _mm_set_ps(0.0, *p.add(2), *p.add(1), *p)
                    };
                    let points = if last < whole {
                        corners.map(|v| _mm_loadu_ps(points.add(3 * v)))
                    } else if last < vertices {
                        corners.map(three)
                    } else {
                        return Err(MALFORMED);
                    };
                    add_one(corners, points, sums);
                }
            }
        }
        Ok(())
    }

    /// One triangle's normal from its corner points (xyz in lanes 0..3) added to the xyz
    /// sums of its corners in `sums`.
    ///
    /// # Safety
    /// Floats 3v .. 3v + 3 of `sums` are writable for every corner v.
    #[inline(always)]
    unsafe fn add_one(corners: [usize; 3], [pa, pb, pc]: [__m128; 3], sums: *mut f32) {
        // SAFETY: SSE2 is in the x86-64 baseline; the caller vouches for the sums touched
        // (unaligned loads and stores).
        unsafe {
            let (e1, e2) = (_mm_sub_ps(pb, pa), _mm_sub_ps(pc, pa));
            // t = e₁·yzx(e₂) − yzx(e₁)·e₂ holds (n_z, n_x, n_y): n = yzx(t), and t's
            // first lane is n_z.
            let yzx = |v: __m128| _mm_shuffle_ps::<0b11_00_10_01>(v, v);
            let t = _mm_sub_ps(_mm_mul_ps(e1, yzx(e2)), _mm_mul_ps(yzx(e1), e2));
            let (n, nz) = (yzx(t), t);
            // A repeated corner is added to twice, with the bits of adding once: its
            // triangle's normal is ±0 or NaN in every lane, and s + n + n = s + n then.
            for v in corners {
                let at = sums.add(3 * v);
                let xy = _mm_castsi128_ps(_mm_loadl_epi64(at.cast()));
                _mm_storel_epi64(at.cast(), _mm_castps_si128(_mm_add_ps(xy, n)));
                _mm_store_ss(at.add(2), _mm_add_ss(_mm_load_ss(at.add(2)), nz));
            }
        }
    }

    /// `super::add_basis_normals` with each vertex's sum in one vector [x y z 0] and each
    /// mode's derivative loaded as [x y z next]: the same products and sums per lane, so
    /// the same bits. A vertex whose last mode has no float after it (the last one of the
    /// basis) goes the portable way.
    pub(super) fn add_basis_normals(q: &[f32], rest: &[f32], rows: &[f32], out: &mut [f32]) {
        let row = 3 * q.len().max(1);
        let count = (rest.len() / 3).min(out.len() / 3).min(rows.len() / row);
        // Vertices below this have a float after their row inside `rows`.
        let whole = (rows.len().saturating_sub(1) / row).min(count);
        let (n0, d, sums) = (rest.as_ptr(), rows.as_ptr(), out.as_mut_ptr());
        // Two vertices at a time (two independent sums in flight), then the odd one.
        let mut k = 0;
        while k < whole {
            let pair = k + 1 < whole;
            // SAFETY: SSE2 is in the x86-64 baseline. k (and k + 1 when `pair`) < whole ≤
            // count, so floats 3k .. 3k + 3 are inside `rest` and `out`, and 3rk ..
            // 3r(k + 1) + 1 inside `rows`: each mode's 4-float load ends inside it. Loads
            // and stores are unaligned.
            unsafe {
                let start = |k: usize| {
                    let at = n0.add(3 * k);
                    _mm_movelh_ps(_mm_castsi128_ps(_mm_loadl_epi64(at.cast())), _mm_load_ss(at.add(2)))
                };
                let store = |k: usize, sum: __m128| {
                    let to = sums.add(3 * k);
                    _mm_storel_epi64(to.cast(), _mm_castps_si128(sum));
                    _mm_store_ss(to.add(2), _mm_movehl_ps(sum, sum));
                };
                let (first, second) = (d.add(row * k), d.add(row * (k + 1)));
                let mut a = start(k);
                if pair {
                    let mut b = start(k + 1);
                    for (i, &qi) in q.iter().enumerate() {
                        let qv = _mm_set1_ps(qi);
                        a = _mm_add_ps(a, _mm_mul_ps(_mm_loadu_ps(first.add(3 * i)), qv));
                        b = _mm_add_ps(b, _mm_mul_ps(_mm_loadu_ps(second.add(3 * i)), qv));
                    }
                    store(k + 1, b);
                } else {
                    for (i, &qi) in q.iter().enumerate() {
                        a = _mm_add_ps(a, _mm_mul_ps(_mm_loadu_ps(first.add(3 * i)), _mm_set1_ps(qi)));
                    }
                }
                store(k, a);
            }
            k += 2;
        }
        let (rest, out) = (rest.get(3 * whole..).unwrap_or(&[]), out.get_mut(3 * whole..).unwrap_or(&mut []));
        super::add_basis_normals(q, rest, rows.get(row * whole..).unwrap_or(&[]), out);
    }

    /// Four vertices' xyz, in place: the three vectors [x0 y0 z0 x1] [y1 z1 x2 y2]
    /// [z2 x3 y3 z3] transposed to x, y and z lanes, n·n, √, 1/√ and the keep mask per
    /// lane, spread back to the triples.
    #[inline(always)]
    pub(super) fn normalize4(quad: &mut [f32; 12]) {
        // SAFETY: SSE2 is in the x86-64 baseline; the loads and stores are the 12 floats
        // of `quad` (unaligned).
        unsafe {
            let p = quad.as_mut_ptr();
            let (a, b, c) = (_mm_loadu_ps(p), _mm_loadu_ps(p.add(4)), _mm_loadu_ps(p.add(8)));
            // Lanes 0 and 2 of [a0 a0 a3 a3] and [b2 b2 c1 c1] are x; likewise y and z.
            let pick = |lo: __m128, hi: __m128| _mm_shuffle_ps::<0b10_00_10_00>(lo, hi);
            let x = pick(_mm_shuffle_ps::<0b11_11_00_00>(a, a), _mm_shuffle_ps::<0b01_01_10_10>(b, c));
            let y = pick(_mm_shuffle_ps::<0b00_00_01_01>(a, b), _mm_shuffle_ps::<0b10_10_11_11>(b, c));
            let z = pick(_mm_shuffle_ps::<0b01_01_10_10>(a, b), _mm_shuffle_ps::<0b11_11_00_00>(c, c));
            let squared = _mm_add_ps(_mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y)), _mm_mul_ps(z, z));
            let rcp = _mm_div_ps(_mm_set1_ps(1.0), _mm_sqrt_ps(squared));
            // NaN fails both comparisons.
            let keep = _mm_and_ps(_mm_cmpgt_ps(rcp, _mm_setzero_ps()), _mm_cmplt_ps(rcp, _mm_set1_ps(f32::INFINITY)));
            let (sa, sb, sc) =
                (_mm_shuffle_ps::<0b01_00_00_00>(rcp, rcp), _mm_shuffle_ps::<0b10_10_01_01>(rcp, rcp), _mm_shuffle_ps::<0b11_11_11_10>(rcp, rcp));
            let (ka, kb, kc) =
                (_mm_shuffle_ps::<0b01_00_00_00>(keep, keep), _mm_shuffle_ps::<0b10_10_01_01>(keep, keep), _mm_shuffle_ps::<0b11_11_11_10>(keep, keep));
            _mm_storeu_ps(p, _mm_and_ps(_mm_mul_ps(a, sa), ka));
            _mm_storeu_ps(p.add(4), _mm_and_ps(_mm_mul_ps(b, sb), kb));
            _mm_storeu_ps(p.add(8), _mm_and_ps(_mm_mul_ps(c, sc), kc));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector triangle loop gives the portable loop's bits, on a strip with repeated
    /// corners (degenerate triangles) in runs tested once (no corner on the last vertex)
    /// and in the run that uses the last vertex (tested per triangle), with and without a
    /// float after the positions; and refuses a corner out of range in either kind of run.
    #[test]
    fn the_vector_triangle_loop_adds_what_the_portable_loop_adds() {
        const V: usize = 50;
        let positions: [f32; 3 * V + 1] = core::array::from_fn(|k| ((k * 7919) % 101) as f32 * 0.37 - 17.0);
        let mut corners = [[0u32; 3]; 300];
        for (t, c) in corners.iter_mut().enumerate() {
            let at = |k: usize| ((t * 13 + k) % (V - 1)) as u32;
            *c = match t % 10 {
                _ if t >= 297 => [at(0), V as u32 - 1, at(5)],
                0 => [at(0), at(0), at(1)],
                1 => [at(0), at(3), at(0)],
                2 => [at(0), at(2), at(2)],
                _ => [at(0), at(1), at(11)],
            };
        }
        for floats in [3 * V, 3 * V + 1] {
            let (mut vector, mut portable) = ([0.0f32; 3 * V], [0.0f32; 3 * V]);
            lanes::add_triangle_normals(corners.as_flattened(), &positions[..floats], &mut vector).unwrap();
            add_triangle_normals(corners.as_flattened(), &positions[..floats], &mut portable).unwrap();
            assert_eq!(vector.map(f32::to_bits), portable.map(f32::to_bits));
            assert!(vector.iter().any(|&x| x != 0.0));
            for bad in [7, 298] {
                let mut wrong = corners;
                wrong[bad][1] = V as u32;
                assert_eq!(lanes::add_triangle_normals(wrong.as_flattened(), &positions[..floats], &mut vector), Err(MALFORMED));
            }
        }
    }

    /// The vector normal-basis sums give the portable loop's bits for several r, with the
    /// basis ending right after the last vertex's row (which goes the portable way) and
    /// with floats after it.
    #[test]
    fn the_vector_normal_basis_sums_are_the_portable_ones() {
        const V: usize = 13;
        let mut next = crate::test_rng::xorshift(0x51ED_2701);
        let mut value = || (next() as f32 / u32::MAX as f32 - 0.5) * 4.0;
        let rest: [f32; 3 * V] = core::array::from_fn(|_| value());
        let basis: [f32; 3 * 40 * V + 2] = core::array::from_fn(|_| value());
        let q: [f32; 40] = core::array::from_fn(|_| value());
        for r in [1, 3, 8, 40] {
            for extra in [0, 1, 2] {
                let rows = &basis[..3 * r * V + extra];
                let (mut vector, mut portable) = ([0.0f32; 3 * V], [0.0f32; 3 * V]);
                lanes::add_basis_normals(&q[..r], &rest, rows, &mut vector);
                add_basis_normals(&q[..r], &rest, rows, &mut portable);
                assert_eq!(vector.map(f32::to_bits), portable.map(f32::to_bits), "r = {r}, {extra} floats after");
                assert_ne!(vector, rest);
            }
        }
    }

    /// The lanes give `Vec3::normalize_or_zero`'s bits on every vertex of a quad: ordinary
    /// and signed values, zero, subnormal and huge sums (whose n·n underflows or
    /// overflows), infinities and NaN.
    #[test]
    fn normalising_four_at_a_time_gives_the_bits_of_one_at_a_time() {
        let special = [0.0, -0.0, 1e-45, -3e-39, 1e-20, 1.0, -2.5, 3e19, -1e30, f32::MAX, f32::INFINITY, f32::NEG_INFINITY, f32::NAN];
        let mut next = crate::test_rng::xorshift(0x9E37_79B9);
        for round in 0..20_000 {
            let values: [f32; 15] = core::array::from_fn(|_| {
                let bits = next();
                if round % 2 == 0 {
                    special[bits as usize % special.len()]
                } else {
                    (bits as f32 / u32::MAX as f32 - 0.5) * 10f32.powi((bits % 9) as i32 - 4)
                }
            });
            let mut lanes = values;
            normalize_sums(&mut lanes);
            for (k, (got, n)) in lanes.chunks_exact(3).zip(values.chunks_exact(3)).enumerate() {
                let want = Vec3::new(n[0], n[1], n[2]).normalize_or_zero().to_array();
                let got: [u32; 3] = core::array::from_fn(|a| got[a].to_bits());
                assert_eq!(got, want.map(f32::to_bits), "vertex {k} of {n:?}");
            }
        }
    }
}
