#version 450
// quaver vertex reconstruction on the GPU: p = p_rest + U q, from any basis layout (see
// quaver.wgsl for the buffer contents and the element formula; the same std430 arrays,
// U as uint words). Define QUAVER_NORMALS to also reconstruct normals from the
// portrait's normal basis (bindings 4 and 5), QUAVER_TRANSFER to evaluate ambient
// occlusion from the portrait's radiance transfer (bindings 6 to 9, as in quaver.wgsl).

layout(std430, set = 0, binding = 0) readonly buffer QuaverBasis { uint quaver_basis[]; };
layout(std430, set = 0, binding = 1) readonly buffer QuaverRest { float quaver_rest[]; };
layout(std430, set = 0, binding = 2) readonly buffer QuaverQ { float quaver_q[]; };
layout(std140, set = 0, binding = 3) uniform QuaverParams {
    mat4 view_projection;
    uint reduced_dim;
    uint q_offset;
    // qv_basis_layout, strides in elements; element_f16 = 1 for QV_ELEMENT_F16.
    uint block;
    uint block_stride;
    uint mode_stride;
    uint axis_stride;
    uint lane_stride;
    uint element_f16;
};

float quaver_element(uint v, uint i, uint a) {
    uint e = (v / block) * block_stride + i * mode_stride + a * axis_stride + (v % block) * lane_stride;
    if (element_f16 != 0u) {
        vec2 pair = unpackHalf2x16(quaver_basis[e >> 1u]);
        return (e & 1u) == 1u ? pair.y : pair.x;
    }
    return uintBitsToFloat(quaver_basis[e]);
}

layout(location = 0) out vec3 world;
#ifdef QUAVER_NORMALS
layout(std430, set = 0, binding = 4) readonly buffer QuaverNormalRest { float quaver_normal_rest[]; };
layout(std430, set = 0, binding = 5) readonly buffer QuaverNormalBasis { float quaver_normal_basis[]; };
layout(location = 1) out vec3 normal;

vec3 quaver_normal(uint v) {
    vec3 n = vec3(quaver_normal_rest[3u * v], quaver_normal_rest[3u * v + 1u], quaver_normal_rest[3u * v + 2u]);
    uint row = 3u * reduced_dim * v;
    for (uint i = 0u; i < reduced_dim; i++) {
        float qi = quaver_q[q_offset + i];
        uint at = row + 3u * i;
        n += qi * vec3(quaver_normal_basis[at], quaver_normal_basis[at + 1u], quaver_normal_basis[at + 2u]);
    }
    return normalize(n);
}
#endif

#ifdef QUAVER_TRANSFER
layout(std430, set = 0, binding = 6) readonly buffer QuaverTransferRest { float quaver_transfer_rest[]; };
layout(std430, set = 0, binding = 7) readonly buffer QuaverTransferBasis { float quaver_transfer_basis[]; };
layout(std430, set = 0, binding = 8) readonly buffer QuaverTransferC { float quaver_transfer_c[]; };
layout(std140, set = 0, binding = 9) uniform QuaverTransferParams {
    uint transfer_rank;
    uint transfer_vertex_count;
    uint c_offset;
    uint transfer_pad;
};
layout(location = 2) out float occlusion;

float quaver_ambient_occlusion(uint v) {
    float ao = quaver_transfer_rest[v];
    for (uint i = 0u; i < transfer_rank; i++) ao += quaver_transfer_c[c_offset + i] * quaver_transfer_basis[i * transfer_vertex_count + v];
    return clamp(ao, 0.0, 1.0);
}
#endif

vec3 quaver_position(uint v) {
    vec3 p = vec3(quaver_rest[3u * v], quaver_rest[3u * v + 1u], quaver_rest[3u * v + 2u]);
    for (uint i = 0u; i < reduced_dim; i++) {
        float qi = quaver_q[q_offset + i];
        p += qi * vec3(quaver_element(v, i, 0u), quaver_element(v, i, 1u), quaver_element(v, i, 2u));
    }
    return p;
}

void main() {
    vec3 p = quaver_position(uint(gl_VertexIndex));
    world = p;
#ifdef QUAVER_NORMALS
    normal = quaver_normal(uint(gl_VertexIndex));
#endif
#ifdef QUAVER_TRANSFER
    occlusion = quaver_ambient_occlusion(uint(gl_VertexIndex));
#endif
    gl_Position = view_projection * vec4(p, 1.0);
}
