//! The C ABI (docs/ARCHITECTURE.md; README, "C ABI"), exported unmangled and mirrored by
//! `include/quaver.h` (cbindgen). Every function checks its pointers, returns a
//! `qv_status`, writes outputs only on success, and never panics or allocates.
#![allow(non_camel_case_types)]

use core::ffi::{c_char, c_void, CStr};
use core::mem::{align_of, size_of};
use core::ptr;
use core::slice;

use crate::format;
use crate::player::{Player, PlayerState};
use crate::portrait::Portrait;
use crate::reconstruct::{reconstruct, reconstruct_many};
use crate::sections::basis::{Basis, Blocks, BLOCK};
use crate::status::{qv_status, QvResult, Status};

mod info;
mod render;
pub use info::*;
pub use render::*;

/// Required alignment of the portrait bytes passed to `qv_portrait_open`.
pub const QV_PORTRAIT_ALIGNMENT: usize = 16;
/// Required alignment of the memory passed to `qv_player_init`.
pub const QV_PLAYER_ALIGNMENT: usize = 16;

/// A validated portrait: the caller's bytes themselves, never written.
pub struct qv_portrait {
    _bytes: [u8; 0],
}

/// A player living in caller-provided memory.
pub struct qv_player {
    _memory: [u8; 0],
}

/// Counts and parameters of a portrait.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct qv_portrait_info {
    /// Render vertices reconstructed by `qv_player_positions`.
    pub vertex_count: u32,
    /// r: reduced coordinates per state.
    pub reduced_dim: u32,
    pub excitation_count: u32,
    pub force_count: u32,
    /// IRFs of all excitations and continuations together.
    pub irf_count: u32,
    /// Bake time step between stored samples, seconds.
    pub sample_dt: f32,
    /// Velocity weight τ_c of the lookup distance, seconds.
    pub tau_c: f32,
    /// Mismatch blend rate λ, per second.
    pub lambda: f32,
    /// 0 f32, 1 f16, 2 16-bit fixed point.
    pub trajectory_encoding: u32,
    /// 1 when the portrait stores velocity samples (cubic interpolation).
    pub has_velocities: u32,
    /// 1 when the portrait stores excitation names.
    pub has_names: u32,
    /// 1 when `qv_player_normals` works: render triangles or a normal basis stored, and
    /// the library built with `normals`.
    pub has_normals: u32,
    /// 1 when `qv_player_bounds` works: extents stored and the library built with them.
    pub has_bounds: u32,
    /// Render triangles `qv_portrait_triangles` copies out (0 without normals).
    pub triangle_count: u32,
    /// 1 when the portrait stores a linear normal basis (`qv_basis.normal_basis`).
    pub has_normal_basis: u32,
}

/// Element type of `qv_basis` and `qv_basis_layout` arrays: IEEE binary32.
pub const QV_ELEMENT_F32: u32 = 0;
/// Element type of a `qv_basis_layout` basis: IEEE binary16.
pub const QV_ELEMENT_F16: u32 = 1;
/// `qv_basis_layout.layout`: [vertex][mode][xyz] (block = 1).
pub const QV_LAYOUT_VERTEX_MAJOR: u32 = 0;
/// `qv_basis_layout.layout`: blocks of `block` vertices, [block][mode][xyz][lane].
pub const QV_LAYOUT_BLOCKED: u32 = 1;

/// Where the basis U and the rest positions lie inside the portrait bytes, for
/// uploading them to the GPU and reconstructing p = p_rest + U q in a vertex shader.
/// Element (vertex v, mode i, axis a) of U is at byte
/// `v * basis_vertex_stride + i * basis_mode_stride + a * 4` from `basis`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct qv_basis {
    /// U, vertex-major: [vertex][mode][xyz]. Points into the portrait's bytes.
    pub basis: *const f32,
    /// p_rest: [vertex][xyz]. Points into the portrait's bytes.
    pub rest: *const f32,
    /// QV_ELEMENT_F32.
    pub element_type: u32,
    pub vertex_count: u32,
    pub reduced_dim: u32,
    /// Bytes from one vertex's rows of U to the next (12 × reduced_dim).
    pub basis_vertex_stride: u32,
    /// Bytes from one mode to the next within a vertex (12).
    pub basis_mode_stride: u32,
    /// Bytes from one rest position to the next (12).
    pub rest_vertex_stride: u32,
    /// The linear normal basis, or NULL when the portrait stores none: unnormalised rest
    /// normals [vertex][xyz] (stride rest_vertex_stride) and their derivatives N
    /// [vertex][mode][xyz] (strides as U); a vertex's normal is
    /// normalize(normal_rest + N q).
    pub normal_rest: *const f32,
    pub normal_basis: *const f32,
}

