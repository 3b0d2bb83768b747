// Quaver.cs: C# mirror of include/quaver.h (P/Invoke), for .NET, Mono and Unity.
//
// Portrait and Player own unmanaged, 16-byte aligned memory (IDisposable). Nothing
// allocates managed memory per frame: Excite, Advance, Positions, Normals and Bounds
// return a Status and write into arrays the caller keeps (blittable arrays are pinned
// by the marshaller, not copied). Only Open and the Player constructor throw.
//
// The library is "quaver" (libquaver.so, libquaver.dylib, quaver.dll). Platforms that
// link native code statically (iOS, WebGL, consoles) define QUAVER_STATIC (Unity on iOS
// does so below) to bind against "__Internal".
using System;
using System.Runtime.InteropServices;

namespace Quaver
{
    /// <summary>Result of every fallible call; mirrors qv_status.</summary>
    public enum Status : uint
    {
        Ok = 0,
        NullPointer = 1,
        BadMagic = 2,
        UnsupportedVersion = 3,
        Truncated = 4,
        Checksum = 5,
        Malformed = 6,
        Misaligned = 7,
        BufferTooSmall = 8,
        OutOfRange = 9,
        NotFinite = 10,
        MissingSection = 11,
        UnsupportedFeature = 12,
        NotFound = 13,
        BadPlayer = 14,
        UnsupportedLayout = 15,
        PortraitMismatch = 16,
    }

    /// <summary>Counts and parameters of a portrait (qv_portrait_info).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct PortraitInfo
    {
        public uint VertexCount;
        public uint ReducedDim;
        public uint ExcitationCount;
        public uint ForceCount;
        public uint IrfCount;
        public float SampleDt;
        public float TauC;
        public float Lambda;
        public uint TrajectoryEncoding;
        public uint HasVelocities;
        public uint HasNames;
        public uint HasNormals;
        public uint HasBounds;
        public uint TriangleCount;
        public uint HasNormalBasis;
    }

    /// <summary>Where U and the rest positions lie in the portrait (qv_basis).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct BasisLayout
    {
        public IntPtr Basis;
        public IntPtr Rest;
        public uint ElementType;
        public uint VertexCount;
        public uint ReducedDim;
        public uint BasisVertexStride;
        public uint BasisModeStride;
        public uint RestVertexStride;
        /// <summary>Unnormalised rest normals and their derivatives (IntPtr.Zero without a normal basis).</summary>
        public IntPtr NormalRest;
        public IntPtr NormalBasis;
    }

    /// <summary>Where U and the rest positions lie in the portrait, in any layout, by
    /// strides (qv_basis_layout): element (v, i, a) of U is at byte
    /// (v / Block) * BlockStride + i * ModeStride + a * AxisStride + (v % Block) * LaneStride.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct BasisDescription
    {
        public IntPtr Basis;
        public IntPtr Rest;
        public uint Layout;
        public uint ElementType;
        public uint Block;
        public uint VertexCount;
        public uint ReducedDim;
        public uint BlockStride;
        public uint ModeStride;
        public uint AxisStride;
        public uint LaneStride;
        public uint RestVertexStride;
        public IntPtr NormalRest;
        public IntPtr NormalBasis;
    }

    /// <summary>Where a player is (qv_player_state).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct PlayerState
    {
        public uint Force;
        public uint Irf;
        public float LocalTime;
        public uint AtRest;
    }

    /// <summary>A box containing every vertex (qv_bounds).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Bounds
    {
        public float MinX, MinY, MinZ;
        public float MaxX, MaxY, MaxZ;
    }

    /// <summary>What a hit played (qv_hit): the entry (the first of a mix), the second of a mix or uint.MaxValue, the strength, the mix weight, the reach and the cosine of the match.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct HitResult
    {
        public uint Excitation;
        public uint MixWith;
        public float Strength;
        public float Weight;
        public float Reach;
        public float Cosine;
    }

    /// <summary>One primitive (sub-mesh) of the render asset (qv_primitive): its triangles, the vertices they use, its material (uint.MaxValue: none).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Primitive
    {
        public uint FirstTriangle;
        public uint TriangleCount;
        public uint FirstVertex;
        public uint VertexCount;
        public uint Material;
    }

    /// <summary>A rest attribute of the render asset in the portrait's bytes (qv_attribute).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct AttributeView
    {
        public IntPtr Data;
        public uint Components;
        public uint VertexCount;
    }

