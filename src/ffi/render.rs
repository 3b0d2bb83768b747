//! The C ABI of the render asset: its primitives and material names (`MATL`), its rest
//! attributes (`VNRM`, `VTAN`, `VTEX`, `VCOL`), the portrait's up axis, and the
//! triangle adjacency a vertex shader needs to compute normals from deformed positions.
//! Enough for an engine to build the artist's mesh from the portrait alone.

use core::ffi::c_char;

use super::{out_slice, player_parts, portrait, qv_player, qv_portrait, status_of};
use crate::sections::attributes::Kind;
use crate::status::{qv_status, Status};

/// `qv_portrait_attribute` kind: unit normals at rest, 3 floats a vertex.
pub const QV_ATTRIBUTE_NORMAL: u32 = 0;
/// `qv_portrait_attribute` kind: unit tangents at rest and the bitangent sign w = ±1 (bitangent = w · normal × tangent),
/// 4 floats a vertex.
pub const QV_ATTRIBUTE_TANGENT: u32 = 1;
/// `qv_portrait_attribute` kind: UV sets (glTF's convention: origin at the image's top left; OpenGL-style engines use
/// 1 − v), 2 floats a vertex.
pub const QV_ATTRIBUTE_TEXCOORD: u32 = 2;
/// `qv_portrait_attribute` kind: linear RGBA, 4 floats a vertex.
pub const QV_ATTRIBUTE_COLOR: u32 = 3;

/// `qv_primitive.material` of a primitive drawn with the engine's default material
/// (the format's `NO_MATERIAL`).
pub const QV_NO_MATERIAL: u32 = 0xFFFF_FFFF;

/// One vertex attribute of the render asset, in the portrait's bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct qv_attribute {
    /// [vertex][component] f32. Points into the portrait's bytes.
    pub data: *const f32,
    /// Floats per vertex.
    pub components: u32,
    pub vertex_count: u32,
}

/// One primitive (sub-mesh) of the render asset: its triangles (in the order of
/// `qv_portrait_triangles`), the vertices they use, and its material.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct qv_primitive {
    pub first_triangle: u32,
    pub triangle_count: u32,
    pub first_vertex: u32,
    pub vertex_count: u32,
    /// Index of its material name (`qv_portrait_material_name`), or QV_NO_MATERIAL.
    pub material: u32,
}

/// Each vertex's ring in the portrait's bytes, for normals and tangents computed from
/// deformed positions on the GPU (bindings/shaders, `quaver_ring_*`): vertex v's ring is
/// `pairs[2 offsets[v] .. 2 offsets[v + 1]]`, for each triangle around v (UV-seam
/// duplicates welded, hard edges kept) its other two corners counter-clockwise.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct qv_ring {
    /// vertex_count + 1 entries.
    pub offsets: *const u32,
    /// 2 × pair_count entries.
    pub pairs: *const u32,
    pub vertex_count: u32,
    pub pair_count: u32,
}

/// Where a rest attribute of the render asset lies in the portrait's bytes: `kind` is a
/// QV_ATTRIBUTE_* value, `set` the UV set (0 for the others). QV_ERROR_MISSING_SECTION
/// when the portrait stores none, QV_ERROR_OUT_OF_RANGE for an unknown kind or a set it
/// does not have, QV_ERROR_UNSUPPORTED_FEATURE when the library was built without
/// `render-mesh`. The pointer stays valid as long as the portrait's bytes do.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_attribute(p: *const qv_portrait, kind: u32, set: u32, out: *mut qv_attribute) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        if !cfg!(feature = "render-mesh") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        let kind = Kind::from_u32(kind).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        let attribute = p.attribute(kind).ok_or(Status::QV_ERROR_MISSING_SECTION)?;
        let values = attribute.set(set).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = qv_attribute { data: values.as_ptr(), components: attribute.components, vertex_count: p.meta().vertex_count };
        Ok(())
    });
    status_of(result)
}

/// How many UV sets the portrait stores (0 without any).
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_texcoord_sets(p: *const qv_portrait, out: *mut u32) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let sets = p.attribute(Kind::TexCoord).map_or(0, |a| a.sets);
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = sets;
        Ok(())
    });
    status_of(result)
}

/// How many primitives the render asset has: 1 for a portrait without `MATL` (all
/// triangles, all vertices, no material).
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_primitive_count(p: *const qv_portrait, out: *mut u32) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let count = p.materials().map_or(1, |m| m.primitive_count());
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = count;
        Ok(())
    });
    status_of(result)
}

/// Primitive `index` of the render asset. QV_ERROR_OUT_OF_RANGE for an index ≥
/// `qv_portrait_primitive_count`.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_primitive(p: *const qv_portrait, index: u32, out: *mut qv_primitive) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let primitive = match p.materials() {
            Some(m) => {
                let x = m.primitive(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
                qv_primitive {
                    first_triangle: x.first_triangle,
                    triangle_count: x.triangle_count,
                    first_vertex: x.first_vertex,
                    vertex_count: x.vertex_count,
                    material: x.material,
                }
            }
            None if index == 0 => qv_primitive {
                first_triangle: 0,
                triangle_count: triangle_count(&p),
                first_vertex: 0,
                vertex_count: p.meta().vertex_count,
                material: QV_NO_MATERIAL,
            },
            None => return Err(Status::QV_ERROR_OUT_OF_RANGE),
        };
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = primitive;
        Ok(())
    });
    status_of(result)
}