/// Where the basis U and the rest positions lie inside the portrait bytes, in whichever
/// layout and element type the portrait stores them, for uploading them to the GPU and
/// reconstructing p = p_rest + U q in a vertex shader (`bindings/shaders`). Element
/// (vertex v, mode i, axis a) of U is at byte
/// `(v / block) * block_stride + i * mode_stride + a * axis_stride + (v % block) * lane_stride`
/// from `basis`; a vertex-major basis has block 1.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct qv_basis_layout {
    /// U. Points into the portrait's bytes.
    pub basis: *const c_void,
    /// p_rest: [vertex][xyz] f32. Points into the portrait's bytes.
    pub rest: *const f32,
    /// QV_LAYOUT_VERTEX_MAJOR or QV_LAYOUT_BLOCKED.
    pub layout: u32,
    /// QV_ELEMENT_F32 or QV_ELEMENT_F16.
    pub element_type: u32,
    /// Vertices per block (1 for vertex-major).
    pub block: u32,
    pub vertex_count: u32,
    pub reduced_dim: u32,
    /// Bytes, as in the formula above.
    pub block_stride: u32,
    pub mode_stride: u32,
    pub axis_stride: u32,
    pub lane_stride: u32,
    /// Bytes from one rest position to the next (12).
    pub rest_vertex_stride: u32,
    /// The linear normal basis, or NULL when the portrait stores none: unnormalised rest
    /// normals [vertex][xyz] f32 and their derivatives N [vertex][mode][xyz] f32 (always
    /// vertex-major, 12 × reduced_dim bytes per vertex).
    pub normal_rest: *const f32,
    pub normal_basis: *const f32,
}

/// Where the radiance transfer lies inside the portrait bytes, for a shader that
/// evaluates it itself from the coordinates `qv_player_transfer_coordinates` gives: the
/// value of vertex v, channel k is rest[k * vertex_count + v] plus the sum over modes i
/// of basis[(k * rank + i) * vertex_count + v] · c_i, then AO clamped to [0, 1] and the
/// bent normal (channels 1..3 when channels = 4) normalised.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct qv_transfer_layout {
    /// [channel][vertex] f32, the transfer at rest. Points into the portrait's bytes.
    pub rest: *const f32,
    /// [channel][mode][vertex] f32. Points into the portrait's bytes.
    pub basis: *const f32,
    /// 1: AO; 4: AO, bent normal x, y, z.
    pub channels: u32,
    /// Transfer modes (coordinates per state).
    pub rank: u32,
    pub vertex_count: u32,
}

/// A box that contains every vertex: min and max corner.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct qv_bounds {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

/// Where a player is, for debugging and for skipping work at rest.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct qv_player_state {
    /// Force currently applied.
    pub force: u32,
    /// IRF being played; UINT32_MAX at rest.
    pub irf: u32,
    /// Seconds since that IRF (or rest) began.
    pub local_time: f32,
    /// 1 while nothing plays and the body follows its rest state.
    pub at_rest: u32,
}

/// What the caller's player memory holds, before the float buffer.
#[repr(C)]
struct PlayerMemory {
    magic: u64,
    portrait: Portrait<'static>,
    state: PlayerState,
}

const PLAYER_MAGIC: u64 = u64::from_le_bytes(*b"qvPLAYR1");
const FLOATS_OFFSET: usize = size_of::<PlayerMemory>().next_multiple_of(QV_PLAYER_ALIGNMENT);
const _: () = assert!(align_of::<PlayerMemory>() <= QV_PLAYER_ALIGNMENT);

fn status_of(result: QvResult<()>) -> qv_status {
    match result {
        Ok(()) => qv_status::QV_OK,
        Err(status) => status,
    }
}

/// Rebuilds the view of a portrait that `qv_portrait_open` returned.
///
/// # Safety
/// `p` is NULL or came from `qv_portrait_open`, and its bytes are alive and unchanged.
unsafe fn portrait<'a>(p: *const qv_portrait) -> QvResult<Portrait<'a>> {
    if p.is_null() {
        return Err(Status::QV_ERROR_NULL_POINTER);
    }
    // SAFETY: an opened portrait is at least a header long and states its own size.
    let head = unsafe { slice::from_raw_parts(p.cast::<u8>(), format::HEADER_SIZE) };
    let size = usize::try_from(Portrait::stated_size(head)?).map_err(|_| Status::QV_ERROR_MALFORMED)?;
    // SAFETY: qv_portrait_open checked that the caller's buffer is exactly `size` bytes.
    let bytes = unsafe { slice::from_raw_parts(p.cast::<u8>(), size) };
    Portrait::reopen(bytes)
}

/// # Safety
/// `out` is NULL or valid for writes of `count` elements.
unsafe fn out_slice<'a, T>(out: *mut T, len: usize, count: usize) -> QvResult<&'a mut [T]> {
    if out.is_null() {
        return Err(Status::QV_ERROR_NULL_POINTER);
    }
    if len < count {
        return Err(Status::QV_ERROR_BUFFER_TOO_SMALL);
    }
    if (out as usize) % align_of::<T>() != 0 {
        return Err(Status::QV_ERROR_MISALIGNED);
    }
    // SAFETY: the caller guarantees `len` writable elements, and count ≤ len.
    Ok(unsafe { slice::from_raw_parts_mut(out, count) })
}