    /// <summary>qv_portrait_attribute kinds.</summary>
    public enum AttributeKind : uint { Normal = 0, Tangent = 1, TexCoord = 2, Color = 3 }

    /// <summary>Where the radiance transfer lies in the portrait's bytes (qv_transfer_layout).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct TransferLayout
    {
        public IntPtr Rest;
        public IntPtr Basis;
        /// <summary>1: AO; 4: AO, bent normal x, y, z.</summary>
        public uint Channels;
        public uint Rank;
        public uint VertexCount;
    }

    /// <summary>A failed Open or Player construction.</summary>
    public sealed class QuaverException : Exception
    {
        public readonly Status Status;
        public QuaverException(Status status, string what) : base(what + ": " + Native.Describe(status)) { Status = status; }
    }

    /// <summary>The C functions, one to one.</summary>
    public static class Native
    {
#if QUAVER_STATIC || (UNITY_IOS && !UNITY_EDITOR) || (UNITY_WEBGL && !UNITY_EDITOR)
        public const string Library = "__Internal";
#else
        public const string Library = "quaver";
#endif
        public const int PortraitAlignment = 16;
        public const int PlayerAlignment = 16;

        [DllImport(Library)] public static extern uint qv_version();
        [DllImport(Library)] public static extern IntPtr qv_status_str(uint status);
        [DllImport(Library)] public static extern Status qv_portrait_open(IntPtr data, UIntPtr size, out IntPtr portrait);
        [DllImport(Library)] public static extern Status qv_portrait_get_info(IntPtr portrait, out PortraitInfo info);
        [DllImport(Library)] public static extern Status qv_portrait_rest_positions(IntPtr portrait, [Out] float[] xyz, UIntPtr xyzLen);
        [DllImport(Library)] public static extern Status qv_portrait_basis(IntPtr portrait, out BasisLayout basis);
        [DllImport(Library)] public static extern Status qv_portrait_basis_layout(IntPtr portrait, out BasisDescription basis);
        [DllImport(Library)] public static extern Status qv_players_positions([In] IntPtr[] players, UIntPtr count, uint firstVertex, uint vertexCount, [Out] float[] xyz, UIntPtr xyzLen, UIntPtr stride);
        [DllImport(Library)] public static extern Status qv_portrait_triangles(IntPtr portrait, [Out] uint[] indices, UIntPtr indicesLen);
        [DllImport(Library)] public static extern Status qv_portrait_find_excitation(IntPtr portrait, [MarshalAs(UnmanagedType.LPStr)] string name, out uint index);
        [DllImport(Library)] public static extern Status qv_portrait_excitation_name(IntPtr portrait, uint index, out IntPtr name, out UIntPtr nameLen);
        [DllImport(Library)] public static extern UIntPtr qv_player_memory_size(IntPtr portrait);
        [DllImport(Library)] public static extern Status qv_player_init(IntPtr portrait, IntPtr memory, UIntPtr memorySize, out IntPtr player);
        [DllImport(Library)] public static extern Status qv_player_reset(IntPtr player);
        [DllImport(Library)] public static extern Status qv_player_excite(IntPtr player, uint excitation);
        [DllImport(Library)] public static extern Status qv_player_excite_scaled(IntPtr player, uint excitation, float strength);
        [DllImport(Library)] public static extern Status qv_player_excite_mix(IntPtr player, uint a, uint b, float weight);
        [DllImport(Library)] public static extern Status qv_portrait_strength_range(IntPtr portrait, uint index, out float lowest, out float highest);
        [DllImport(Library)] public static extern Status qv_portrait_up_axis(IntPtr portrait, [Out] float[] up, UIntPtr upLen);
        [DllImport(Library)] public static extern Status qv_portrait_primitive_count(IntPtr portrait, out uint count);
        [DllImport(Library)] public static extern Status qv_portrait_primitive(IntPtr portrait, uint index, out Primitive primitive);
        [DllImport(Library)] public static extern Status qv_portrait_material_name(IntPtr portrait, uint index, out IntPtr name, out UIntPtr nameLen);
        [DllImport(Library)] public static extern Status qv_portrait_attribute(IntPtr portrait, uint kind, uint set, out AttributeView view);
        [DllImport(Library)] public static extern Status qv_player_frames(IntPtr player, [In] float[] positions, UIntPtr positionsLen, uint firstVertex, uint vertexCount, [Out] float[] normals, UIntPtr normalsLen, [Out] float[] tangents, UIntPtr tangentsLen);
        [DllImport(Library)] public static extern Status qv_player_hit(IntPtr player, [In] float[] point, UIntPtr pointLen, [In] float[] impulse, UIntPtr impulseLen, out HitResult hit);
        [DllImport(Library)] public static extern Status qv_player_advance(IntPtr player, float dt);
        [DllImport(Library)] public static extern Status qv_player_reduced_state(IntPtr player, [Out] float[] q, UIntPtr qLen);
        [DllImport(Library)] public static extern Status qv_player_positions(IntPtr player, uint firstVertex, uint vertexCount, [Out] float[] xyz, UIntPtr xyzLen);
        [DllImport(Library)] public static extern Status qv_player_get_state(IntPtr player, out PlayerState state);
        [DllImport(Library)] public static extern Status qv_player_normals(IntPtr player, [In] float[] positions, UIntPtr positionsLen, uint firstVertex, uint vertexCount, [Out] float[] normals, UIntPtr normalsLen);
        [DllImport(Library)] public static extern Status qv_player_bounds(IntPtr player, out Bounds bounds);
        [DllImport(Library)] public static extern Status qv_player_transfer(IntPtr player, uint firstVertex, uint vertexCount, [Out] float[] output, UIntPtr outputLen);
        [DllImport(Library)] public static extern Status qv_player_ambient_occlusion(IntPtr player, uint firstVertex, uint vertexCount, [Out] float[] output, UIntPtr outputLen);
        [DllImport(Library)] public static extern Status qv_player_transfer_coordinates(IntPtr player, [Out] float[] output, UIntPtr outputLen);
        [DllImport(Library)] public static extern Status qv_portrait_transfer(IntPtr portrait, out TransferLayout layout);

