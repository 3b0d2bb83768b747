// quaver vertex reconstruction on the GPU: p = p_rest + U q, from any basis layout (see
// quaver.wgsl for the buffer contents and the element formula). Shader model 5.0+.
// tests/embedding.rs compiles it with glslangValidator's HLSL front end (both entry
// points); it mirrors quaver.wgsl and quaver.vert.glsl, which naga validates.

StructuredBuffer<uint> quaver_basis : register(t0);
StructuredBuffer<float> quaver_rest : register(t1);
StructuredBuffer<float> quaver_q : register(t2);
// The normal basis (vs_main_normals only): n = normalize(n_rest + N q).
StructuredBuffer<float> quaver_normal_rest : register(t3);
StructuredBuffer<float> quaver_normal_basis : register(t4);
// The radiance transfer (vs_main_transfer only): AO = clamp(rest + T c, 0, 1).
StructuredBuffer<float> quaver_transfer_rest : register(t5);
StructuredBuffer<float> quaver_transfer_basis : register(t6);
StructuredBuffer<float> quaver_transfer_c : register(t7);

cbuffer QuaverParams : register(b0)
{
    float4x4 view_projection;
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

cbuffer QuaverTransferParams : register(b1)
{
    uint transfer_rank;
    uint transfer_vertex_count;
    uint c_offset;
    uint transfer_pad;
};

float quaver_element(uint v, uint i, uint a)
{
    uint e = (v / block) * block_stride + i * mode_stride + a * axis_stride + (v % block) * lane_stride;
    if (element_f16 != 0)
    {
        uint word = quaver_basis[e >> 1];
        return f16tof32((e & 1) == 1 ? (word >> 16) : (word & 0xFFFF));
    }
    return asfloat(quaver_basis[e]);
}

float3 quaver_position(uint v)
{
    float3 p = float3(quaver_rest[3 * v], quaver_rest[3 * v + 1], quaver_rest[3 * v + 2]);
    for (uint i = 0; i < reduced_dim; i++)
    {
        float qi = quaver_q[q_offset + i];
        p += qi * float3(quaver_element(v, i, 0), quaver_element(v, i, 1), quaver_element(v, i, 2));
    }
    return p;
}

float3 quaver_normal(uint v)
{
    float3 n = float3(quaver_normal_rest[3 * v], quaver_normal_rest[3 * v + 1], quaver_normal_rest[3 * v + 2]);
    uint row = 3 * reduced_dim * v;
    for (uint i = 0; i < reduced_dim; i++)
    {
        float qi = quaver_q[q_offset + i];
        uint at = row + 3 * i;
        n += qi * float3(quaver_normal_basis[at], quaver_normal_basis[at + 1], quaver_normal_basis[at + 2]);
    }
    return normalize(n);
}

struct QuaverVertexOut
{
    float4 clip : SV_Position;
    float3 world : TEXCOORD0;
};

QuaverVertexOut vs_main(uint v : SV_VertexID)
{
    QuaverVertexOut o;
    float3 p = quaver_position(v);
    o.world = p;
    o.clip = mul(view_projection, float4(p, 1.0));
    return o;
}

struct QuaverShadedOut
{
    float4 clip : SV_Position;
    float3 world : TEXCOORD0;
    float3 normal : NORMAL;
};

QuaverShadedOut vs_main_normals(uint v : SV_VertexID)
{
    QuaverShadedOut o;
    float3 p = quaver_position(v);
    o.world = p;
    o.normal = quaver_normal(v);
    o.clip = mul(view_projection, float4(p, 1.0));
    return o;
}

float quaver_ambient_occlusion(uint v)
{
    float ao = quaver_transfer_rest[v];
    for (uint i = 0; i < transfer_rank; i++)
        ao += quaver_transfer_c[c_offset + i] * quaver_transfer_basis[i * transfer_vertex_count + v];
    return saturate(ao);
}

struct QuaverOccludedOut
{
    float4 clip : SV_Position;
    float3 world : TEXCOORD0;
    float occlusion : TEXCOORD1;
};

QuaverOccludedOut vs_main_transfer(uint v : SV_VertexID)
{
    QuaverOccludedOut o;
    float3 p = quaver_position(v);
    o.world = p;
    o.occlusion = quaver_ambient_occlusion(v);
    o.clip = mul(view_projection, float4(p, 1.0));
    return o;
}

// Normals and tangents that hold at any rotation, from deformed positions (see
// quaver.wgsl: cs_positions writes p_v, vs_main_ring shades from each vertex's ring).
RWStructuredBuffer<float> quaver_deformed_out : register(u0);
StructuredBuffer<float> quaver_deformed : register(t8);
StructuredBuffer<uint> quaver_ring_offsets : register(t9);
StructuredBuffer<uint> quaver_ring_pairs : register(t10);
StructuredBuffer<float> quaver_rest_tangents : register(t11);

cbuffer QuaverRingParams : register(b2)
{
    uint ring_vertex_count;
    uint ring_pad0;
    uint ring_pad1;
    uint ring_pad2;
};

[numthreads(64, 1, 1)]
void cs_positions(uint3 id : SV_DispatchThreadID)
{
    uint v = id.x;
    if (v >= ring_vertex_count)
        return;
    float3 p = quaver_position(v);
    quaver_deformed_out[3 * v] = p.x;
    quaver_deformed_out[3 * v + 1] = p.y;
    quaver_deformed_out[3 * v + 2] = p.z;
}

float3 quaver_deformed_at(uint v)
{
    return float3(quaver_deformed[3 * v], quaver_deformed[3 * v + 1], quaver_deformed[3 * v + 2]);
}

float3 quaver_rest_at(uint v)
{
    return float3(quaver_rest[3 * v], quaver_rest[3 * v + 1], quaver_rest[3 * v + 2]);
}

float3 quaver_ring_normal(uint v)
{
    float3 x = quaver_deformed_at(v);
    float3 n = float3(0.0, 0.0, 0.0);
    for (uint k = quaver_ring_offsets[v]; k < quaver_ring_offsets[v + 1]; k++)
        n += cross(quaver_deformed_at(quaver_ring_pairs[2 * k]) - x, quaver_deformed_at(quaver_ring_pairs[2 * k + 1]) - x);
    float l = length(n);
    return l > 0.0 ? n / l : float3(0.0, 0.0, 0.0);
}

float3 quaver_shortest_rotation(float3 a, float3 b, float3 v)
{
    float c = dot(a, b);
    if (c > -1.0 + 1e-6)
    {
        float3 k = cross(a, b);
        return v + cross(k, v) + cross(k, cross(k, v)) / (1.0 + c);
    }
    float3 u = normalize(abs(a.x) < 0.9 ? cross(a, float3(1.0, 0.0, 0.0)) : cross(a, float3(0.0, 1.0, 0.0)));
    return 2.0 * dot(u, v) * u - v;
}

float4 quaver_ring_tangent(uint v, float3 n)
{
    float3 x = quaver_deformed_at(v);
    float3 x0 = quaver_rest_at(v);
    uint start = quaver_ring_offsets[v];
    uint end = quaver_ring_offsets[v + 1];
    float3 n0 = float3(0.0, 0.0, 0.0);
    for (uint k = start; k < end; k++)
        n0 += cross(quaver_rest_at(quaver_ring_pairs[2 * k]) - x0, quaver_rest_at(quaver_ring_pairs[2 * k + 1]) - x0);
    float3 t = float3(quaver_rest_tangents[4 * v], quaver_rest_tangents[4 * v + 1], quaver_rest_tangents[4 * v + 2]);
    float l0 = length(n0);
    if (l0 > 0.0 && dot(n, n) > 0.0)
    {
        n0 /= l0;
        float3 th = t - n0 * dot(t, n0);
        float lh = length(th);
        th = lh > 0.0 ? th / lh : float3(0.0, 0.0, 0.0);
        float3 bh = cross(n0, th);
        float a = 0.0, b = 0.0, c = 0.0;
        float3 along_t = float3(0.0, 0.0, 0.0), along_b = float3(0.0, 0.0, 0.0);
        for (uint j = 2 * start; j < 2 * end; j++)
        {
            uint corner = quaver_ring_pairs[j];
            float3 e0 = quaver_rest_at(corner) - x0;
            float3 d = quaver_deformed_at(corner) - x;
            float alpha = dot(e0, th), beta = dot(e0, bh);
            a += alpha * alpha;
            b += alpha * beta;
            c += beta * beta;
            along_t += d * alpha;
            along_b += d * beta;
        }
        float3 carried = along_t * c - along_b * b;
        carried -= n * dot(carried, n);
        if (a * c - b * b > 1e-6 * (a + c) * (a + c) && dot(carried, carried) > 0.0)
            t = carried;
        else
        {
            t = quaver_shortest_rotation(n0, n, t);
            t -= n * dot(n, t);
        }
    }
    float lt = length(t);
    return float4(lt > 0.0 ? t / lt : float3(0.0, 0.0, 0.0), quaver_rest_tangents[4 * v + 3]);
}

struct QuaverFramedOut
{
    float4 clip : SV_Position;
    float3 world : TEXCOORD0;
    float3 normal : NORMAL;
    float4 tangent : TANGENT;
};

QuaverFramedOut vs_main_ring(uint v : SV_VertexID)
{
    QuaverFramedOut o;
    float3 p = quaver_deformed_at(v);
    o.world = p;
    o.normal = quaver_ring_normal(v);
    o.tangent = quaver_ring_tangent(v, o.normal);
    o.clip = mul(view_projection, float4(p, 1.0));
    return o;
}