/// The parts of an initialised player.
///
/// # Safety
/// `player` is NULL or came from `qv_player_init` on memory still alive, and no other
/// thread uses it mutably at the same time.
unsafe fn player_parts<'a>(player: *const qv_player) -> QvResult<(&'a PlayerMemory, &'a [f32])> {
    if player.is_null() {
        return Err(Status::QV_ERROR_NULL_POINTER);
    }
    if (player as usize) % QV_PLAYER_ALIGNMENT != 0 {
        return Err(Status::QV_ERROR_MISALIGNED);
    }
    // SAFETY: init wrote a PlayerMemory at this aligned address.
    let memory = unsafe { &*player.cast::<PlayerMemory>() };
    if memory.magic != PLAYER_MAGIC {
        return Err(Status::QV_ERROR_BAD_PLAYER);
    }
    let floats = Player::buffer_len(&memory.portrait);
    // SAFETY: init checked that the memory holds FLOATS_OFFSET + floats × 4 bytes.
    let buffer = unsafe { slice::from_raw_parts(player.cast::<u8>().add(FLOATS_OFFSET).cast::<f32>(), floats) };
    Ok((memory, buffer))
}

/// The reduced coordinates q in an initialised player's float buffer (see
/// `Player::reduced_state` for the layout).
fn reduced_state<'a>(memory: &PlayerMemory, buffer: &'a [f32]) -> QvResult<&'a [f32]> {
    let r = memory.portrait.reduced_dim();
    buffer.get(2 * r..3 * r).ok_or(Status::QV_ERROR_BAD_PLAYER)
}

/// Runs `f` on a mutable player and stores its new state on success.
///
/// # Safety
/// As `player_parts`, and no other thread uses the player at all during the call.
unsafe fn with_player(player: *mut qv_player, f: impl FnOnce(&mut Player<'_, '_>) -> QvResult<()>) -> qv_status {
    // SAFETY: forwarded contract; the shared borrow ends before the mutable one starts.
    let (portrait, state, floats) = match unsafe { player_parts(player) } {
        Ok((memory, buffer)) => (memory.portrait, memory.state, buffer.len()),
        Err(status) => return status,
    };
    // SAFETY: exclusive use per the contract; the buffer lies inside the player memory.
    let buffer = unsafe { slice::from_raw_parts_mut(player.cast::<u8>().add(FLOATS_OFFSET).cast::<f32>(), floats) };
    let mut p = match Player::resume(portrait, state, buffer) {
        Ok(p) => p,
        Err(status) => return status,
    };
    let result = f(&mut p);
    if result.is_ok() {
        let new_state = p.state();
        // SAFETY: as above; `p` no longer borrows the header.
        unsafe { (*player.cast::<PlayerMemory>()).state = new_state };
    }
    status_of(result)
}

/// Library version, (major << 22) | (minor << 12) | patch.
#[no_mangle]
pub extern "C" fn qv_version() -> u32 {
    crate::VERSION
}

/// Static description of a status; never NULL. Any integer is safe, unknown values
/// give "unknown status".
#[no_mangle]
pub extern "C" fn qv_status_str(status: qv_status_value) -> *const c_char {
    Status::describe(status).as_ptr().cast()
}

/// A status as it crosses the ABI from C: a plain integer, so any value is defined.
pub type qv_status_value = u32;

/// Validates a portrait in place. Safe on untrusted bytes: checks magic, version, exact
/// length, CRC-32C checksum, every section's bounds and alignment, every count, index
/// and float. `data` must start on a QV_PORTRAIT_ALIGNMENT boundary and stay alive and
/// unchanged while the portrait or any of its players is in use; it is never written.
/// On QV_OK, `*out` is the handle (no memory is allocated; nothing to close).
/// Returns QV_ERROR_CHECKSUM if any byte after the header was altered.
///
/// # Safety
/// `data` is NULL or readable for `size` bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_open(data: *const c_void, size: usize, out: *mut *const qv_portrait) -> qv_status {
    if data.is_null() || out.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: the caller guarantees `size` readable bytes at `data`.
    let bytes = unsafe { slice::from_raw_parts(data.cast::<u8>(), size) };
    match Portrait::open(bytes) {
        Ok(_) => {
            // SAFETY: `out` is non-null and writable per the contract.
            unsafe { out.write(data.cast()) };
            qv_status::QV_OK
        }
        Err(status) => status,
    }
}

/// Counts and parameters of a portrait.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_get_info(p: *const qv_portrait, out: *mut qv_portrait_info) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        // SAFETY: `out` is NULL or writable per the contract; out_slice checks NULL and alignment.
        let dst = unsafe { out_slice(out, 1, 1) }?;
        let m = p.meta();
        dst[0] = qv_portrait_info {
            vertex_count: m.vertex_count,
            reduced_dim: m.reduced_dim,
            excitation_count: m.excitation_count,
            force_count: m.force_count,
            irf_count: m.irf_count,
            sample_dt: m.sample_dt_s,
            tau_c: m.tau_c_s,
            lambda: m.lambda_per_s,
            trajectory_encoding: m.encoding as u32,
            has_velocities: p.has_velocities() as u32,
            has_names: p.name(0).is_some() as u32,
            has_normals: (p.triangles().is_some() || p.normal_basis().is_some()) as u32,
            has_bounds: p.bounds().is_some() as u32,
            triangle_count: p.triangles().map_or(0, |t| t.count() as u32),
            has_normal_basis: p.normal_basis().is_some() as u32,
        };
        Ok(())
    });
    status_of(result)
}

