//! `BNDS`: per-mode extents and per-state boxes, for `qv_player_bounds`.

use super::{f32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::bounds::TAG, key: "bounds", scene_default: Choice::On, accepts_auto: false, encode };

/// Boxes of what the player itself reconstructs (decoded samples, f32 sums), so they
/// hold for every encoding exactly at the stored samples.
fn encode(cx: &Context<'_>, _: Choice, written: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let provisional = cx.open_so_far(written)?;
    let portrait = quaver::Portrait::open(&provisional).map_err(|s| PackError(format!("bounds: {s}")))?;
    Ok(Some(f32_bytes(&boxes(&portrait))))
}

/// `BNDS`: per-mode extents max_v |U_vi| per axis, then a box per force rest state and
/// per IRF over all its samples.
fn boxes(portrait: &quaver::Portrait<'_>) -> Vec<f32> {
    let m = portrait.meta();
    let (r, v) = (m.reduced_dim as usize, m.vertex_count as usize);
    let mut extent = vec![0.0f32; 3 * r];
    for vertex in 0..v {
        for (k, e) in extent.iter_mut().enumerate() {
            *e = e.max(portrait.basis_value(vertex, k / 3, k % 3).expect("in range").abs());
        }
    }
    let mut xyz = vec![0.0f32; 3 * v];
    let mut box_of = |q: &[f32], b: &mut [f32; 6]| {
        quaver::reconstruct(portrait, q, 0, v as u32, &mut xyz).expect("an opened portrait reconstructs");
        for p in xyz.chunks_exact(3) {
            for a in 0..3 {
                b[a] = b[a].min(p[a]);
                b[a + 3] = b[a + 3].max(p[a]);
            }
        }
    };
    let empty = [f32::INFINITY, f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
    let mut out = extent;
    for k in 0..m.force_count {
        let mut b = empty;
        box_of(portrait.force_rest(k).expect("force in range"), &mut b);
        out.extend(b);
    }
    let mut q = vec![0.0f32; r];
    for j in 0..m.irf_count {
        let mut b = empty;
        for s in 0..portrait.irf(j).expect("irf in range").sample_count {
            portrait.sample(j, s, false, &mut q);
            box_of(&q, &mut b);
        }
        out.extend(b);
    }
    out
}
