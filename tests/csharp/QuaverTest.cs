// The C# binding against libquaver.so: "script PORTRAIT SCRIPT" prints the bits the
// C test and the Rust player print (compared by tests/embedding.rs); "checks PORTRAIT"
// runs errors, bounds and the no-allocation-per-frame check.
using System;
using System.IO;
using System.Text;
using Quaver;

static class QuaverTest
{
    static void Check(bool condition, string what)
    {
        if (!condition) { Console.Error.WriteLine("CHECK failed: " + what); Environment.Exit(1); }
    }

    static void PrintBits(StringBuilder line, float[] values, int count)
    {
        for (int i = 0; i < count; i++) line.Append(BitConverter.ToUInt32(BitConverter.GetBytes(values[i]), 0).ToString("x8"));
        Console.WriteLine(line.ToString());
        line.Clear();
    }

    static int Script(Portrait portrait, string script)
    {
        using (var player = new Player(portrait))
        {
            var xyz = new float[3 * portrait.VertexCount];
            var corners = new float[6];
            var line = new StringBuilder();
            foreach (var token in script.Split(new[] { ' ' }, StringSplitOptions.RemoveEmptyEntries))
            {
                string arg = token.Substring(1);
                switch (token[0])
                {
                    case 'e': Check(player.Excite(uint.Parse(arg)) == Status.Ok, "excite"); break;
                    case 's':
                        {
                            string[] parts = arg.Split('x');
                            Check(player.ExciteScaled(uint.Parse(parts[0]), float.Parse(parts[1], System.Globalization.CultureInfo.InvariantCulture)) == Status.Ok, "excite scaled");
                            break;
                        }
                    case 'm':
                        {
                            string[] parts = arg.Split('x');
                            string[] pair = parts[0].Split('/');
                            Check(player.ExciteMix(uint.Parse(pair[0]), uint.Parse(pair[1]), float.Parse(parts[1], System.Globalization.CultureInfo.InvariantCulture)) == Status.Ok, "excite mix");
                            break;
                        }
                    case 'a': Check(player.Advance(float.Parse(arg, System.Globalization.CultureInfo.InvariantCulture)) == Status.Ok, "advance"); break;
                    case 'p': Check(player.Positions(xyz) == Status.Ok, "positions"); PrintBits(line, xyz, xyz.Length); break;
                    case 'n': Check(player.Normals(null, xyz) == Status.Ok, "normals"); PrintBits(line, xyz, xyz.Length); break;
                    case 'b':
                        Bounds b;
                        Check(player.GetBounds(out b) == Status.Ok, "bounds");
                        corners[0] = b.MinX; corners[1] = b.MinY; corners[2] = b.MinZ; corners[3] = b.MaxX; corners[4] = b.MaxY; corners[5] = b.MaxZ;
                        PrintBits(line, corners, 6);
                        break;
                    default: Console.Error.WriteLine("bad script token " + token); return 2;
                }
            }
        }
        return 0;
    }