/// The stored triangle count (0 without `TRIS`), read from the section's first word
/// whether or not this build reads the rest of it.
fn triangle_count(p: &crate::Portrait<'_>) -> u32 {
    p.section(crate::sections::triangles::TAG).and_then(|b| b.get(..4)).map_or(0, |w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
}

/// Name of material `index` as the asset called it: `*name` points into the portrait's
/// bytes at `*name_len` bytes of UTF-8, *not* NUL-terminated. QV_ERROR_MISSING_SECTION
/// without `MATL`, QV_ERROR_OUT_OF_RANGE for an index past its materials.
///
/// # Safety
/// `p` is NULL or an open portrait; `name` and `name_len` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_material_name(p: *const qv_portrait, index: u32, name: *mut *const c_char, name_len: *mut usize) -> qv_status {
    if name.is_null() || name_len.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        if !cfg!(feature = "render-mesh") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        let materials = p.materials().ok_or(Status::QV_ERROR_MISSING_SECTION)?;
        let text = materials.name(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        // SAFETY: both pointers are non-null and writable per the contract.
        unsafe {
            name.write(text.as_ptr().cast());
            name_len.write(text.len());
        }
        Ok(())
    });
    status_of(result)
}

/// The unit vector that is up in the portrait's frame (what gravity pulled against in
/// the bake; +Z for portraits from before format 1.9), into `up[0..3]`.
///
/// # Safety
/// `p` is NULL or an open portrait; `up` is NULL or writable for `up_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_up_axis(p: *const qv_portrait, up: *mut f32, up_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        // SAFETY: `up` is NULL or writable for `up_len` per the contract.
        unsafe { out_slice(up, up_len, 3) }?.copy_from_slice(&p.meta().up.vector());
        Ok(())
    });
    status_of(result)
}

/// Where each vertex's ring lies in the portrait's bytes (see `qv_ring`).
/// QV_ERROR_MISSING_SECTION when the portrait stores none, QV_ERROR_UNSUPPORTED_FEATURE
/// when the library was built without `normals`.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_ring(p: *const qv_portrait, out: *mut qv_ring) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        if !cfg!(feature = "normals") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        let ring = p.ring().ok_or(Status::QV_ERROR_MISSING_SECTION)?;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = qv_ring {
            offsets: ring.offsets.as_ptr(),
            pairs: ring.pairs.as_ptr(),
            vertex_count: p.meta().vertex_count,
            pair_count: (ring.pairs.len() / 2) as u32,
        };
        Ok(())
    });
    status_of(result)
}

/// Unit normals (3 floats a vertex) and tangents (4: xyz and the rest tangent's w) of
/// vertices [first_vertex, first_vertex + vertex_count) that hold at any rotation, from
/// this frame's `positions` of *all* vertices (qv_player_positions): each normal from the
/// deformed triangles of its ring, each rest tangent carried by its ring's deformation (the
/// CPU twin of bindings/shaders' `quaver_ring_normal` and `quaver_ring_tangent`).
/// `tangents` may be NULL for normals alone. QV_ERROR_MISSING_SECTION without `RING` (or,
/// for tangents, without rest tangents). Concurrent calls on one player are safe.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `positions` is
/// NULL or readable for `positions_len` floats; `normals` is NULL or writable for
/// `normals_len` floats; `tangents` is NULL or writable for `tangents_len` floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn qv_player_frames(
    player: *const qv_player,
    positions: *const f32,
    positions_len: usize,
    first_vertex: u32,
    vertex_count: u32,
    normals: *mut f32,
    normals_len: usize,
    tangents: *mut f32,
    tangents_len: usize,
) -> qv_status {
    if positions.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, _)| {
        if (positions as usize) % core::mem::align_of::<f32>() != 0 {
            return Err(Status::QV_ERROR_MISALIGNED);
        }
        // SAFETY: non-null (checked above) and readable for `positions_len` floats.
        let all = unsafe { core::slice::from_raw_parts(positions, positions_len) };
        let count = vertex_count as usize;
        // SAFETY: `normals` is NULL or writable for `normals_len` floats per the contract.
        let n = unsafe { out_slice(normals, normals_len, count.checked_mul(3).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?) }?;
        let t = if tangents.is_null() {
            None
        } else {
            // SAFETY: writable for `tangents_len` floats per the contract.
            Some(unsafe { out_slice(tangents, tangents_len, count.checked_mul(4).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?) }?)
        };
        crate::frames::frames(&memory.portrait, all, first_vertex, vertex_count, n, t)
    });
    status_of(result)
}