/// Copies the rest positions (xyz per vertex, 3 × vertex_count floats) into `xyz`.
/// Returns QV_ERROR_BUFFER_TOO_SMALL when xyz_len < 3 × vertex_count.
///
/// # Safety
/// `p` is NULL or an open portrait; `xyz` is NULL or writable for `xyz_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_rest_positions(p: *const qv_portrait, xyz: *mut f32, xyz_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let rest = p.rest_positions();
        // SAFETY: `xyz` is NULL or writable for `xyz_len` floats per the contract.
        unsafe { out_slice(xyz, xyz_len, rest.len()) }?.copy_from_slice(rest);
        Ok(())
    });
    status_of(result)
}

/// Where U and p_rest lie in the portrait's bytes, and their layout (see `qv_basis`),
/// for a portrait whose basis is vertex-major f32. QV_ERROR_UNSUPPORTED_LAYOUT for a
/// blocked basis (the default of newer bakes): `qv_portrait_basis_layout` describes
/// every layout. The pointers stay valid as long as the portrait's bytes do.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_basis(p: *const qv_portrait, out: *mut qv_basis) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let m = p.meta();
        let row = m.reduced_dim.checked_mul(12).ok_or(Status::QV_ERROR_MALFORMED)?;
        let Basis::Vertex(values) = p.basis() else { return Err(Status::QV_ERROR_UNSUPPORTED_LAYOUT) };
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = qv_basis {
            basis: values.as_ptr(),
            rest: p.rest_positions().as_ptr(),
            element_type: QV_ELEMENT_F32,
            vertex_count: m.vertex_count,
            reduced_dim: m.reduced_dim,
            basis_vertex_stride: row,
            basis_mode_stride: 12,
            rest_vertex_stride: 12,
            normal_rest: p.normal_basis().map_or(ptr::null(), |(n0, _)| n0.as_ptr()),
            normal_basis: p.normal_basis().map_or(ptr::null(), |(_, n)| n.as_ptr()),
        };
        Ok(())
    });
    status_of(result)
}

/// Where the radiance transfer lies in the portrait's bytes (see `qv_transfer_layout`).
/// QV_ERROR_MISSING_SECTION when it stores none, QV_ERROR_UNSUPPORTED_FEATURE when the
/// library was built without `transfer`. The pointers stay valid as long as the
/// portrait's bytes do.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_transfer(p: *const qv_portrait, out: *mut qv_transfer_layout) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let t = crate::transfer::stored(&p)?;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] =
            qv_transfer_layout { rest: t.rest.as_ptr(), basis: t.basis.as_ptr(), channels: t.channels, rank: t.rank, vertex_count: p.meta().vertex_count };
        Ok(())
    });
    status_of(result)
}

/// Where U and p_rest lie in the portrait's bytes, in any layout (see
/// `qv_basis_layout`). The pointers stay valid as long as the portrait's bytes do.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_basis_layout(p: *const qv_portrait, out: *mut qv_basis_layout) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let m = p.meta();
        let r = m.reduced_dim;
        let overflow = Status::QV_ERROR_MALFORMED;
        let (basis, layout, element_type, block, element): (*const c_void, u32, u32, u32, u32) = match p.basis() {
            Basis::Vertex(values) => (values.as_ptr().cast(), QV_LAYOUT_VERTEX_MAJOR, QV_ELEMENT_F32, 1, 4),
            Basis::Blocked(Blocks::F32(values)) => (values.as_ptr().cast(), QV_LAYOUT_BLOCKED, QV_ELEMENT_F32, BLOCK as u32, 4),
            Basis::Blocked(Blocks::F16(values)) => (values.as_ptr().cast(), QV_LAYOUT_BLOCKED, QV_ELEMENT_F16, BLOCK as u32, 2),
        };
        // Vertex-major: a block is one vertex and its lane stride unused; blocked: the
        // lanes of one mode and axis are contiguous.
        let (axis_stride, lane_stride) = if block == 1 { (element, 0) } else { (element * block, element) };
        let mode_stride = axis_stride.checked_mul(3).ok_or(overflow)?;
        let block_stride = mode_stride.checked_mul(r).ok_or(overflow)?;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = qv_basis_layout {
            basis,
            rest: p.rest_positions().as_ptr(),
            layout,
            element_type,
            block,
            vertex_count: m.vertex_count,
            reduced_dim: r,
            block_stride,
            mode_stride,
            axis_stride,
            lane_stride,
            rest_vertex_stride: 12,
            normal_rest: p.normal_basis().map_or(ptr::null(), |(n0, _)| n0.as_ptr()),
            normal_basis: p.normal_basis().map_or(ptr::null(), |(_, n)| n.as_ptr()),
        };
        Ok(())
    });
    status_of(result)
}

