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
