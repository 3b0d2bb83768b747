//! One fuzz case, shared by the cargo-fuzz target (fuzz/) and the corpus replay test
//! (tests/fuzz_corpus.rs): bytes → `qv_portrait_open` → a call sequence on a player.
//!
//! Input layout: byte 0 = flags (bit 0: reseal the checksum, so mutations reach the
//! structural checks), byte 1 = n, bytes 2..2+n = the call script, the rest = portrait.

use quaver::ffi::*;
use quaver::format;
use quaver::qv_status;

/// 16-byte aligned copy of `bytes` (the player requires the alignment).
fn aligned(bytes: &[u8]) -> Vec<u128> {
    let mut words = vec![0u128; bytes.len().div_ceil(16).max(1)];
    // SAFETY: u128 words own at least bytes.len() bytes; u8 has no alignment needs.
    let dst = unsafe { std::slice::from_raw_parts_mut(words.as_mut_ptr().cast::<u8>(), bytes.len()) };
    dst.copy_from_slice(bytes);
    words
}

pub fn run_case(data: &[u8]) {
    if data.len() < 2 {
        return;
    }
    let (flags, n) = (data[0], data[1] as usize);
    let Some(script) = data.get(2..2 + n) else { return };
    let mut portrait = data[2 + n..].to_vec();
    if flags & 1 != 0 {
        if let Some(crc) = format::portrait_checksum(&portrait) {
            portrait[format::header::CHECKSUM..format::header::CHECKSUM + 4].copy_from_slice(&crc.to_le_bytes());
        }
    }
    let words = aligned(&portrait);
    let mut handle = std::ptr::null();
    // SAFETY: `words` holds portrait.len() readable bytes.
    let status = unsafe { qv_portrait_open(words.as_ptr().cast(), portrait.len(), &mut handle) };
    if status != qv_status::QV_OK {
        assert!(handle.is_null(), "output written on failure");
        return;
    }
    play(handle, script);
}

fn play(p: *const qv_portrait, script: &[u8]) {
    let mut info = qv_portrait_info::default();
    // SAFETY: `p` is an open portrait; all buffers below are sized as passed.
    unsafe {
        assert_eq!(qv_portrait_get_info(p, &mut info), qv_status::QV_OK);
        let size = qv_player_memory_size(p);
        assert!(size > 0);
        let mut memory = vec![0u128; size.div_ceil(16)];
        let mut player = std::ptr::null_mut();
        assert_eq!(qv_player_init(p, memory.as_mut_ptr().cast(), size, &mut player), qv_status::QV_OK);
        let mut xyz = vec![0.0f32; 3 * info.vertex_count as usize];
        let mut normals = vec![0.0f32; 3 * info.vertex_count as usize];
        let mut q = vec![0.0f32; info.reduced_dim as usize];
        for op in script.chunks(2) {
            let (kind, arg) = (op[0], op.get(1).copied().unwrap_or(0));
            let status = match kind % 13 {
                0 => qv_player_excite(player, arg as u32 % (info.excitation_count + 1)),
                10 => {
                    let strength = [f32::NAN, -1.0, f32::INFINITY, 0.0, 1e30][arg as usize % 5];
                    let strength = if arg >= 5 { arg as f32 / 64.0 } else { strength };
                    qv_player_excite_scaled(player, arg as u32 % (info.excitation_count + 1), strength)
                }
                12 => {
                    let weight = [f32::NAN, -1.0, f32::INFINITY, 0.0, 1.0][arg as usize % 5];
                    let weight = if arg >= 5 { arg as f32 / 128.0 - 0.5 } else { weight };
                    let e = info.excitation_count + 1;
                    qv_player_excite_mix(player, arg as u32 % e, (arg as u32 / 3) % e, weight)
                }
                1 => qv_player_advance(player, arg as f32 / 255.0 * 0.2),
                2 => qv_player_advance(player, [f32::NAN, -1.0, f32::INFINITY, 1e30, 0.0][arg as usize % 5]),
                3 => {
                    let first = arg as u32 % (info.vertex_count + 1);
                    let count = info.vertex_count - first;
                    let s = qv_player_positions(player, first, count, xyz.as_mut_ptr(), xyz.len());
                    assert!(xyz.iter().all(|x| x.is_finite()), "non-finite position");
                    s
                }
                4 => qv_player_reduced_state(player, q.as_mut_ptr(), q.len()),
                5 => qv_player_reset(player),
                6 if arg % 4 == 3 => {
                    // The ring frames, from this frame's positions of every vertex.
                    let first = (arg as u32 / 4) % (info.vertex_count + 1);
                    let count = info.vertex_count - first;
                    assert_eq!(qv_player_positions(player, 0, info.vertex_count, xyz.as_mut_ptr(), xyz.len()), qv_status::QV_OK);
                    let mut tangents = vec![0.0f32; 4 * count as usize];
                    let t = if arg % 8 == 3 { tangents.as_mut_ptr() } else { std::ptr::null_mut() };
                    let s = qv_player_frames(player, xyz.as_ptr(), xyz.len(), first, count, normals.as_mut_ptr(), normals.len(), t, tangents.len());
                    assert!(normals.iter().chain(&tangents).all(|x| x.is_finite()), "non-finite frame");
                    s
                }
                6 => {
                    let first = arg as u32 % (info.vertex_count + 1);
                    let count = info.vertex_count - first;
                    let positions = if arg % 2 == 0 { std::ptr::null() } else { xyz.as_ptr() };
                    let s = qv_player_normals(player, positions, xyz.len(), first, count, normals.as_mut_ptr(), normals.len());
                    assert!(normals.iter().all(|x| x.is_finite()), "non-finite normal");
                    s
                }
                8 => {
                    // Two players of the portrait: the same one twice.
                    let first = arg as u32 % (info.vertex_count + 1);
                    let count = info.vertex_count - first;
                    let stride = 3 * count as usize + (arg % 3) as usize;
                    let both = [player.cast_const(), player.cast_const()];
                    let mut out = vec![0.0f32; 2 * stride];
                    let s = qv_players_positions(both.as_ptr(), 2, first, count, out.as_mut_ptr(), out.len(), stride);
                    assert!(s != qv_status::QV_OK || out.iter().all(|x| x.is_finite()), "non-finite batched position");
                    s
                }
                11 => {
                    let first = arg as u32 % (info.vertex_count + 1);
                    let count = info.vertex_count - first;
                    let mut out = vec![0.0f32; 4 * count as usize];
                    let s = if arg % 2 == 0 {
                        qv_player_transfer(player, first, count, out.as_mut_ptr(), out.len())
                    } else {
                        qv_player_ambient_occlusion(player, first, count, out.as_mut_ptr(), out.len())
                    };
                    assert!(out.iter().all(|x| x.is_finite() && *x >= -1.0 && *x <= 1.0), "transfer outside [-1, 1]");
                    s
                }
                9 => render_call(p, &info, arg),
                7 if arg % 2 == 1 => {
                    // A contact near an excitation's landing, at a strength from arg.
                    let mut l = qv_landing::default();
                    let e = (arg as u32 / 2) % info.excitation_count;
                    if qv_portrait_landing(p, e, &mut l) == qv_status::QV_OK {
                        let scale = (arg / 16) as f32 / 4.0;
                        let impulse = l.direction.map(|d| d * l.momentum * scale);
                        let point = [l.center[0] + l.radius * (arg % 3) as f32 * 0.5, l.center[1], l.center[2]];
                        let mut out = qv_hit::default();
                        qv_player_hit(player, point.as_ptr(), 3, impulse.as_ptr(), 3, &mut out)
                    } else {
                        qv_status::QV_ERROR_MISSING_SECTION
                    }
                }
                _ => {
                    let mut b = qv_bounds::default();
                    let s = qv_player_bounds(player, &mut b);
                    assert!(b.min.iter().chain(&b.max).all(|x| x.is_finite()), "non-finite bounds");
                    s
                }
            };
            assert!((status as u32) < 17, "unknown status");
        }
        assert_eq!(qv_player_positions(player, 0, info.vertex_count, xyz.as_mut_ptr(), xyz.len()), qv_status::QV_OK);
        assert!(xyz.iter().all(|x| x.is_finite()), "non-finite position");
    }
}

