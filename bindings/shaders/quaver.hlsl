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