/// Copies the render mesh's triangles (3 × triangle_count vertex indices, counter-
/// clockwise seen from outside) into `indices`: the index buffer to draw the positions
/// with. QV_ERROR_MISSING_SECTION when the portrait stores none.
///
/// # Safety
/// `p` is NULL or an open portrait; `indices` is NULL or writable for `indices_len`.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_triangles(p: *const qv_portrait, indices: *mut u32, indices_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        if !cfg!(feature = "normals") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        let corners = p.triangles().ok_or(Status::QV_ERROR_MISSING_SECTION)?.indices();
        // SAFETY: `indices` is NULL or writable for `indices_len` per the contract.
        unsafe { out_slice(indices, indices_len, corners.len()) }?.copy_from_slice(corners);
        Ok(())
    });
    status_of(result)
}

/// Index of the excitation called `name` (NUL-terminated UTF-8).
/// Returns QV_ERROR_MISSING_SECTION when the portrait stores no names,
/// QV_ERROR_NOT_FOUND when none matches.
///
/// # Safety
/// `p` is NULL or an open portrait; `name` is NULL or NUL-terminated; `out_index` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_find_excitation(p: *const qv_portrait, name: *const c_char, out_index: *mut u32) -> qv_status {
    if name.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        // SAFETY: `name` is non-null (checked above) and NUL-terminated per the contract.
        let wanted = unsafe { CStr::from_ptr(name) }.to_bytes();
        let index = p.find_excitation(wanted)?;
        // SAFETY: `out_index` is NULL or writable per the contract.
        unsafe { out_slice(out_index, 1, 1) }?[0] = index;
        Ok(())
    });
    status_of(result)
}

/// Name of excitation `index` (the palette, for tools and scripts): `*name` points
/// into the portrait's bytes at `*name_len` bytes of UTF-8, *not* NUL-terminated.
/// QV_ERROR_MISSING_SECTION when the portrait stores no names, QV_ERROR_OUT_OF_RANGE
/// for an index ≥ excitation_count.
///
/// # Safety
/// `p` is NULL or an open portrait; `name` and `name_len` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_excitation_name(p: *const qv_portrait, index: u32, name: *mut *const c_char, name_len: *mut usize) -> qv_status {
    if name.is_null() || name_len.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        if !cfg!(feature = "names") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        if index >= p.meta().excitation_count {
            return Err(Status::QV_ERROR_OUT_OF_RANGE);
        }
        let text = p.name(index).ok_or(Status::QV_ERROR_MISSING_SECTION)?;
        // SAFETY: both pointers are non-null and writable per the contract.
        unsafe {
            name.write(text.as_ptr().cast());
            name_len.write(text.len());
        }
        Ok(())
    });
    status_of(result)
}

/// The lowest and highest strength excitation `index` was baked with: the range
/// `qv_player_excite_scaled` plays without clamping (1 and 1 for an excitation without
/// a strength range). QV_ERROR_OUT_OF_RANGE for an index ≥ excitation_count.
///
/// # Safety
/// `p` is NULL or an open portrait; `lowest` and `highest` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_strength_range(p: *const qv_portrait, index: u32, lowest: *mut f32, highest: *mut f32) -> qv_status {
    if lowest.is_null() || highest.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let (lo, hi) = p.strength_range(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        // SAFETY: both pointers are writable per the contract (out_slice checks alignment).
        let (lowest, highest) = unsafe { (out_slice(lowest, 1, 1)?, out_slice(highest, 1, 1)?) };
        lowest[0] = lo;
        highest[0] = hi;
        Ok(())
    });
    status_of(result)
}

/// Bytes of memory a player of this portrait needs (aligned to QV_PLAYER_ALIGNMENT).
/// 0 when `p` is NULL.
///
/// # Safety
/// `p` is NULL or an open portrait.
#[no_mangle]
pub unsafe extern "C" fn qv_player_memory_size(p: *const qv_portrait) -> usize {
    // SAFETY: forwarded contract.
    match unsafe { portrait(p) } {
        Ok(p) => FLOATS_OFFSET + Player::buffer_len(&p) * size_of::<f32>(),
        Err(_) => 0,
    }
}

/// Creates a player at rest in caller memory: `memory` must be aligned to
/// QV_PLAYER_ALIGNMENT and hold qv_player_memory_size(p) bytes. Nothing is allocated;
/// the player needs no destruction. Its memory may be copied (memcpy) to snapshot and
/// later restore the player's whole state.
///
/// # Safety
/// `p` is NULL or an open portrait; `memory` is NULL or writable for `memory_size`
/// bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_player_init(p: *const qv_portrait, memory: *mut c_void, memory_size: usize, out: *mut *mut qv_player) -> qv_status {
    if memory.is_null() || out.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let portrait = match unsafe { portrait(p) } {
        Ok(p) => p,
        Err(status) => return status,
    };
    if (memory as usize) % QV_PLAYER_ALIGNMENT != 0 {
        return qv_status::QV_ERROR_MISALIGNED;
    }
    let floats = Player::buffer_len(&portrait);
    if memory_size < FLOATS_OFFSET + floats * size_of::<f32>() {
        return qv_status::QV_ERROR_BUFFER_TOO_SMALL;
    }
    // SAFETY: the memory is writable, aligned and large enough for header and buffer.
    let buffer = unsafe { slice::from_raw_parts_mut(memory.cast::<u8>().add(FLOATS_OFFSET).cast::<f32>(), floats) };
    let state = match Player::new(portrait, buffer) {
        Ok(p) => p.state(),
        Err(status) => return status,
    };
    let header = PlayerMemory { magic: PLAYER_MAGIC, portrait, state };
    // SAFETY: as above; `out` is writable per the contract.
    unsafe {
        ptr::write(memory.cast::<PlayerMemory>(), header);
        out.write(memory.cast());
    }
    qv_status::QV_OK
}

