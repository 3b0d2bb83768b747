//! Normals and tangents that hold at large rotations, from the deformed positions of each
//! vertex's ring (`RING`): the normal is the area-weighted sum of its ring's triangle
//! normals (smooth across UV seams, hard where the asset has a hard edge); the tangent is
//! the asset's rest tangent carried by the ring's deformation (the affine map that best
//! takes its rest edges to its deformed ones, as skinning carries a tangent by its bone
//! matrix) and made orthogonal to the normal. The same arithmetic as
//! `bindings/shaders`' ring functions, which run it on the GPU.

use glam::Vec3;

use crate::portrait::Portrait;
use crate::sections::attributes::Kind;
use crate::status::{QvResult, Status};

fn point(all: &[f32], v: u32) -> QvResult<Vec3> {
    let at = 3 * v as usize;
    all.get(at..at + 3).map(Vec3::from_slice).ok_or(Status::QV_ERROR_MALFORMED)
}

/// `v` turned by the shortest rotation taking unit `from` to unit `to` (half a turn
/// about an axis perpendicular to both when they are opposite).
pub fn shortest_rotation(from: Vec3, to: Vec3, v: Vec3) -> Vec3 {
    let c = from.dot(to);
    if c > -1.0 + 1e-6 {
        let k = from.cross(to);
        v + k.cross(v) + k.cross(k.cross(v)) / (1.0 + c)
    } else {
        let u = from.any_orthonormal_vector();
        2.0 * u.dot(v) * u - v
    }
}

/// The rest tangent `t0` carried by the ring's deformation: with t̂, b̂ the rest tangent
/// plane's axes along `t0`, the affine map that best takes each rest edge e (in t̂, b̂
/// coordinates α, β) to its deformed edge d, applied to t̂: Σ d (α c − β b) with
/// a = Σ α², b = Σ αβ, c = Σ β² (the least-squares fit's first column over its
/// determinant), made orthogonal to the deformed normal `n`. For a ring that moves
/// rigidly it is t0 turned; under shear it follows ∂p/∂u as the UVs do. A ring whose
/// edges span no plane gets t0 turned by the shortest rotation of `n0` onto `n`.
/// `edge(c)` gives corner c's rest and deformed edge from the vertex.
pub fn carried_tangent(n0: Vec3, n: Vec3, t0: Vec3, corners: &[u32], edge: impl Fn(u32) -> QvResult<(Vec3, Vec3)>) -> QvResult<Vec3> {
    let t_hat = t0.reject_from_normalized(n0).normalize_or_zero();
    let b_hat = n0.cross(t_hat);
    let (mut a, mut b, mut c) = (0.0f32, 0.0f32, 0.0f32);
    let (mut along_t, mut along_b) = (Vec3::ZERO, Vec3::ZERO);
    for &corner in corners {
        let (e0, d) = edge(corner)?;
        let (alpha, beta) = (e0.dot(t_hat), e0.dot(b_hat));
        a += alpha * alpha;
        b += alpha * beta;
        c += beta * beta;
        along_t += d * alpha;
        along_b += d * beta;
    }
    let carried = (along_t * c - along_b * b).reject_from_normalized(n);
    if a * c - b * b > 1e-6 * (a + c) * (a + c) && carried != Vec3::ZERO {
        Ok(carried)
    } else {
        Ok(shortest_rotation(n0, n, t0).reject_from_normalized(n))
    }
}

/// Unit normals (3 floats a vertex) and, when `tangents` is given, tangents (4 floats:
/// xyz and the rest tangent's w) of vertices [first, first + count), from `positions`
/// (all vertices, xyz, as `reconstruct` gave them). A vertex on no triangle gets zero.
pub fn frames(portrait: &Portrait<'_>, positions: &[f32], first: u32, count: u32, normals: &mut [f32], tangents: Option<&mut [f32]>) -> QvResult<()> {
    if !cfg!(feature = "normals") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    let v = portrait.meta().vertex_count;
    let end = first.checked_add(count).filter(|&e| e <= v).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
    if positions.len() < 3 * v as usize {
        return Err(Status::QV_ERROR_BUFFER_TOO_SMALL);
    }
    let ring = portrait.ring().ok_or(Status::QV_ERROR_MISSING_SECTION)?;
    let normals = normals.get_mut(..3 * count as usize).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
    let rest_tangents = match &tangents {
        Some(_) => Some(portrait.attribute(Kind::Tangent).and_then(|a| a.set(0)).ok_or(Status::QV_ERROR_MISSING_SECTION)?),
        None => None,
    };
    let mut tangents = match tangents {
        Some(t) => Some(t.get_mut(..4 * count as usize).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?),
        None => None,
    };
    let rest = portrait.rest_positions();
    for (k, vertex) in (first..end).enumerate() {
        let around = ring.around(vertex as usize).ok_or(Status::QV_ERROR_MALFORMED)?;
        let (x, x0) = (point(positions, vertex)?, point(rest, vertex)?);
        let (mut n, mut n0) = (Vec3::ZERO, Vec3::ZERO);
        for pair in around.chunks_exact(2) {
            n += (point(positions, pair[0])? - x).cross(point(positions, pair[1])? - x);
            n0 += (point(rest, pair[0])? - x0).cross(point(rest, pair[1])? - x0);
        }
        let n = n.normalize_or_zero();
        normals.get_mut(3 * k..3 * k + 3).ok_or(Status::QV_ERROR_MALFORMED)?.copy_from_slice(&n.to_array());
        let (Some(out), Some(rest_t)) = (tangents.as_deref_mut(), rest_tangents) else { continue };
        let t0 = rest_t.get(4 * vertex as usize..4 * vertex as usize + 4).ok_or(Status::QV_ERROR_MALFORMED)?;
        let n0 = n0.normalize_or_zero();
        let &[tx, ty, tz, tw] = t0 else { return Err(Status::QV_ERROR_MALFORMED) };
        let mut t = Vec3::new(tx, ty, tz);
        if n != Vec3::ZERO && n0 != Vec3::ZERO {
            t = carried_tangent(n0, n, t, around, |c| Ok((point(rest, c)? - x0, point(positions, c)? - x)))?;
        }
        let t = t.normalize_or_zero();
        out.get_mut(4 * k..4 * k + 4).ok_or(Status::QV_ERROR_MALFORMED)?.copy_from_slice(&[t.x, t.y, t.z, tw]);
    }
    Ok(())
}