/// The portrait's layout and render-asset calls (op 9), by `arg`: each answers a status
/// and, on success, pointers and counts that lie inside the portrait.
///
/// # Safety
/// `p` is an open portrait.
unsafe fn render_call(p: *const qv_portrait, info: &qv_portrait_info, arg: u8) -> qv_status {
    // SAFETY: `p` is open; every output below is a local of the right type.
    unsafe {
        match arg % 6 {
            0 => {
                let mut layout = std::mem::MaybeUninit::<qv_basis_layout>::uninit();
                qv_portrait_basis_layout(p, layout.as_mut_ptr())
            }
            1 => {
                let mut a = std::mem::MaybeUninit::<qv_attribute>::uninit();
                let s = qv_portrait_attribute(p, (arg as u32 / 6) % 5, (arg as u32 / 30) % 3, a.as_mut_ptr());
                if s == qv_status::QV_OK {
                    let a = a.assume_init();
                    let values = std::slice::from_raw_parts(a.data, (a.components * a.vertex_count) as usize);
                    assert!(values.iter().all(|x| x.is_finite()), "non-finite attribute");
                }
                s
            }
            2 => {
                let mut count = 0u32;
                assert_eq!(qv_portrait_primitive_count(p, &mut count), qv_status::QV_OK);
                let mut prim = qv_primitive::default();
                let s = qv_portrait_primitive(p, (arg as u32 / 6) % (count + 1), &mut prim);
                assert!(
                    s != qv_status::QV_OK
                        || (prim.first_vertex + prim.vertex_count <= info.vertex_count
                            && prim.first_triangle + prim.triangle_count <= info.triangle_count.max(prim.triangle_count))
                );
                s
            }
            3 => {
                let (mut name, mut len) = (std::ptr::null(), 0usize);
                let s = qv_portrait_material_name(p, arg as u32 / 6, &mut name, &mut len);
                assert!(s != qv_status::QV_OK || std::str::from_utf8(std::slice::from_raw_parts(name.cast::<u8>(), len)).is_ok(), "material name not UTF-8");
                s
            }
            4 => {
                let mut up = [0.0f32; 3];
                let s = qv_portrait_up_axis(p, up.as_mut_ptr(), up.len());
                assert!(s == qv_status::QV_OK && up.iter().map(|x| x * x).sum::<f32>() == 1.0, "up axis {up:?}");
                s
            }
            _ => {
                let mut ring = std::mem::MaybeUninit::<qv_ring>::uninit();
                let s = qv_portrait_ring(p, ring.as_mut_ptr());
                if s == qv_status::QV_OK {
                    let ring = ring.assume_init();
                    let offsets = std::slice::from_raw_parts(ring.offsets, ring.vertex_count as usize + 1);
                    let pairs = std::slice::from_raw_parts(ring.pairs, 2 * ring.pair_count as usize);
                    assert!(offsets.last() == Some(&ring.pair_count) && pairs.iter().all(|&c| c < ring.vertex_count), "ring out of range");
                }
                s
            }
        }
    }
}
