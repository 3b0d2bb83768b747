//! Positions from a reduced state: p = p_rest + U q over any vertex range, so several
//! threads can fill one mesh.

use crate::sections::Portrait;
use crate::status::{QvResult, Status};

/// Positions p = p_rest + U q for a vertex range, from any reduced state `q`.
/// `xyz` must hold at least `3 * count` floats; it is written only on success.
pub fn reconstruct(portrait: &Portrait<'_>, q: &[f32], first: u32, count: u32, xyz: &mut [f32]) -> QvResult<()> {
    let r = portrait.reduced_dim();
    let end = first.checked_add(count).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
    if end > portrait.meta().vertex_count || q.len() < r {
        return Err(Status::QV_ERROR_OUT_OF_RANGE);
    }
    let n = count as usize;
    let out = xyz.get_mut(..3 * n).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
    let rest = portrait.rest_positions().get(3 * first as usize..3 * end as usize).ok_or(Status::QV_ERROR_MALFORMED)?;
    let basis = portrait.basis_rows(first as usize, n).ok_or(Status::QV_ERROR_MALFORMED)?;
    let q = q.get(..r).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
    for ((p, p0), rows) in out.chunks_exact_mut(3).zip(rest.chunks_exact(3)).zip(basis.chunks_exact(3 * r)) {
        let (mut x, mut y, mut z) = (p0[0], p0[1], p0[2]);
        for (u, &qi) in rows.chunks_exact(3).zip(q) {
            x += u[0] * qi;
            y += u[1] * qi;
            z += u[2] * qi;
        }
        p[0] = x;
        p[1] = y;
        p[2] = z;
    }
    Ok(())
}
