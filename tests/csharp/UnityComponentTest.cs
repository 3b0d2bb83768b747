// The Unity component under mono, against the UnityEngine stand-in: it rebuilds its mesh
// from a portrait asset, plays hits and frames, and allocates no managed memory per frame.
// Usage: mono UnityComponentTest.exe PORTRAIT.qvp
using System;
using System.IO;
using Quaver;

static class UnityComponentTest
{
    static void Check(bool ok, string what)
    {
        if (!ok) { Console.Error.WriteLine("check failed: " + what); Environment.Exit(1); }
    }

    static int Main(string[] args)
    {
        var asset = UnityEngine.ScriptableObject.CreateInstance<QuaverPortraitAsset>();
        asset.SetBytes(File.ReadAllBytes(args[0]));
        var body = new QuaverDeformable();
        body.Portrait = asset;
        Check(body.Palette.Count > 0, "the palette is read");
        Check(body.Excite(0), "excite 0");
        Check(!body.Hit(new UnityEngine.Vector3(1e4f, 1e4f, 1e4f), new UnityEngine.Vector3(1f, 0f, 0f)), "a hit out of reach plays nothing");
        for (int frame = 0; frame < 100; frame++) body.Step(1f / 60f);
        long before = GC.GetAllocatedBytesForCurrentThread();
        for (int frame = 0; frame < 5000; frame++)
        {
            if (frame % 200 == 0) body.Excite(frame / 200 % body.Palette.Count, 1.2f);
            if (frame % 300 == 150) body.Hit(new UnityEngine.Vector3(0f, 0f, 0f), new UnityEngine.Vector3(0f, 0f, 2f));
            body.Step(1f / 60f);
        }
        long allocated = GC.GetAllocatedBytesForCurrentThread() - before;
        Check(allocated == 0, "managed bytes allocated in 5000 frames: " + allocated);
        Console.WriteLine("unity: component plays, 0 managed bytes allocated in 5000 frames");
        return 0;
    }
}
