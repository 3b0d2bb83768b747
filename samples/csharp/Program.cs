// quaver sample (C#, console): load a portrait, excite an impulse by name, play two
// seconds and print how far the mesh moves and its bounds, allocation-free per frame.
//
//   mono QuaverSample.exe PORTRAIT.qvp [EXCITATION_NAME [STRENGTH]]
using System;
using System.IO;
using Quaver;

static class Program
{
    static int Main(string[] args)
    {
        if (args.Length < 1) { Console.Error.WriteLine("usage: QuaverSample.exe PORTRAIT.qvp [EXCITATION_NAME]"); return 2; }
        using (var portrait = Portrait.Open(File.ReadAllBytes(args[0])))
        using (var player = new Player(portrait))
        {
            uint excitation = 0;
            if (args.Length > 1 && portrait.FindExcitation(args[1], out excitation) != Status.Ok)
            {
                Console.Error.WriteLine("no excitation called " + args[1]);
                return 1;
            }
            // Buffers live as long as the player: nothing is allocated per frame.
            var rest = new float[3 * portrait.VertexCount];
            var xyz = new float[3 * portrait.VertexCount];
            portrait.RestPositions(rest);
            // A strength (third argument, default 1) scales the designed impulse; between
            // the strengths the excitation was baked with the player blends them.
            float strength = args.Length > 2 ? float.Parse(args[2], System.Globalization.CultureInfo.InvariantCulture) : 1f;
            float lowest, highest;
            portrait.StrengthRange(excitation, out lowest, out highest);
            Console.WriteLine("{0} vertices, r = {1}, {2} excitations; exciting {3} at strength {4} (baked {5}..{6})", portrait.VertexCount, portrait.ReducedDim, portrait.ExcitationCount, excitation, strength, lowest, highest);
            if (player.ExciteScaled(excitation, strength) != Status.Ok) return 1;
            for (int frame = 1; frame <= 120; frame++)
            {
                if (player.Advance(1f / 60f) != Status.Ok) return 1;
                if (frame % 12 != 0) continue;
                player.Positions(xyz);
                double largest = 0;
                for (int i = 0; i < xyz.Length; i += 3)
                {
                    double dx = xyz[i] - rest[i], dy = xyz[i + 1] - rest[i + 1], dz = xyz[i + 2] - rest[i + 2];
                    largest = Math.Max(largest, Math.Sqrt(dx * dx + dy * dy + dz * dz));
                }
                Bounds box;
                string bounds = player.GetBounds(out box) == Status.Ok
                    ? string.Format("[{0:F3} {1:F3} {2:F3}]..[{3:F3} {4:F3} {5:F3}]", box.MinX, box.MinY, box.MinZ, box.MaxX, box.MaxY, box.MaxZ)
                    : "none stored";
                Console.WriteLine("t = {0:F2} s: largest displacement {1:F4} m, bounds {2}, at rest {3}", frame / 60.0, largest, bounds, player.State.AtRest == 1);
            }
        }
        return 0;
    }
}
