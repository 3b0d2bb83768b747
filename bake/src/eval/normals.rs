//! How far the linear normal basis (`NBAS`) is from the exact triangle normals, on a
//! played-back script.

use glam::DVec3;
use quaver::Portrait;

use super::playback::played_frames;
use super::score::percentile;
use super::truth::Truth;
use crate::error::{Error, Result};

/// How far the linear normal basis (`NBAS`, `[output] normal_basis`) is from the exact
/// triangle normals: the angle, in degrees, between `qv_player_normals` from the
/// triangles and normalise(n_rest + Σᵢ qᵢ Nᵢ), over every vertex on a triangle and every
/// frame of `script` played back.
#[derive(Clone, Copy, Debug)]
pub struct NormalBasisStudy {
    pub mean_deg: f64,
    pub p95_deg: f64,
    pub max_deg: f64,
}

pub fn normal_basis_study(truth: &Truth, portrait_bytes: &[u8], script: usize) -> Result<NormalBasisStudy> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let Some(triangles) = portrait.triangles() else { return Err(Error::Mismatch("the portrait stores no triangles".into())) };
    let (n, r) = (portrait.meta().vertex_count, portrait.reduced_dim());
    let corners: Vec<[u32; 3]> = triangles.indices().chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let basis: Vec<f32> = (0..n as usize * r * 3).map(|k| portrait.basis_value(k / (3 * r), (k / 3) % r, k % 3).unwrap_or(0.0)).collect();
    let (n0, derivatives) = crate::pack::normal_basis(portrait.rest_positions(), &basis, r, &corners);
    let mut exact = vec![0.0f32; 3 * n as usize];
    let mut angles = Vec::new();
    for frame in played_frames(portrait_bytes, &truth.scripts[script], truth.frame_dt_s as f32)? {
        quaver::surface::normals(&portrait, &frame.q, Some(&frame.xyz), 0, n, &mut exact).map_err(|s| Error::player("normals", s))?;
        let q = &frame.q;
        for v in 0..n as usize {
            let e = DVec3::new(exact[3 * v] as f64, exact[3 * v + 1] as f64, exact[3 * v + 2] as f64);
            if e.length() == 0.0 {
                continue; // on no triangle
            }
            let mut linear = DVec3::new(n0[3 * v] as f64, n0[3 * v + 1] as f64, n0[3 * v + 2] as f64);
            for (i, &qi) in q.iter().enumerate() {
                let d = &derivatives[(v * r + i) * 3..(v * r + i) * 3 + 3];
                linear += DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64) * qi as f64;
            }
            let linear = linear.normalize();
            angles.push(linear.cross(e).length().atan2(linear.dot(e)).to_degrees());
        }
    }
    let mean = angles.iter().sum::<f64>() / angles.len().max(1) as f64;
    let max = angles.iter().copied().fold(0.0, f64::max);
    Ok(NormalBasisStudy { mean_deg: mean, p95_deg: percentile(&mut angles, 0.95), max_deg: max })
}
