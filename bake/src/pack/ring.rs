//! `RING`: each vertex's welded ring within its smoothing group, for normals and tangents
//! computed from deformed positions (`quaver::frames`, the GPU's `quaver_ring_*`).

use std::collections::HashMap;

use super::{u32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::ring::TAG, key: "frames", scene_default: Choice::On, accepts_auto: false, encode };

/// Two rest normals closer than this (a chord of about 0.06°) are one smoothing group.
const SAME_NORMAL: f32 = 1e-3;

fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let data = cx.data;
    if data.triangles.is_empty() {
        return Ok(None);
    }
    let normals = data.render.as_ref().and_then(|r| r.normals.as_deref());
    let (offsets, pairs) = rings(&data.rest_positions, &data.triangles, normals);
    let mut words = vec![(pairs.len() / 2) as u32, 0, 0, 0];
    words.extend(offsets);
    words.extend(pairs);
    Ok(Some(u32_bytes(&words)))
}

/// Each vertex's smoothing group: the vertices at its rest position (bit for bit) whose
/// rest normal (when given) agrees with its own, itself included, ascending.
pub fn smoothing_groups(rest: &[f32], normals: Option<&[[f32; 3]]>) -> Vec<Vec<u32>> {
    let v = rest.len() / 3;
    let key = |i: usize| [rest[3 * i].to_bits(), rest[3 * i + 1].to_bits(), rest[3 * i + 2].to_bits()];
    let mut at: HashMap<[u32; 3], Vec<u32>> = HashMap::new();
    for i in 0..v {
        at.entry(key(i)).or_default().push(i as u32);
    }
    let agrees = |i: u32, j: u32| match normals {
        Some(n) => (0..3).map(|k| (n[i as usize][k] - n[j as usize][k]).powi(2)).sum::<f32>() <= SAME_NORMAL * SAME_NORMAL,
        None => true,
    };
    (0..v).map(|i| at[&key(i)].iter().copied().filter(|&j| agrees(i as u32, j)).collect()).collect()
}

/// Per vertex, the triangles of its smoothing group, each as its other two corners in
/// counter-clockwise order: (offsets[V + 1], pairs). Members ascend, and each member's
/// triangles ascend.
pub fn rings(rest: &[f32], triangles: &[[u32; 3]], normals: Option<&[[f32; 3]]>) -> (Vec<u32>, Vec<u32>) {
    let v = rest.len() / 3;
    let mut around: Vec<Vec<(u32, u32)>> = vec![Vec::new(); v];
    for &[a, b, c] in triangles {
        around[a as usize].push((b, c));
        around[b as usize].push((c, a));
        around[c as usize].push((a, b));
    }
    let (mut offsets, mut pairs) = (vec![0u32], Vec::new());
    for group in smoothing_groups(rest, normals).iter().take(v) {
        for &member in group {
            pairs.extend(around[member as usize].iter().flat_map(|&(b, c)| [b, c]));
        }
        offsets.push((pairs.len() / 2) as u32);
    }
    (offsets, pairs)
}