/// Back to rest under force 0, as just after init.
///
/// # Safety
/// `player` is NULL or an initialised player, used by no other thread meanwhile.
#[no_mangle]
pub unsafe extern "C" fn qv_player_reset(player: *mut qv_player) -> qv_status {
    // SAFETY: forwarded contract.
    unsafe { with_player(player, |p| p.reset()) }
}

/// Applies excitation `excitation` (an index below excitation_count): plays its IRF
/// whose start state is nearest the current state. An entry baked with neighbours (other
/// strengths of its family, or other weights of a mix it ends or lies on) also weighs
/// theirs, as `qv_player_excite_scaled` at its own strength or `qv_player_excite_mix` at
/// its own weight choose: from rest it plays its own IRF. QV_ERROR_OUT_OF_RANGE for a
/// bad index.
///
/// # Safety
/// `player` is NULL or an initialised player, used by no other thread meanwhile.
#[no_mangle]
pub unsafe extern "C" fn qv_player_excite(player: *mut qv_player, excitation: u32) -> qv_status {
    // SAFETY: forwarded contract.
    unsafe { with_player(player, |p| p.excite(excitation)) }
}

/// Applies excitation `excitation` at `strength` times its designer's Δv (1 is what
/// `qv_player_excite` plays). Plays the response baked at one of the portrait's
/// strengths of that excitation, or the blend of two, whose start after its own impulse
/// is nearest the current state after this one: from rest, the two strengths around the
/// request, weighted linearly in strength; at a baked strength, that strength's response;
/// while moving, whichever the family's responses match best, the strength each misses
/// counted in the distance. Outside the baked range the strength clamps to it, and an
/// excitation baked at one strength only plays that one (see
/// `qv_portrait_strength_range`). QV_ERROR_NOT_FINITE for NaN or infinity,
/// QV_ERROR_OUT_OF_RANGE for a negative strength or a bad index; the player is then
/// unchanged.
///
/// # Safety
/// `player` is NULL or an initialised player, used by no other thread meanwhile.
#[no_mangle]
pub unsafe extern "C" fn qv_player_excite_scaled(player: *mut qv_player, excitation: u32, strength: f32) -> qv_status {
    // SAFETY: forwarded contract.
    unsafe { with_player(player, |p| p.excite_scaled(excitation, strength)) }
}

/// Applies the impulse (1 − weight) Δv_a + weight Δv_b, between excitations `a` and `b`
/// of the same force: a hit in between two baked directions (or places). Chooses among
/// the responses at the weights the pair was baked at (a and b are weights 0 and 1; a
/// scene may bake levels in between) as `qv_player_excite_scaled` chooses among
/// strengths: from rest the two neighbouring weights blended linearly in `weight`; while
/// moving the response, or blend of two, whose start after its own impulse is nearest the
/// current state after this one. `weight` clamps to [0, 1] (0 plays
/// `qv_player_excite(a)`, 1 `qv_player_excite(b)`). QV_ERROR_NOT_FINITE for NaN or
/// infinity, QV_ERROR_OUT_OF_RANGE for a bad index or excitations under different
/// forces; the player is then unchanged.
///
/// # Safety
/// `player` is NULL or an initialised player, used by no other thread meanwhile.
#[no_mangle]
pub unsafe extern "C" fn qv_player_excite_mix(player: *mut qv_player, a: u32, b: u32, weight: f32) -> qv_status {
    // SAFETY: forwarded contract.
    unsafe { with_player(player, |p| p.excite_mix(a, b, weight)) }
}

/// Advances by `dt` seconds: any finite dt ≥ 0, in bounded work however large.
/// QV_ERROR_NOT_FINITE for NaN or infinity, QV_ERROR_OUT_OF_RANGE for dt < 0.
///
/// # Safety
/// `player` is NULL or an initialised player, used by no other thread meanwhile.
#[no_mangle]
pub unsafe extern "C" fn qv_player_advance(player: *mut qv_player, dt: f32) -> qv_status {
    // SAFETY: forwarded contract.
    unsafe { with_player(player, |p| p.advance(dt)) }
}

/// Copies the reduced coordinates q (reduced_dim floats) into `q`.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `q` is NULL
/// or writable for `q_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_player_reduced_state(player: *const qv_player, q: *mut f32, q_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let current = reduced_state(memory, buffer)?;
        // SAFETY: `q` is NULL or writable for `q_len` floats per the contract.
        unsafe { out_slice(q, q_len, current.len()) }?.copy_from_slice(current);
        Ok(())
    });
    status_of(result)
}

