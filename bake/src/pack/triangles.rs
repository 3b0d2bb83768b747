//! `TRIS`: the render triangles and each vertex's triangles, for `qv_player_normals`.

use super::{u32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::triangles::TAG, key: "normals", scene_default: Choice::On, accepts_auto: false, encode };

/// Count, corners, then each vertex's triangles as offsets and a list; nothing when the
/// scene has no triangles.
fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let triangles = &cx.data.triangles;
    if triangles.is_empty() {
        return Ok(None);
    }
    // Ascending lists, each triangle once per corner (`PortraitData::check` refused any
    // triangle that repeats a corner).
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); cx.data.rest_positions.len() / 3];
    for (t, tri) in triangles.iter().enumerate() {
        for &v in tri {
            around[v as usize].push(t as u32);
        }
    }
    let mut words = vec![triangles.len() as u32];
    words.extend(triangles.iter().flatten());
    let mut offset = 0u32;
    words.push(0);
    for list in &around {
        offset += list.len() as u32;
        words.push(offset);
    }
    words.extend(around.iter().flatten());
    Ok(Some(u32_bytes(&words)))
}