/// What `qv_player_hit` played.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct qv_hit {
    /// The palette entry played (the first of a mix).
    pub excitation: u32,
    /// The second entry of a mix, or UINT32_MAX.
    pub mix_with: u32,
    /// The strength played: the baked one for `qv_player_excite`, the impulse along the
    /// excitation's direction over its momentum for `qv_player_excite_scaled` (before
    /// clamping to the baked range); 1 for a mix.
    pub strength: f32,
    /// The mix weight of `mix_with` (0 for a single excitation).
    pub weight: f32,
    /// |point − center| / radius of the excitation (the nearer end of a mix).
    pub reach: f32,
    /// Cosine between the impulse and the impulse played.
    pub cosine: f32,
}

/// Plays a game's contact: an impulse (`impulse[0..3]`, N·s) at a point (`point[0..3]`,
/// m), both in the portrait's frame, as the excitation that reaches the point along that
/// direction (its region within 1.25 radii, its impulse within 60°), at the strength of
/// the impulse along its direction (`qv_player_excite` at its own strength,
/// `qv_player_excite_scaled` at another), or as `qv_player_excite_mix` of a pair with baked
/// mix levels when the impulse lies between their directions. Writes what it played into
/// `out`. QV_ERROR_NOT_FOUND when no excitation reaches the point along that direction,
/// QV_ERROR_NOT_FINITE / QV_ERROR_OUT_OF_RANGE for a non-finite or zero impulse,
/// QV_ERROR_MISSING_SECTION for a portrait without `HITS`; the player is unchanged on any
/// error.
///
/// # Safety
/// `player` is NULL or an initialised player no other thread uses meanwhile; `point`
/// and `impulse` are NULL or readable for their lengths; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_player_hit(
    player: *mut qv_player,
    point: *const f32,
    point_len: usize,
    impulse: *const f32,
    impulse_len: usize,
    out: *mut qv_hit,
) -> qv_status {
    if point.is_null() || impulse.is_null() || out.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    if point_len < 3 || impulse_len < 3 {
        return qv_status::QV_ERROR_BUFFER_TOO_SMALL;
    }
    if (point as usize) % core::mem::align_of::<f32>() != 0 || (impulse as usize) % core::mem::align_of::<f32>() != 0 {
        return qv_status::QV_ERROR_MISALIGNED;
    }
    // SAFETY: both are non-null, aligned and readable for three floats per the contract.
    let (p, j) = unsafe { ([*point, *point.add(1), *point.add(2)], [*impulse, *impulse.add(1), *impulse.add(2)]) };
    let mut played = None;
    // SAFETY: forwarded contract.
    let status = unsafe {
        super::with_player(player, |pl| {
            played = Some(pl.hit(p, j)?);
            Ok(())
        })
    };
    if let (qv_status::QV_OK, Some(chosen)) = (status, played) {
        let (excitation, mix_with, strength, weight) = match chosen.choice {
            crate::hit::Choice::Excite { excitation, strength } | crate::hit::Choice::Scaled { excitation, strength } => (excitation, u32::MAX, strength, 0.0),
            crate::hit::Choice::Mix { a, b, weight } => (a, b, 1.0, weight),
        };
        // SAFETY: `out` is non-null and writable per the contract.
        unsafe { out.write(qv_hit { excitation, mix_with, strength, weight, reach: chosen.reach, cosine: chosen.cosine }) };
    }
    status
}

/// Where excitation `index` lands, as `qv_player_hit` sees it (for gizmos, AI, tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct qv_landing {
    /// The impulse's centroid at rest, m.
    pub center: [f32; 3],
    /// The farthest struck vertex from the center, m.
    pub radius: f32,
    /// The unit total impulse.
    pub direction: [f32; 3],
    /// The total impulse's size at strength 1, N·s: a hit of `momentum` along
    /// `direction` at `center` plays the excitation at strength 1.
    pub momentum: f32,
}

/// Where excitation `index` lands. QV_ERROR_MISSING_SECTION without `HITS`,
/// QV_ERROR_OUT_OF_RANGE for an index ≥ excitation_count.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_landing(p: *const qv_portrait, index: u32, out: *mut qv_landing) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        if !cfg!(feature = "hits") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        if index >= p.meta().excitation_count {
            return Err(Status::QV_ERROR_OUT_OF_RANGE);
        }
        let l = p.landing(index).ok_or(Status::QV_ERROR_MISSING_SECTION)?;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = qv_landing { center: l.center, radius: l.radius_m, direction: l.direction, momentum: l.momentum_n_s };
        Ok(())
    });
    status_of(result)
}

/// The morph-target weight scales of `quaver export`'s glTF into `scales[0..r]`: an
/// engine that plays the export's blend shapes sets weight i to q_i × scales[i] each
/// frame, q from `qv_player_reduced_state` (powers of two: exact; within ±1 over the
/// library's states).
///
/// # Safety
/// `p` is NULL or an open portrait; `scales` is NULL or writable for `scales_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_morph_weight_scales(p: *const qv_portrait, scales: *mut f32, scales_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let r = p.reduced_dim();
        // SAFETY: `scales` is NULL or writable for `scales_len` floats per the contract.
        crate::morph::weight_scales(&p, unsafe { out_slice(scales, scales_len, r) }?)
    });
    status_of(result)
}
