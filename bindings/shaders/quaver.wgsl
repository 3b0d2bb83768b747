// quaver vertex reconstruction on the GPU: p = p_rest + U q, from any basis layout the
// portrait stores (qv_portrait_basis_layout gives the pointers and strides).
//
// Upload once per portrait:
//   basis: U's bytes as they lie in the portrait (qv_basis_layout.basis), bound as u32
//          words: f32 elements are the words themselves, f16 elements two per word
//          (low half first). Element (v, i, a) is element number
//            (v / block) * block_stride + i * mode_stride + a * axis_stride + (v % block) * lane_stride
//          with the qv_basis_layout strides divided by the element size (4 or 2 bytes).
//   rest:  p_rest as f32 [vertex][xyz].
// Upload every frame, per instance: q (qv_player_reduced_state, reduced_dim floats),
// all instances packed one after another; params.q_offset picks this draw's.
// Vertex v of the render mesh is @builtin(vertex_index) (draw with the portrait's
// vertex order, indices from qv_portrait_triangles).
// Normals (vs_main_normals) need the portrait's linear normal basis (qv_basis_layout.
// normal_rest, .normal_basis; baked with [output] normal_basis = true):
// n = normalize(n_rest + N q), N f32 [vertex][mode][xyz].
// Ambient occlusion (vs_main_transfer) needs the portrait's radiance transfer
// (qv_portrait_transfer: rest [channel][vertex], basis [channel][mode][vertex], f32;
// baked with [output] transfer = true) and, per frame and instance, the transfer
// coordinates (qv_player_transfer_coordinates, rank floats, packed like q):
// AO = clamp(rest[v] + sum_i basis[i * vertex_count + v] c_i, 0, 1).
// The sums run mode by mode in the player's order; a GPU may fuse multiply-adds, so
// expect agreement to rounding, not to the bit.

struct QuaverParams {
    view_projection: mat4x4<f32>,
    reduced_dim: u32,
    q_offset: u32,
    // qv_basis_layout, strides in elements; element_f16 = 1 for QV_ELEMENT_F16.
    block: u32,
    block_stride: u32,
    mode_stride: u32,
    axis_stride: u32,
    lane_stride: u32,
    element_f16: u32,
}

@group(0) @binding(0) var<storage, read> quaver_basis: array<u32>;
@group(0) @binding(1) var<storage, read> quaver_rest: array<f32>;
@group(0) @binding(2) var<storage, read> quaver_q: array<f32>;
@group(0) @binding(3) var<uniform> quaver_params: QuaverParams;
@group(0) @binding(4) var<storage, read> quaver_normal_rest: array<f32>;
@group(0) @binding(5) var<storage, read> quaver_normal_basis: array<f32>;

// qv_transfer_layout: rank, vertex_count; c_offset picks this draw's coordinates.
struct QuaverTransferParams {
    rank: u32,
    vertex_count: u32,
    c_offset: u32,
    pad: u32,
}

@group(0) @binding(6) var<storage, read> quaver_transfer_rest: array<f32>;
@group(0) @binding(7) var<storage, read> quaver_transfer_basis: array<f32>;
@group(0) @binding(8) var<storage, read> quaver_transfer_c: array<f32>;
@group(0) @binding(9) var<uniform> quaver_transfer_params: QuaverTransferParams;

fn quaver_element(v: u32, i: u32, a: u32) -> f32 {
    let b = quaver_params.block;
    let e = (v / b) * quaver_params.block_stride + i * quaver_params.mode_stride + a * quaver_params.axis_stride + (v % b) * quaver_params.lane_stride;
    if (quaver_params.element_f16 != 0u) {
        let pair = unpack2x16float(quaver_basis[e >> 1u]);
        return select(pair.x, pair.y, (e & 1u) == 1u);
    }
    return bitcast<f32>(quaver_basis[e]);
}

fn quaver_position(v: u32) -> vec3<f32> {
    let r = quaver_params.reduced_dim;
    var p = vec3<f32>(quaver_rest[3u * v], quaver_rest[3u * v + 1u], quaver_rest[3u * v + 2u]);
    for (var i = 0u; i < r; i = i + 1u) {
        let qi = quaver_q[quaver_params.q_offset + i];
        p = p + qi * vec3<f32>(quaver_element(v, i, 0u), quaver_element(v, i, 1u), quaver_element(v, i, 2u));
    }
    return p;
}

fn quaver_normal(v: u32) -> vec3<f32> {
    let r = quaver_params.reduced_dim;
    var n = vec3<f32>(quaver_normal_rest[3u * v], quaver_normal_rest[3u * v + 1u], quaver_normal_rest[3u * v + 2u]);
    let row = 3u * r * v;
    for (var i = 0u; i < r; i = i + 1u) {
        let qi = quaver_q[quaver_params.q_offset + i];
        let at = row + 3u * i;
        n = n + qi * vec3<f32>(quaver_normal_basis[at], quaver_normal_basis[at + 1u], quaver_normal_basis[at + 2u]);
    }
    return normalize(n);
}

struct QuaverVertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) v: u32) -> QuaverVertexOut {
    let p = quaver_position(v);
    var out: QuaverVertexOut;
    out.clip = quaver_params.view_projection * vec4<f32>(p, 1.0);
    out.world = p;
    return out;
}

struct QuaverShadedOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vs_main_normals(@builtin(vertex_index) v: u32) -> QuaverShadedOut {
    let p = quaver_position(v);
    var out: QuaverShadedOut;
    out.clip = quaver_params.view_projection * vec4<f32>(p, 1.0);
    out.world = p;
    out.normal = quaver_normal(v);
    return out;
}

fn quaver_ambient_occlusion(v: u32) -> f32 {
    let t = quaver_transfer_params;
    var ao = quaver_transfer_rest[v];
    for (var i = 0u; i < t.rank; i = i + 1u) {
        ao = ao + quaver_transfer_c[t.c_offset + i] * quaver_transfer_basis[i * t.vertex_count + v];
    }
    return clamp(ao, 0.0, 1.0);
}

struct QuaverOccludedOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) occlusion: f32,
}

@vertex
fn vs_main_transfer(@builtin(vertex_index) v: u32) -> QuaverOccludedOut {
    let p = quaver_position(v);
    var out: QuaverOccludedOut;
    out.clip = quaver_params.view_projection * vec4<f32>(p, 1.0);
    out.world = p;
    out.occlusion = quaver_ambient_occlusion(v);
    return out;
}
