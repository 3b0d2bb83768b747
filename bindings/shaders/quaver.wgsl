// quaver vertex reconstruction on the GPU: p = p_rest + U q.
//
// Upload once per portrait (qv_portrait_basis gives pointers and strides):
//   basis: U as f32, vertex-major [vertex][mode][xyz]  (basis_vertex_stride = 12 r bytes)
//   rest:  p_rest as f32 [vertex][xyz]                (rest_vertex_stride = 12 bytes)
// Upload every frame, per instance: q (qv_player_reduced_state, reduced_dim floats),
// all instances packed one after another; params.q_offset picks this draw's.
// Vertex v of the render mesh is @builtin(vertex_index) (draw with the portrait's
// vertex order, indices from qv_portrait_triangles).
// Normals (vs_main_normals) need the portrait's linear normal basis (qv_basis.normal_rest,
// .normal_basis; baked with [output] normal_basis = true): n = normalize(n_rest + N q),
// N laid out like U.

struct QuaverParams {
    view_projection: mat4x4<f32>,
    reduced_dim: u32,
    q_offset: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<storage, read> quaver_basis: array<f32>;
@group(0) @binding(1) var<storage, read> quaver_rest: array<f32>;
@group(0) @binding(2) var<storage, read> quaver_q: array<f32>;
@group(0) @binding(3) var<uniform> quaver_params: QuaverParams;
@group(0) @binding(4) var<storage, read> quaver_normal_rest: array<f32>;
@group(0) @binding(5) var<storage, read> quaver_normal_basis: array<f32>;

fn quaver_position(v: u32) -> vec3<f32> {
    let r = quaver_params.reduced_dim;
    var p = vec3<f32>(quaver_rest[3u * v], quaver_rest[3u * v + 1u], quaver_rest[3u * v + 2u]);
    let row = 3u * r * v;
    for (var i = 0u; i < r; i = i + 1u) {
        let qi = quaver_q[quaver_params.q_offset + i];
        let at = row + 3u * i;
        p = p + qi * vec3<f32>(quaver_basis[at], quaver_basis[at + 1u], quaver_basis[at + 2u]);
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
