// quaver vertex reconstruction for OpenGL ES 3.0 and WebGL2 (no storage buffers): the
// same p = p_rest + U q as quaver.vert.glsl, with the arrays in data textures. Include
// it after "#version 300 es" and your precision statements, with QUAVER_R (r) defined,
// and call the functions from your vertex shader's main; p_rest (and n_rest, the rest
// AO) come in as vertex attributes. `quaver view` draws through exactly this file.
//
// Textures, NEAREST, QUAVER_TEXTURE_WIDTH texels per row, element e at
// (e % width, e / width):
//   quaver_basis          RGBA32F, texel v·r + i = (U[v][i][x], U[v][i][y], U[v][i][z], 0)
//   quaver_normal_basis   the same for the normal basis (QUAVER_NORMALS)
//   quaver_transfer_basis R32F, texel i·V + v = the AO basis (QUAVER_TRANSFER, with
//                         QUAVER_TRANSFER_RANK and QUAVER_VERTEX_COUNT defined)
//   QUAVER_RING: normals and tangents from deformed positions, at the end of this file
// Uniforms: q packed four to a vec4, quaver_q[(r + 3) / 4]; the transfer coordinates
// c = qv_player_transfer_coordinates packed the same, quaver_c[(rank + 3) / 4].

#ifndef QUAVER_TEXTURE_WIDTH
#define QUAVER_TEXTURE_WIDTH 2048
#endif

uniform highp sampler2D quaver_basis;
uniform vec4 quaver_q[(QUAVER_R + 3) / 4];

ivec2 quaver_texel(int e) {
    return ivec2(e % QUAVER_TEXTURE_WIDTH, e / QUAVER_TEXTURE_WIDTH);
}

vec3 quaver_position(int v, vec3 rest) {
    vec3 p = rest;
    for (int i = 0; i < QUAVER_R; i++) {
        p += quaver_q[i >> 2][i & 3] * texelFetch(quaver_basis, quaver_texel(v * QUAVER_R + i), 0).xyz;
    }
    return p;
}

#ifdef QUAVER_NORMALS
uniform highp sampler2D quaver_normal_basis;

vec3 quaver_normal(int v, vec3 rest_normal) {
    vec3 n = rest_normal;
    for (int i = 0; i < QUAVER_R; i++) {
        n += quaver_q[i >> 2][i & 3] * texelFetch(quaver_normal_basis, quaver_texel(v * QUAVER_R + i), 0).xyz;
    }
    return normalize(n);
}
#endif

#ifdef QUAVER_TRANSFER
uniform highp sampler2D quaver_transfer_basis;
uniform vec4 quaver_c[(QUAVER_TRANSFER_RANK + 3) / 4];

float quaver_ambient_occlusion(int v, float rest_ao) {
    float ao = rest_ao;
    for (int i = 0; i < QUAVER_TRANSFER_RANK; i++) {
        ao += quaver_c[i >> 2][i & 3] * texelFetch(quaver_transfer_basis, quaver_texel(i * QUAVER_VERTEX_COUNT + v), 0).x;
    }
    return clamp(ao, 0.0, 1.0);
}
#endif

#ifdef QUAVER_RING
// Normals and tangents that hold at any rotation, from deformed positions (the GPU twin
// of qv_player_frames). Draw in two passes: first write every vertex's position p_v =
// quaver_position(v, rest) into an RGBA32F texture (one texel per vertex, v at
// quaver_texel(v); EXT_color_buffer_float), then bind it as quaver_positions for the
// pass that shades. Textures from qv_portrait_ring and the portrait's rest data:
//   quaver_positions       RGBA32F, texel v = this frame's p_v
//   quaver_rest_positions  RGBA32F, texel v = p_rest of v
//   quaver_ring_offsets    R32UI,   texel v = qv_ring.offsets[v] (V + 1 texels)
//   quaver_ring_pairs      RG32UI,  texel k = (qv_ring.pairs[2k], qv_ring.pairs[2k + 1])
uniform highp sampler2D quaver_positions;
uniform highp sampler2D quaver_rest_positions;
uniform highp usampler2D quaver_ring_offsets;
uniform highp usampler2D quaver_ring_pairs;

