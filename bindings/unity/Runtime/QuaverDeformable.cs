// Plays a quaver portrait on this GameObject: the artist's mesh rebuilt from the
// portrait (a submesh per primitive, so the MeshRenderer's materials go on in the order of
// MaterialNames; UVs, vertex colours), then every frame advanced, with positions, normals
// and tangents that hold at large rotations and bounds written into the mesh, allocating
// nothing. Scripts excite it by palette name or index, between two excitations, or with a
// collision's contact point and impulse (Hit). [ExecuteAlways]: the inspector previews it.
using System.Collections.Generic;
using UnityEngine;

namespace Quaver
{
    [ExecuteAlways]
    [RequireComponent(typeof(MeshFilter))]
    public sealed class QuaverDeformable : MonoBehaviour
    {
        [Tooltip("The portrait: a .qvp file imported into the project.")]
        [SerializeField] QuaverPortraitAsset portrait;

        [Tooltip("Seconds of simulated time per second of game time.")]
        [SerializeField] float timeScale = 1f;

        Portrait view;
        Player player;
        Mesh mesh;
        float[] positions, normals, tangents, occlusion, restColors;
        Vector3[] vertices, vertexNormals;
        Vector4[] vertexTangents;
        Color[] vertexColors;
        bool ring;
        // The portrait's up axis (what its bake's gravity pulled against).
        readonly float[] up = { 0f, 0f, 1f };
        readonly List<string> palette = new List<string>();
        readonly List<string> materialNames = new List<string>();
        readonly float[] hitPoint = new float[3], hitImpulse = new float[3];

        /// <summary>Excitation names in palette order (indices as names when the portrait stores none).</summary>
        public IReadOnlyList<string> Palette { get { return palette; } }

        /// <summary>The asset's material names, in the order of the submeshes' materials.</summary>
        public IReadOnlyList<string> MaterialNames { get { return materialNames; } }

        /// <summary>The portrait played; setting it rebuilds the mesh.</summary>
        public QuaverPortraitAsset Portrait
        {
            get { return portrait; }
            set { portrait = value; Rebuild(); }
        }

        /// <summary>Applies the excitation called name at strength times its designed impulse (1: as
        /// baked; between the baked strengths the responses are blended, outside their range clamped);
        /// false if there is none or the strength is negative or not finite.</summary>
        public bool Excite(string name, float strength = 1f)
        {
            uint index;
            return player != null && view.FindExcitation(name, out index) == Status.Ok && player.ExciteScaled(index, strength) == Status.Ok;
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
            return player != null && view.FindExcitation(a, out ia) == Status.Ok && view.FindExcitation(b, out ib) == Status.Ok && player.ExciteMix(ia, ib, weight) == Status.Ok;
        }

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
        public void ResetToRest()
        {
            if (player == null) return;
            player.Reset();
            Apply();
        }

        /// <summary>Advances by dt seconds and writes the frame into the mesh (Update calls it
        /// in play mode, the inspector's preview in edit mode).</summary>
        public void Step(float dt)
        {
            if (player != null && player.Advance(dt) == Status.Ok) Apply();
        }

        void OnEnable() { Rebuild(); }

        void OnDisable() { Release(); }

        void Update()
        {
            if (Application.isPlaying) Step(Time.deltaTime * timeScale);
        }