        public static string Describe(Status status) { return Marshal.PtrToStringAnsi(qv_status_str((uint)status)); }
    }

    /// <summary>Unmanaged memory aligned to 16 bytes, freed on Dispose.</summary>
    internal sealed class AlignedBlock : IDisposable
    {
        IntPtr raw;
        public readonly IntPtr Pointer;
        public readonly long Size;

        public AlignedBlock(long size, int alignment)
        {
            raw = Marshal.AllocHGlobal(new IntPtr(size + alignment));
            long address = raw.ToInt64();
            Pointer = new IntPtr((address + alignment - 1) / alignment * alignment);
            Size = size;
        }

        public void Dispose()
        {
            if (raw != IntPtr.Zero) { Marshal.FreeHGlobal(raw); raw = IntPtr.Zero; }
        }
    }

    /// <summary>A validated portrait in unmanaged memory of its own.</summary>
    public sealed class Portrait : IDisposable
    {
        AlignedBlock bytes;
        public IntPtr Handle { get; private set; }
        public PortraitInfo Info { get; private set; }

        /// <summary>Copies and validates the bytes of a .qvp file; throws QuaverException.</summary>
        public static Portrait Open(byte[] data)
        {
            var block = new AlignedBlock(data.LongLength, Native.PortraitAlignment);
            Marshal.Copy(data, 0, block.Pointer, data.Length);
            IntPtr handle;
            Status s = Native.qv_portrait_open(block.Pointer, new UIntPtr((ulong)data.LongLength), out handle);
            if (s != Status.Ok) { block.Dispose(); throw new QuaverException(s, "qv_portrait_open"); }
            PortraitInfo info;
            Native.qv_portrait_get_info(handle, out info);
            return new Portrait { bytes = block, Handle = handle, Info = info };
        }

        public uint VertexCount { get { return Info.VertexCount; } }
        public uint ReducedDim { get { return Info.ReducedDim; } }
        public uint ExcitationCount { get { return Info.ExcitationCount; } }

        /// <summary>Index of the excitation called name, or Status.NotFound / MissingSection.</summary>
        public Status FindExcitation(string name, out uint index) { return Native.qv_portrait_find_excitation(Handle, name, out index); }
        /// <summary>The lowest and highest strength excitation `index` was baked with (1 and 1 without a range).</summary>
        public Status StrengthRange(uint index, out float lowest, out float highest) { return Native.qv_portrait_strength_range(Handle, index, out lowest, out highest); }

        /// <summary>The unit vector that is up in the portrait's frame (what the bake's gravity pulled against; +Z before format 1.9).</summary>
        public Status UpAxis(float[] up) { return Native.qv_portrait_up_axis(Handle, up, (UIntPtr)up.Length); }