/// Writes positions p = p_rest + U q of vertices [first_vertex, first_vertex +
/// vertex_count) into `xyz` (3 floats per vertex). Threads may call this concurrently
/// on one player for disjoint ranges. QV_ERROR_OUT_OF_RANGE for a range past the mesh.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `xyz` is NULL
/// or writable for `xyz_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_player_positions(player: *const qv_player, first_vertex: u32, vertex_count: u32, xyz: *mut f32, xyz_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let q = reduced_state(memory, buffer)?;
        let count = (vertex_count as usize).checked_mul(3).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        // SAFETY: `xyz` is NULL or writable for `xyz_len` floats per the contract.
        let out = unsafe { out_slice(xyz, xyz_len, count) }?;
        reconstruct(&memory.portrait, q, first_vertex, vertex_count, out)
    });
    status_of(result)
}

/// Most players one `qv_players_positions` call reconstructs.
pub const QV_MAX_BATCH: usize = 256;

/// Positions of vertices [first_vertex, first_vertex + vertex_count) for each of the
/// `count` players (all of one portrait), player k's 3 × vertex_count floats at
/// `xyz + k * stride` (stride ≥ 3 × vertex_count floats; xyz_len at least (count − 1) ×
/// stride plus 3 × vertex_count). Reads the basis once for all of them, so it costs less
/// than `count` calls of `qv_player_positions`, and gives the same bits. At most QV_MAX_BATCH
/// players a call (QV_ERROR_OUT_OF_RANGE beyond); QV_ERROR_PORTRAIT_MISMATCH when the
/// players are of different portraits.
///
/// # Safety
/// `players` is NULL or readable for `count` pointers, each NULL or an initialised
/// player not being mutated meanwhile; `xyz` is NULL or writable for `xyz_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_players_positions(
    players: *const *const qv_player,
    count: usize,
    first_vertex: u32,
    vertex_count: u32,
    xyz: *mut f32,
    xyz_len: usize,
    stride: usize,
) -> qv_status {
    if players.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    if count > QV_MAX_BATCH {
        return qv_status::QV_ERROR_OUT_OF_RANGE;
    }
    // SAFETY: the caller guarantees `count` readable pointers.
    let handles = unsafe { slice::from_raw_parts(players, count) };
    let mut states: [&[f32]; QV_MAX_BATCH] = [&[]; QV_MAX_BATCH];
    let mut portrait_bytes: Option<*const u8> = None;
    let mut view = None;
    for (slot, &handle) in states.iter_mut().zip(handles) {
        // SAFETY: forwarded contract, per player.
        let (memory, buffer) = match unsafe { player_parts(handle) } {
            Ok(parts) => parts,
            Err(status) => return status,
        };
        let here = memory.portrait.bytes().as_ptr();
        if portrait_bytes.is_some_and(|first| first != here) {
            return qv_status::QV_ERROR_PORTRAIT_MISMATCH;
        }
        portrait_bytes = Some(here);
        view = Some(memory.portrait);
        *slot = match reduced_state(memory, buffer) {
            Ok(q) => q,
            Err(status) => return status,
        };
    }
    let Some(portrait) = view else { return qv_status::QV_OK };
    let result = (|| {
        let need = match count {
            0 => 0,
            k => (k - 1).checked_mul(stride).and_then(|a| a.checked_add(3 * vertex_count as usize)).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?,
        };
        // SAFETY: `xyz` is NULL or writable for `xyz_len` floats per the contract.
        let out = unsafe { out_slice(xyz, xyz_len, need) }?;
        reconstruct_many(&portrait, states.get(..count).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?, first_vertex, vertex_count, out, stride)
    })();
    status_of(result)
}

/// Where the player is: force, IRF, local time, whether at rest.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `out` is NULL
/// or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_player_get_state(player: *const qv_player, out: *mut qv_player_state) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, _)| {
        let st = memory.state;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] =
            qv_player_state { force: st.force(), irf: st.irf().unwrap_or(u32::MAX), local_time: st.local_time_s(), at_rest: st.irf().is_none() as u32 };
        Ok(())
    });
    status_of(result)
}