        /// <summary>Rebuilds the mesh from the portrait.</summary>
        public void Rebuild()
        {
            Release();
            if (portrait == null || portrait.Bytes == null || portrait.Bytes.Length == 0) return;
            try
            {
                view = Quaver.Portrait.Open(portrait.Bytes);
                player = new Player(view);
            }
            catch (System.Exception e)
            {
                Debug.LogError("quaver: " + portrait.name + ": " + e.Message, this);
                Release();
                return;
            }
            view.UpAxis(up);
            for (uint i = 0; i < view.ExcitationCount; i++) palette.Add(view.ExcitationName(i) ?? i.ToString());
            for (uint m = 0; view.MaterialName(m) != null; m++) materialNames.Add(view.MaterialName(m));
            uint n = view.VertexCount;
            positions = new float[3 * n];
            normals = new float[3 * n];
            vertices = new Vector3[n];
            vertexNormals = new Vector3[n];
            mesh = new Mesh { name = portrait.name };
            mesh.indexFormat = n > 65535 ? UnityEngine.Rendering.IndexFormat.UInt32 : UnityEngine.Rendering.IndexFormat.UInt16;
            mesh.MarkDynamic();
            player.Positions(positions);
            CopyVectors(positions, vertices);
            mesh.vertices = vertices;
            // UVs: glTF's convention (origin at the image's top left) to Unity's (bottom left).
            var uv = new float[2 * n];
            if (view.CopyAttribute(AttributeKind.TexCoord, 0, uv) == Status.Ok)
            {
                var uvs = new Vector2[n];
                for (int i = 0; i < n; i++) uvs[i] = new Vector2(uv[2 * i], 1f - uv[2 * i + 1]);
                mesh.uv = uvs;
            }
            var colors = new float[4 * n];
            if (view.CopyAttribute(AttributeKind.Color, 0, colors) == Status.Ok) restColors = colors;
            TransferLayout transfer;
            if (view.Transfer(out transfer) == Status.Ok) occlusion = new float[n];
            if (restColors != null || occlusion != null)
            {
                vertexColors = new Color[n];
                for (int i = 0; i < n; i++) vertexColors[i] = restColors != null ? new Color(restColors[4 * i], restColors[4 * i + 1], restColors[4 * i + 2], restColors[4 * i + 3]) : new Color(1f, 1f, 1f, 1f);
            }
            // One submesh per primitive, indices as the portrait stores them: the mirror into
            // Unity's left-handed axes turns counter-clockwise into Unity's clockwise fronts.
            var indices = new uint[3 * view.Info.TriangleCount];
            view.Triangles(indices);
            mesh.subMeshCount = (int)view.PrimitiveCount;
            for (uint k = 0; k < view.PrimitiveCount; k++)
            {
                Primitive primitive;
                if (view.GetPrimitive(k, out primitive) != Status.Ok) break;
                var triangles = new int[3 * primitive.TriangleCount];
                for (int i = 0; i < triangles.Length; i++) triangles[i] = (int)indices[3 * primitive.FirstTriangle + i];
                mesh.SetTriangles(triangles, (int)k);
            }
            var restTangents = new float[4 * n];
            if (view.CopyAttribute(AttributeKind.Tangent, 0, restTangents) == Status.Ok)
            {
                tangents = new float[4 * n];
                vertexTangents = new Vector4[n];
            }
            // Ring frames when the portrait stores its rings, else its triangle normals.
            ring = player.Frames(positions, normals, tangents) == Status.Ok;
            GetComponent<MeshFilter>().sharedMesh = mesh;
            Apply();
        }

        void Apply()
        {
            player.Positions(positions);
            CopyVectors(positions, vertices);
            // Bounds come from the player below (recalculating them would scan every vertex).
            mesh.SetVertices(vertices, 0, vertices.Length, UnityEngine.Rendering.MeshUpdateFlags.DontRecalculateBounds);
            if (ring && player.Frames(positions, normals, tangents) == Status.Ok)
            {
                CopyVectors(normals, vertexNormals);
                mesh.SetNormals(vertexNormals);
                if (tangents != null)
                {
                    for (int i = 0; i < vertexTangents.Length; i++)
                    {
                        Vector3 t = Axes(tangents[4 * i], tangents[4 * i + 1], tangents[4 * i + 2]);
                        // The mirror into Unity's axes flips the bitangent's handedness.
                        vertexTangents[i] = new Vector4(t.x, t.y, t.z, -tangents[4 * i + 3]);
                    }
                    mesh.SetTangents(vertexTangents);
                }
            }
            else if (player.Normals(positions, normals) == Status.Ok)
            {
                CopyVectors(normals, vertexNormals);
                mesh.SetNormals(vertexNormals);
            }
            if (occlusion != null && player.AmbientOcclusion(occlusion) == Status.Ok)
            {
                for (int i = 0; i < occlusion.Length; i++) vertexColors[i] = new Color(occlusion[i], occlusion[i], occlusion[i], 1f);
            }
            if (vertexColors != null) mesh.SetColors(vertexColors);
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

        void Release()
        {
            if (player != null) player.Dispose();
            if (view != null) view.Dispose();
            if (mesh != null)
            {
                if (Application.isPlaying) Destroy(mesh);
                else DestroyImmediate(mesh);
            }
            player = null;
            view = null;
            mesh = null;
            restColors = occlusion = tangents = null;
            vertexColors = null;
            vertexTangents = null;
            palette.Clear();
            materialNames.Clear();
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
    }
}