        /// <summary>The render asset's sub-meshes: 1 without one (every triangle, no material).</summary>
        public uint PrimitiveCount { get { uint n; return Native.qv_portrait_primitive_count(Handle, out n) == Status.Ok ? n : 1u; } }
        public Status GetPrimitive(uint index, out Primitive primitive) { return Native.qv_portrait_primitive(Handle, index, out primitive); }
        /// <summary>Material index's name, or null past the last (or without materials).</summary>
        public string MaterialName(uint index)
        {
            IntPtr name;
            UIntPtr length;
            if (Native.qv_portrait_material_name(Handle, index, out name, out length) != Status.Ok) return null;
            var bytes = new byte[(int)length];
            Marshal.Copy(name, bytes, 0, bytes.Length);
            return System.Text.Encoding.UTF8.GetString(bytes);
        }
        /// <summary>Copies a rest attribute (kind, UV set) into `into` (components × vertices floats); Status.MissingSection when the portrait has none.</summary>
        public Status CopyAttribute(AttributeKind kind, uint set, float[] into)
        {
            AttributeView view;
            Status s = Native.qv_portrait_attribute(Handle, (uint)kind, set, out view);
            if (s != Status.Ok) return s;
            int count = (int)(view.Components * view.VertexCount);
            if (into.Length < count) return Status.BufferTooSmall;
            Marshal.Copy(view.Data, into, 0, count);
            return Status.Ok;
        }

        /// <summary>The radiance transfer's layout; QV_ERROR_MISSING_SECTION when the portrait has none.</summary>
        public Status Transfer(out TransferLayout layout) { return Native.qv_portrait_transfer(Handle, out layout); }

        /// <summary>Name of excitation index (allocates the string: call at load time).</summary>
        public string ExcitationName(uint index)
        {
            IntPtr name;
            UIntPtr length;
            if (Native.qv_portrait_excitation_name(Handle, index, out name, out length) != Status.Ok) return null;
            var bytes = new byte[(int)length.ToUInt64()];
            Marshal.Copy(name, bytes, 0, bytes.Length);
            return System.Text.Encoding.UTF8.GetString(bytes);
        }

        /// <summary>Where U lies, in any layout (qv_portrait_basis_layout).</summary>
        public Status BasisStrides(out BasisDescription layout) { return Native.qv_portrait_basis_layout(Handle, out layout); }

        public Status RestPositions(float[] xyz) { return Native.qv_portrait_rest_positions(Handle, xyz, new UIntPtr((ulong)xyz.LongLength)); }

        /// <summary>The render triangles, 3 indices each, into indices (length ≥ 3 × TriangleCount).</summary>
        public Status Triangles(uint[] indices) { return Native.qv_portrait_triangles(Handle, indices, new UIntPtr((ulong)indices.LongLength)); }

        public Status Basis(out BasisLayout layout) { return Native.qv_portrait_basis(Handle, out layout); }

        /// <summary>Frees the bytes. Dispose the portrait's players first.</summary>
        public void Dispose()
        {
            if (bytes != null) { bytes.Dispose(); bytes = null; Handle = IntPtr.Zero; }
        }
    }

    /// <summary>One playing instance, in unmanaged memory of its own.</summary>
    public sealed class Player : IDisposable
    {
        AlignedBlock memory;
        public IntPtr Handle { get; private set; }
        public readonly uint VertexCount;

        /// <summary>A player at rest; throws QuaverException.</summary>
        public Player(Portrait portrait)
        {
            long size = (long)Native.qv_player_memory_size(portrait.Handle).ToUInt64();
            if (size == 0) throw new QuaverException(Status.NullPointer, "qv_player_memory_size");
            memory = new AlignedBlock(size, Native.PlayerAlignment);
            IntPtr handle;
            Status s = Native.qv_player_init(portrait.Handle, memory.Pointer, new UIntPtr((ulong)size), out handle);
            if (s != Status.Ok) { memory.Dispose(); throw new QuaverException(s, "qv_player_init"); }
            Handle = handle;
            VertexCount = portrait.VertexCount;
        }

