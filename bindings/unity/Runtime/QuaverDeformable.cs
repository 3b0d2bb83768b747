// Drives this GameObject's Mesh from a portrait in StreamingAssets: excite it from
// scripts (by palette name or index), and every frame it advances, writes positions,
// normals, bounds and (when baked) ambient occlusion as vertex colours into the mesh.
// Allocation-free per frame after Awake.
//
// Mirrors the tested C# code (bindings/csharp/Quaver.cs, samples/csharp); Unity itself
// is not compiled in quaver's tests.
using System.Collections.Generic;
using System.IO;
using UnityEngine;

namespace Quaver
{
    [RequireComponent(typeof(MeshFilter))]
    public sealed class QuaverDeformable : MonoBehaviour
    {
        [Tooltip("Portrait file under Assets/StreamingAssets, e.g. Quaver/plant.qvp")]
        [SerializeField] string portraitFile = "Quaver/demo.qvp";

        [Tooltip("Seconds of simulated time per second of game time.")]
        [SerializeField] float timeScale = 1f;

        Portrait portrait;
        Player player;
        // The portrait's up axis (what its bake's gravity pulled against).
        readonly float[] up = { 0f, 0f, 1f };
        Mesh mesh;
        float[] positions, normals, occlusion;
        Vector3[] vertices, vertexNormals;
        Color[] vertexColors;
        readonly List<string> palette = new List<string>();

        /// <summary>Excitation names in palette order (empty if the portrait stores none).</summary>
        public IReadOnlyList<string> Palette { get { return palette; } }

        /// <summary>Applies the excitation called name at strength times its designed impulse (1: as
        /// baked; between the baked strengths the responses are blended, outside their range clamped);
        /// false if there is none or the strength is negative or not finite.</summary>
        public bool Excite(string name, float strength = 1f)
        {
            uint index;
            return player != null && portrait.FindExcitation(name, out index) == Status.Ok && player.ExciteScaled(index, strength) == Status.Ok;
        }

        /// <summary>Applies excitation index (0 ≤ index &lt; Palette.Count) at strength (see above).</summary>
        public bool Excite(int index, float strength = 1f) { return player != null && index >= 0 && player.ExciteScaled((uint)index, strength) == Status.Ok; }

        /// <summary>A hit between the excitations called a and b (same force): the impulse
        /// (1 - weight) x a's + weight x b's, e.g. a kick from between two baked directions; weight
        /// clamps to [0, 1]. False if either is missing, they switch to different forces, or weight
        /// is not finite.</summary>
        public bool ExciteBetween(string a, string b, float weight)
        {
            uint ia, ib;
            return player != null && portrait.FindExcitation(a, out ia) == Status.Ok && portrait.FindExcitation(b, out ib) == Status.Ok && player.ExciteMix(ia, ib, weight) == Status.Ok;
        }

        readonly float[] hitPoint = new float[3], hitImpulse = new float[3];

        /// <summary>A contact from the game's physics, world space (a collision's contact point
        /// and impulse, N·s): plays the excitation that lands there along that direction, at the
        /// strength of the impulse along it, or a mix of two (qv_player_hit). False, and nothing
        /// changes, when no excitation reaches the point that way. Allocates nothing.</summary>
        public bool Hit(Vector3 worldPoint, Vector3 worldImpulse)
        {
            if (player == null) return false;
            ToPortrait(transform.InverseTransformPoint(worldPoint), hitPoint);
            ToPortrait(transform.InverseTransformDirection(worldImpulse), hitImpulse);
            HitResult played;
            return player.Hit(hitPoint, hitImpulse, out played) == Status.Ok;
        }

        /// <summary>Back to rest.</summary>
        public void ResetToRest() { if (player != null) player.Reset(); }

