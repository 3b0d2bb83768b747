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

// Normals and tangents that hold at any rotation, from deformed positions (the GPU twin
// of qv_player_frames): cs_positions writes every vertex's p_v into quaver_deformed_out
// (3 floats a vertex; dispatch ceil(vertex_count / 64) workgroups), then vs_main_ring
// reads that buffer back as quaver_deformed and shades from each vertex's ring
// (qv_portrait_ring: offsets [vertex_count + 1], pairs [2 pair_count]) and the rest
// tangents (qv_portrait_attribute QV_ATTRIBUTE_TANGENT, 4 floats a vertex).
struct QuaverRingParams {
    vertex_count: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(1) @binding(0) var<storage, read_write> quaver_deformed_out: array<f32>;
@group(1) @binding(1) var<storage, read> quaver_deformed: array<f32>;
@group(1) @binding(2) var<storage, read> quaver_ring_offsets: array<u32>;
@group(1) @binding(3) var<storage, read> quaver_ring_pairs: array<u32>;
@group(1) @binding(4) var<storage, read> quaver_rest_tangents: array<f32>;
@group(1) @binding(5) var<uniform> quaver_ring_params: QuaverRingParams;

@compute @workgroup_size(64)
fn cs_positions(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if (v >= quaver_ring_params.vertex_count) {
        return;
    }
    let p = quaver_position(v);
    quaver_deformed_out[3u * v] = p.x;
    quaver_deformed_out[3u * v + 1u] = p.y;
    quaver_deformed_out[3u * v + 2u] = p.z;
}

fn quaver_deformed_at(v: u32) -> vec3<f32> {
    return vec3<f32>(quaver_deformed[3u * v], quaver_deformed[3u * v + 1u], quaver_deformed[3u * v + 2u]);
}

fn quaver_rest_at(v: u32) -> vec3<f32> {
    return vec3<f32>(quaver_rest[3u * v], quaver_rest[3u * v + 1u], quaver_rest[3u * v + 2u]);
}

// The unit normal of vertex v: the area-weighted normal of its ring's deformed triangles.
fn quaver_ring_normal(v: u32) -> vec3<f32> {
    let x = quaver_deformed_at(v);
    var n = vec3<f32>(0.0);
    for (var k = quaver_ring_offsets[v]; k < quaver_ring_offsets[v + 1u]; k = k + 1u) {
        n = n + cross(quaver_deformed_at(quaver_ring_pairs[2u * k]) - x, quaver_deformed_at(quaver_ring_pairs[2u * k + 1u]) - x);
    }
    let l = length(n);
    return select(vec3<f32>(0.0), n / l, l > 0.0);
}

// v turned by the shortest rotation taking unit a to unit b (the tangent's fallback).
fn quaver_shortest_rotation(a: vec3<f32>, b: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let c = dot(a, b);
    if (c > -1.0 + 1e-6) {
        let k = cross(a, b);
        return v + cross(k, v) + cross(k, cross(k, v)) / (1.0 + c);
    }
    let u = normalize(select(cross(a, vec3<f32>(0.0, 1.0, 0.0)), cross(a, vec3<f32>(1.0, 0.0, 0.0)), abs(a.x) < 0.9));
    return 2.0 * dot(u, v) * u - v;
}

// The rest tangent of v carried by its ring's deformation (the affine map that best
// takes the ring's rest edges to its deformed ones), made orthogonal to n; w is kept.
fn quaver_ring_tangent(v: u32, n: vec3<f32>) -> vec4<f32> {
    let x = quaver_deformed_at(v);
    let x0 = quaver_rest_at(v);
    let start = quaver_ring_offsets[v];
    let end = quaver_ring_offsets[v + 1u];
    var n0 = vec3<f32>(0.0);
    for (var k = start; k < end; k = k + 1u) {
        n0 = n0 + cross(quaver_rest_at(quaver_ring_pairs[2u * k]) - x0, quaver_rest_at(quaver_ring_pairs[2u * k + 1u]) - x0);
    }
    var t = vec3<f32>(quaver_rest_tangents[4u * v], quaver_rest_tangents[4u * v + 1u], quaver_rest_tangents[4u * v + 2u]);
    let l0 = length(n0);
    if (l0 > 0.0 && dot(n, n) > 0.0) {
        let m0 = n0 / l0;
        var th = t - m0 * dot(t, m0);
        let lh = length(th);
        th = select(vec3<f32>(0.0), th / lh, lh > 0.0);
        let bh = cross(m0, th);
        var a = 0.0;
        var b = 0.0;
        var c = 0.0;
        var along_t = vec3<f32>(0.0);
        var along_b = vec3<f32>(0.0);
        for (var k = 2u * start; k < 2u * end; k = k + 1u) {
            let corner = quaver_ring_pairs[k];
            let e0 = quaver_rest_at(corner) - x0;
            let d = quaver_deformed_at(corner) - x;
            let alpha = dot(e0, th);
            let beta = dot(e0, bh);
            a = a + alpha * alpha;
            b = b + alpha * beta;
            c = c + beta * beta;
            along_t = along_t + d * alpha;
            along_b = along_b + d * beta;
        }
        var carried = along_t * c - along_b * b;
        carried = carried - n * dot(carried, n);
        if (a * c - b * b > 1e-6 * (a + c) * (a + c) && dot(carried, carried) > 0.0) {
            t = carried;
        } else {
            t = quaver_shortest_rotation(m0, n, t);
            t = t - n * dot(n, t);
        }
    }
    let lt = length(t);
    return vec4<f32>(select(vec3<f32>(0.0), t / lt, lt > 0.0), quaver_rest_tangents[4u * v + 3u]);
}

struct QuaverFramedOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
}

@vertex
fn vs_main_ring(@builtin(vertex_index) v: u32) -> QuaverFramedOut {
    let p = quaver_deformed_at(v);
    var out: QuaverFramedOut;
    out.clip = quaver_params.view_projection * vec4<f32>(p, 1.0);
    out.world = p;
    out.normal = quaver_ring_normal(v);
    out.tangent = quaver_ring_tangent(v, out.normal);
    return out;
}