        public Status Excite(uint excitation) { return Native.qv_player_excite(Handle, excitation); }
        /// <summary>`strength` times the excitation's designer impulse: plays the response (or blend of two)
        /// baked at the excitation's strengths that matches the state after the impulse best; from rest
        /// the neighbouring strengths blended; clamped to the baked range (Portrait.StrengthRange).</summary>
        public Status ExciteScaled(uint excitation, float strength) { return Native.qv_player_excite_scaled(Handle, excitation, strength); }
        /// <summary>The impulse (1 - weight) x excitation a's + weight x excitation b's (same force): a hit
        /// between two baked directions, blending their responses; weight clamps to [0, 1].</summary>
        public Status ExciteMix(uint a, uint b, float weight) { return Native.qv_player_excite_mix(Handle, a, b, weight); }
        /// <summary>A game's contact: an impulse (N·s) at a point (m), both 3 floats in the portrait's frame, played as the excitation (strength or mix) that reaches the point along that direction; Status.NotFound, and the player unchanged, when none does. The arrays are the caller's, so nothing is allocated.</summary>
        public Status Hit(float[] point, float[] impulse, out HitResult hit) { return Native.qv_player_hit(Handle, point, (UIntPtr)point.Length, impulse, (UIntPtr)impulse.Length, out hit); }
        /// <summary>Normals (3 floats a vertex) and, when tangents is not null, tangents (4) that hold at any rotation, from this frame's positions of every vertex.</summary>
        public Status Frames(float[] positions, float[] normals, float[] tangents)
        {
            return Native.qv_player_frames(Handle, positions, (UIntPtr)positions.Length, 0, VertexCount, normals, (UIntPtr)normals.Length, tangents, (UIntPtr)(tangents == null ? 0 : tangents.Length));
        }
        public Status Advance(float dt) { return Native.qv_player_advance(Handle, dt); }
        public Status Reset() { return Native.qv_player_reset(Handle); }

        /// <summary>Positions of all vertices, xyz each, into xyz (length ≥ 3 × VertexCount).</summary>
        public Status Positions(float[] xyz) { return Positions(0, VertexCount, xyz); }

        public Status Positions(uint first, uint count, float[] xyz)
        {
            return Native.qv_player_positions(Handle, first, count, xyz, new UIntPtr((ulong)xyz.LongLength));
        }

        /// <summary>Positions of players[0 .. count) (all of one portrait) in one pass over the
        /// basis: player k's 3 × vertexCount floats at xyz[k * stride]. `handles` is the
        /// caller's scratch of at least count entries, so nothing is allocated per frame.</summary>
        public static Status PositionsOf(Player[] players, int count, IntPtr[] handles, uint first, uint vertexCount, float[] xyz, int stride)
        {
            for (int k = 0; k < count; k++) handles[k] = players[k].Handle;
            return Native.qv_players_positions(handles, new UIntPtr((ulong)count), first, vertexCount, xyz, new UIntPtr((ulong)xyz.LongLength), new UIntPtr((ulong)stride));
        }

        /// <summary>Unit normals of all vertices; positions = this frame's positions (or null).</summary>
        public Status Normals(float[] positions, float[] normals) { return Normals(positions, 0, VertexCount, normals); }

        public Status Normals(float[] positions, uint first, uint count, float[] normals)
        {
            ulong positionsLen = positions == null ? 0UL : (ulong)positions.LongLength;
            return Native.qv_player_normals(Handle, positions, new UIntPtr(positionsLen), first, count, normals, new UIntPtr((ulong)normals.LongLength));
        }

        public Status GetBounds(out Bounds bounds) { return Native.qv_player_bounds(Handle, out bounds); }

        /// <summary>Radiance transfer of all vertices: AO, then the bent normal when stored (Channels floats each).</summary>
        public Status Transfer(float[] output) { return Native.qv_player_transfer(Handle, 0, VertexCount, output, new UIntPtr((ulong)output.LongLength)); }

        /// <summary>Ambient occlusion of all vertices, one float each in [0, 1].</summary>
        public Status AmbientOcclusion(float[] ao) { return Native.qv_player_ambient_occlusion(Handle, 0, VertexCount, ao, new UIntPtr((ulong)ao.LongLength)); }

        public Status ReducedState(float[] q) { return Native.qv_player_reduced_state(Handle, q, new UIntPtr((ulong)q.LongLength)); }

        public PlayerState State
        {
            get { PlayerState st; Native.qv_player_get_state(Handle, out st); return st; }
        }

        public void Dispose()
        {
            if (memory != null) { memory.Dispose(); memory = null; Handle = IntPtr.Zero; }
        }
    }
}