/// Unit normals of vertices [first_vertex, first_vertex + vertex_count) into `normals`
/// (3 floats per vertex). With render triangles stored: area-weighted sums of the
/// normals of each vertex's triangles (zero for a vertex on no triangle), exact for the
/// reconstructed mesh; `positions` is NULL, and corners are reconstructed from the state
/// (about 13 vertex reconstructions per normal), or this frame's positions of *all*
/// vertices from `qv_player_positions` (positions_len ≥ 3 × vertex_count of the portrait),
/// which makes a normal cost a few cross products. Without triangles but with a normal
/// basis: normalize(n_rest + N q), about twice the time of positions (the same basis
/// bytes, then a normalisation; `positions` is ignored).
/// QV_ERROR_MISSING_SECTION when the portrait has neither, QV_ERROR_UNSUPPORTED_FEATURE
/// when the library was built without `normals`. Concurrent calls on one player are safe.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `positions` is
/// NULL or readable for `positions_len` floats; `normals` is NULL or writable for
/// `normals_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_player_normals(
    player: *const qv_player,
    positions: *const f32,
    positions_len: usize,
    first_vertex: u32,
    vertex_count: u32,
    normals: *mut f32,
    normals_len: usize,
) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let q = reduced_state(memory, buffer)?;
        let all = if positions.is_null() {
            None
        } else if (positions as usize) % align_of::<f32>() != 0 {
            return Err(Status::QV_ERROR_MISALIGNED);
        } else {
            // SAFETY: the caller guarantees `positions_len` readable floats.
            Some(unsafe { slice::from_raw_parts(positions, positions_len) })
        };
        let count = (vertex_count as usize).checked_mul(3).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        // SAFETY: `normals` is NULL or writable for `normals_len` floats per the contract.
        let out = unsafe { out_slice(normals, normals_len, count) }?;
        crate::surface::normals(&memory.portrait, q, all, first_vertex, vertex_count, out)
    });
    status_of(result)
}

/// Radiance transfer of vertices [first_vertex, first_vertex + vertex_count) at the
/// player's current state into `out`: per vertex `channels` floats (see
/// `qv_transfer_layout`): ambient occlusion in [0, 1] (1 = open sky), then, with 4
/// channels, the unit bent normal (the mean unoccluded direction, world space). It
/// moves with the body: the coordinates follow whatever state the player shows,
/// transitions and strength blends included. `out_len` ≥ channels × vertex_count; `out`
/// is untouched on error. QV_ERROR_MISSING_SECTION when the portrait stores no transfer,
/// QV_ERROR_UNSUPPORTED_FEATURE when the library was built without `transfer`.
/// Concurrent calls on one player are safe.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `out` is NULL
/// or writable for `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_player_transfer(player: *const qv_player, first_vertex: u32, vertex_count: u32, out: *mut f32, out_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let q = reduced_state(memory, buffer)?;
        let t = crate::transfer::stored(&memory.portrait)?;
        let count = (vertex_count as usize).checked_mul(t.channels as usize).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        // SAFETY: `out` is NULL or writable for `out_len` floats per the contract.
        let out = unsafe { out_slice(out, out_len, count) }?;
        crate::transfer::transfer(&memory.portrait, q, first_vertex, vertex_count, crate::transfer::Channels::All, out)
    });
    status_of(result)
}

/// Ambient occlusion alone of vertices [first_vertex, first_vertex + vertex_count) at the
/// player's current state, one float in [0, 1] per vertex (1 = open sky), into `out`
/// (`out_len` ≥ vertex_count); reads only the AO block of the transfer, about as much
/// work as positions. Errors as `qv_player_transfer`; `out` is untouched on error.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `out` is NULL
/// or writable for `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_player_ambient_occlusion(
    player: *const qv_player,
    first_vertex: u32,
    vertex_count: u32,
    out: *mut f32,
    out_len: usize,
) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let q = reduced_state(memory, buffer)?;
        crate::transfer::stored(&memory.portrait)?;
        // SAFETY: `out` is NULL or writable for `out_len` floats per the contract.
        let out = unsafe { out_slice(out, out_len, vertex_count as usize) }?;
        crate::transfer::transfer(&memory.portrait, q, first_vertex, vertex_count, crate::transfer::Channels::AmbientOcclusion, out)
    });
    status_of(result)
}

/// The player's current transfer coordinates c (`rank` floats of `qv_transfer_layout`)
/// into `out` (`out_len` ≥ rank), for shaders that evaluate the transfer on the GPU.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `out` is NULL
/// or writable for `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn qv_player_transfer_coordinates(player: *const qv_player, out: *mut f32, out_len: usize) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let q = reduced_state(memory, buffer)?;
        let t = crate::transfer::stored(&memory.portrait)?;
        // SAFETY: `out` is NULL or writable for `out_len` floats per the contract.
        let out = unsafe { out_slice(out, out_len, t.rank as usize) }?;
        out.copy_from_slice(&crate::transfer::coordinates(&t, q)[..t.rank as usize]);
        Ok(())
    });
    status_of(result)
}

/// A box that contains every vertex of the player's current state, for culling:
/// conservative (never smaller than the mesh), from per-IRF extents computed at bake
/// time, widened by how far the state is from the stored sample it is measured from.
/// QV_ERROR_MISSING_SECTION when the portrait has no extents, QV_ERROR_UNSUPPORTED_FEATURE
/// when the library was built without `bounds`.
///
/// # Safety
/// `player` is NULL or an initialised player not being mutated meanwhile; `out` is NULL
/// or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_player_bounds(player: *const qv_player, out: *mut qv_bounds) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { player_parts(player) }.and_then(|(memory, buffer)| {
        let q = reduced_state(memory, buffer)?;
        let b = crate::surface::bounds(&memory.portrait, q, memory.state.reference(&memory.portrait)?)?;
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = qv_bounds { min: [b[0], b[1], b[2]], max: [b[3], b[4], b[5]] };
        Ok(())
    });
    status_of(result)
}