vec3 quaver_deformed(int v) {
    return texelFetch(quaver_positions, quaver_texel(v), 0).xyz;
}

vec3 quaver_rest_position(int v) {
    return texelFetch(quaver_rest_positions, quaver_texel(v), 0).xyz;
}

// The unit normal of vertex v: the area-weighted normal of its ring's deformed triangles.
vec3 quaver_ring_normal(int v) {
    vec3 x = quaver_deformed(v);
    vec3 n = vec3(0.0);
    int end = int(texelFetch(quaver_ring_offsets, quaver_texel(v + 1), 0).x);
    for (int k = int(texelFetch(quaver_ring_offsets, quaver_texel(v), 0).x); k < end; k++) {
        uvec2 pair = texelFetch(quaver_ring_pairs, quaver_texel(k), 0).xy;
        n += cross(quaver_deformed(int(pair.x)) - x, quaver_deformed(int(pair.y)) - x);
    }
    float l = length(n);
    return l > 0.0 ? n / l : vec3(0.0);
}

// v turned by the shortest rotation taking unit a to unit b.
vec3 quaver_shortest_rotation(vec3 a, vec3 b, vec3 v) {
    float c = dot(a, b);
    if (c > -1.0 + 1e-6) {
        vec3 k = cross(a, b);
        return v + cross(k, v) + cross(k, cross(k, v)) / (1.0 + c);
    }
    vec3 u = normalize(abs(a.x) < 0.9 ? cross(a, vec3(1.0, 0.0, 0.0)) : cross(a, vec3(0.0, 1.0, 0.0)));
    return 2.0 * dot(u, v) * u - v;
}

// The rest tangent of vertex v (xyz, w) carried by its ring's deformation: the affine
// map that best takes the ring's rest edges to its deformed ones, applied to the rest
// tangent, made orthogonal to n (quaver_ring_normal); w is kept. A ring whose edges span
// no plane turns the rest tangent by the shortest rotation of its rest normal onto n.
vec4 quaver_ring_tangent(int v, vec3 n, vec4 rest_tangent) {
    vec3 x = quaver_deformed(v);
    vec3 x0 = quaver_rest_position(v);
    int start = int(texelFetch(quaver_ring_offsets, quaver_texel(v), 0).x);
    int end = int(texelFetch(quaver_ring_offsets, quaver_texel(v + 1), 0).x);
    vec3 n0 = vec3(0.0);
    for (int k = start; k < end; k++) {
        uvec2 pair = texelFetch(quaver_ring_pairs, quaver_texel(k), 0).xy;
        n0 += cross(quaver_rest_position(int(pair.x)) - x0, quaver_rest_position(int(pair.y)) - x0);
    }
    vec3 t = rest_tangent.xyz;
    float l0 = length(n0);
    if (l0 > 0.0 && dot(n, n) > 0.0) {
        n0 /= l0;
        vec3 th = t - n0 * dot(t, n0);
        float lh = length(th);
        th = lh > 0.0 ? th / lh : vec3(0.0);
        vec3 bh = cross(n0, th);
        float a = 0.0, b = 0.0, c = 0.0;
        vec3 along_t = vec3(0.0), along_b = vec3(0.0);
        for (int k = start; k < end; k++) {
            uvec2 pair = texelFetch(quaver_ring_pairs, quaver_texel(k), 0).xy;
            for (int j = 0; j < 2; j++) {
                int corner = int(j == 0 ? pair.x : pair.y);
                vec3 e0 = quaver_rest_position(corner) - x0;
                vec3 d = quaver_deformed(corner) - x;
                float alpha = dot(e0, th), beta = dot(e0, bh);
                a += alpha * alpha;
                b += alpha * beta;
                c += beta * beta;
                along_t += d * alpha;
                along_b += d * beta;
            }
        }
        vec3 carried = along_t * c - along_b * b;
        carried -= n * dot(carried, n);
        if (a * c - b * b > 1e-6 * (a + c) * (a + c) && dot(carried, carried) > 0.0) {
            t = carried;
        } else {
            t = quaver_shortest_rotation(n0, n, t);
            t -= n * dot(n, t);
        }
    }
    float lt = length(t);
    return vec4(lt > 0.0 ? t / lt : vec3(0.0), rest_tangent.w);
}
#endif