        void Awake()
        {
            // On Android and WebGL StreamingAssets is not a folder: load with
            // UnityWebRequest there and pass the bytes to Portrait.Open the same way.
            string path = Path.Combine(Application.streamingAssetsPath, portraitFile);
            try
            {
                portrait = Portrait.Open(File.ReadAllBytes(path));
                player = new Player(portrait);
                portrait.UpAxis(up);
            }
            catch (System.Exception e)
            {
                Debug.LogError("quaver: " + path + ": " + e.Message, this);
                enabled = false;
                return;
            }
            uint n = portrait.VertexCount;
            positions = new float[3 * n];
            vertices = new Vector3[n];
            for (uint i = 0; i < portrait.ExcitationCount; i++)
            {
                string name = portrait.ExcitationName(i);
                palette.Add(name ?? i.ToString());
            }

            mesh = new Mesh { name = Path.GetFileNameWithoutExtension(portraitFile) };
            mesh.indexFormat = n > 65535 ? UnityEngine.Rendering.IndexFormat.UInt32 : UnityEngine.Rendering.IndexFormat.UInt16;
            mesh.MarkDynamic();
            player.Positions(positions);
            CopyVectors(positions, vertices);
            mesh.vertices = vertices;
            if (portrait.Info.TriangleCount > 0)
            {
                var indices = new uint[3 * portrait.Info.TriangleCount];
                portrait.Triangles(indices);
                var triangles = new int[indices.Length];
                for (int i = 0; i < indices.Length; i++) triangles[i] = (int)indices[i];
                mesh.triangles = triangles;
                normals = new float[3 * n];
                vertexNormals = new Vector3[n];
            }
            // Radiance transfer, when baked ([output] transfer): ambient occlusion that
            // moves with the body, into the vertex colours (grey = AO) for the shader.
            TransferLayout transfer;
            if (portrait.Transfer(out transfer) == Status.Ok)
            {
                occlusion = new float[n];
                vertexColors = new Color[n];
            }
            GetComponent<MeshFilter>().sharedMesh = mesh;
        }

        void Update()
        {
            if (player.Advance(Time.deltaTime * timeScale) != Status.Ok) return;
            player.Positions(positions);
            CopyVectors(positions, vertices);
            // Bounds come from the player below (recalculating them would scan every vertex).
            mesh.SetVertices(vertices, 0, vertices.Length, UnityEngine.Rendering.MeshUpdateFlags.DontRecalculateBounds);
            if (normals != null && player.Normals(positions, normals) == Status.Ok)
            {
                CopyVectors(normals, vertexNormals);
                mesh.SetNormals(vertexNormals);
            }
            if (occlusion != null && player.AmbientOcclusion(occlusion) == Status.Ok)
            {
                for (int i = 0; i < occlusion.Length; i++) vertexColors[i] = new Color(occlusion[i], occlusion[i], occlusion[i], 1f);
                mesh.SetColors(vertexColors);
            }
            Bounds box;
            if (player.GetBounds(out box) == Status.Ok)
            {
                var a = Axes(box.MinX, box.MinY, box.MinZ);
                var b = Axes(box.MaxX, box.MaxY, box.MaxZ);
                mesh.bounds = new UnityEngine.Bounds((a + b) * 0.5f, Vector3.Max(a, b) - Vector3.Min(a, b));
            }
            else
            {
                mesh.RecalculateBounds();
            }
        }

        // The portrait's right-handed frame with its own up to Unity's: turned so that up
        // is +Y (as the glTF export turns it), then z mirrored into Unity's left-handed
        // axes (a mirror keeps the triangle order's facing).
        Vector3 Axes(float x, float y, float z)
        {
            Vector3 p;
            if (up[1] > 0.5f) p = new Vector3(x, y, z);
            else if (up[1] < -0.5f) p = new Vector3(x, -y, -z);
            else if (up[2] > 0.5f) p = new Vector3(x, z, -y);
            else if (up[2] < -0.5f) p = new Vector3(x, -z, y);
            else if (up[0] > 0.5f) p = new Vector3(-y, x, z);
            else p = new Vector3(y, -x, z);
            return new Vector3(p.x, p.y, -p.z);
        }

        // Axes undone: Unity's left-handed frame back to the portrait's.
        void ToPortrait(Vector3 u, float[] into)
        {
            float x = u.x, y = u.y, z = -u.z;
            if (up[1] > 0.5f) { into[0] = x; into[1] = y; into[2] = z; }
            else if (up[1] < -0.5f) { into[0] = x; into[1] = -y; into[2] = -z; }
            else if (up[2] > 0.5f) { into[0] = x; into[1] = -z; into[2] = y; }
            else if (up[2] < -0.5f) { into[0] = x; into[1] = z; into[2] = -y; }
            else if (up[0] > 0.5f) { into[0] = y; into[1] = -x; into[2] = z; }
            else { into[0] = -y; into[1] = x; into[2] = z; }
        }

        void CopyVectors(float[] xyz, Vector3[] into)
        {
            for (int i = 0; i < into.Length; i++) into[i] = Axes(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
        }

        void OnDestroy()
        {
            if (player != null) player.Dispose();
            if (portrait != null) portrait.Dispose();
            if (mesh != null) Destroy(mesh);
        }
    }
}