    static int Checks(byte[] bytes)
    {
        var truncated = new byte[bytes.Length - 1];
        Array.Copy(bytes, truncated, truncated.Length);
        try { Portrait.Open(truncated); Check(false, "a truncated portrait opened"); }
        catch (QuaverException e) { Check(e.Status == Status.Truncated, "truncated status " + e.Status); }

        using (var portrait = Portrait.Open(bytes))
        using (var player = new Player(portrait))
        {
            uint push;
            Check(portrait.FindExcitation("push0", out push) == Status.Ok && push == 1, "find push0");
            Check(portrait.ExcitationName(1) == "push0" && portrait.ExcitationName(portrait.ExcitationCount) == null, "excitation names");
            uint none;
            Check(portrait.FindExcitation("nothing", out none) == Status.NotFound, "find nothing");
            Check(portrait.Info.HasNormals == 1 && portrait.Info.HasBounds == 1 && portrait.Info.TriangleCount > 0, "info flags");
            var indices = new uint[3 * portrait.Info.TriangleCount];
            Check(portrait.Triangles(indices) == Status.Ok, "triangles");
            foreach (var i in indices) Check(i < portrait.VertexCount, "triangle index in range");
            BasisLayout layout;
            Check(portrait.Basis(out layout) == Status.Ok && layout.ReducedDim == portrait.ReducedDim && layout.BasisModeStride == 12, "basis layout");
            Check(portrait.Info.HasNormalBasis == 1 && layout.NormalRest != IntPtr.Zero && layout.NormalBasis != IntPtr.Zero, "normal basis pointers");
            BasisDescription strides;
            Check(portrait.BasisStrides(out strides) == Status.Ok && strides.Block == 1 && strides.ModeStride == 12 && strides.Basis == layout.Basis, "basis strides");
            var xyz = new float[3 * portrait.VertexCount];
            var normals = new float[3 * portrait.VertexCount];
            var shortBuffer = new float[2];
            Check(player.Positions(shortBuffer) == Status.BufferTooSmall, "short buffer");
            Check(player.Advance(-1f) == Status.OutOfRange, "negative dt");
            Check(player.Advance(float.NaN) == Status.NotFinite, "NaN dt");
            Check(player.Excite(portrait.ExcitationCount) == Status.OutOfRange, "bad excitation");
            Check(player.ExciteScaled(0, float.NaN) == Status.NotFinite, "NaN strength");
            Check(player.ExciteScaled(0, -1f) == Status.OutOfRange, "negative strength");
            float lowest, highest;
            Check(portrait.StrengthRange(0, out lowest, out highest) == Status.Ok && lowest == 0.5f && highest == 2f, "strength range");

            // Warm up (JIT, marshalling stubs), then count managed allocation over many frames.
            Bounds box;
            TransferLayout transfer;
            Check(portrait.Transfer(out transfer) == Status.Ok && transfer.Channels == 4 && transfer.VertexCount == portrait.VertexCount, "transfer layout");
            float[] shade = new float[transfer.Channels * portrait.VertexCount], ao = new float[portrait.VertexCount];
            for (int frame = 0; frame < 10; frame++)
            {
                player.Excite(0); player.Advance(0.01f); player.Positions(xyz); player.Normals(xyz, normals); player.GetBounds(out box);
                player.Transfer(shade); player.AmbientOcclusion(ao);
            }
            long before = GC.GetAllocatedBytesForCurrentThread();
            for (int frame = 0; frame < 5000; frame++)
            {
                if (frame % 40 == 0) Check(player.Excite((uint)(frame / 40) % portrait.ExcitationCount) == Status.Ok, "excite");
                if (frame % 40 == 20) Check(player.ExciteScaled(0, 0.3f + 0.1f * (frame % 17)) == Status.Ok, "excite scaled");
                Check(player.Advance(1f / 60f) == Status.Ok, "advance");
                Check(player.Positions(xyz) == Status.Ok, "positions");
                Check(player.Normals(xyz, normals) == Status.Ok, "normals");
                Check(player.GetBounds(out box) == Status.Ok, "bounds");
                Check(player.Transfer(shade) == Status.Ok && player.AmbientOcclusion(ao) == Status.Ok, "transfer");
                for (int i = 0; i < ao.Length; i++)
                {
                    if (ao[i] != shade[4 * i] || !(ao[i] >= 0f && ao[i] <= 1f)) Check(false, "AO alone differs from the AO channel at frame " + frame);
                }
                for (int i = 0; i < xyz.Length; i += 3)
                {
                    if (!(box.MinX <= xyz[i] && xyz[i] <= box.MaxX && box.MinY <= xyz[i + 1] && xyz[i + 1] <= box.MaxY && box.MinZ <= xyz[i + 2] && xyz[i + 2] <= box.MaxZ))
                        Check(false, "vertex outside bounds at frame " + frame);
                }
            }
            long allocated = GC.GetAllocatedBytesForCurrentThread() - before;
            Check(allocated == 0, "managed bytes allocated in 5000 frames: " + allocated);
            // Instances: a batch gives each player's own positions, without allocating.
            using (var other = new Player(portrait))
            {
                other.Excite(1); other.Advance(0.02f);
                var both = new[] { player, other };
                var handles = new IntPtr[2];
                int stride = xyz.Length + 5;
                var batch = new float[stride + xyz.Length];
                var alone = new float[xyz.Length];
                Check(Player.PositionsOf(both, 2, handles, 0, portrait.VertexCount, batch, stride) == Status.Ok, "batched positions");
                for (int k = 0; k < 2; k++)
                {
                    Check(both[k].Positions(alone) == Status.Ok, "positions alone");
                    for (int i = 0; i < alone.Length; i++) Check(batch[k * stride + i] == alone[i], "batched positions equal single ones");
                }
                BatchFrames(both, handles, portrait.VertexCount, batch, stride, 10);
                long batchBefore = GC.GetAllocatedBytesForCurrentThread();
                BatchFrames(both, handles, portrait.VertexCount, batch, stride, 1000);
                long batchAllocated = GC.GetAllocatedBytesForCurrentThread() - batchBefore;
                Check(batchAllocated == 0, "managed bytes allocated in 1000 batched calls: " + batchAllocated);
            }

            Console.WriteLine("csharp: all checks passed, 0 managed bytes allocated in 5000 frames");
        }
        return 0;
    }

    static void BatchFrames(Player[] players, IntPtr[] handles, uint vertices, float[] xyz, int stride, int frames)
    {
        for (int frame = 0; frame < frames; frame++) Player.PositionsOf(players, players.Length, handles, 0, vertices, xyz, stride);
    }

    static int Main(string[] args)
    {
        if (args.Length == 3 && args[0] == "script")
        {
            using (var portrait = Portrait.Open(File.ReadAllBytes(args[1]))) return Script(portrait, args[2]);
        }
        if (args.Length == 2 && args[0] == "checks") return Checks(File.ReadAllBytes(args[1]));
        Console.Error.WriteLine("usage: QuaverTest.exe script PORTRAIT SCRIPT | checks PORTRAIT");
        return 2;
    }
}
