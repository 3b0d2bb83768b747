// The few UnityEngine declarations bindings/unity/Runtime/QuaverDeformable.cs uses, with
// Unity's signatures, so tests/embedding.rs can at least compile it with mcs (Unity
// itself is not available here). Bodies do nothing.
using System;

namespace UnityEngine
{
    public class Object
    {
        public string name { get; set; }
        public static void Destroy(Object o) { }
    }
    public class Transform : Component
    {
        public Vector3 InverseTransformPoint(Vector3 p) { return p; }
        public Vector3 InverseTransformDirection(Vector3 d) { return d; }
    }
    public class Component : Object
    {
        public T GetComponent<T>() { return default(T); }
        public Transform transform { get { return null; } }
    }
    public class Behaviour : Component { public bool enabled { get; set; } }
    public class MonoBehaviour : Behaviour { }
    public sealed class MeshFilter : Component { public Mesh sharedMesh { get; set; } }
    public sealed class RequireComponent : Attribute { public RequireComponent(Type t) { } }
    public sealed class SerializeField : Attribute { }
    public sealed class TooltipAttribute : Attribute { public TooltipAttribute(string tooltip) { } }
    public struct Vector3
    {
        public float x, y, z;
        public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
        public static Vector3 operator +(Vector3 a, Vector3 b) { return new Vector3(a.x + b.x, a.y + b.y, a.z + b.z); }
        public static Vector3 operator -(Vector3 a, Vector3 b) { return new Vector3(a.x - b.x, a.y - b.y, a.z - b.z); }
        public static Vector3 operator *(Vector3 a, float d) { return new Vector3(a.x * d, a.y * d, a.z * d); }
        public static Vector3 Max(Vector3 a, Vector3 b) { return new Vector3(Math.Max(a.x, b.x), Math.Max(a.y, b.y), Math.Max(a.z, b.z)); }
        public static Vector3 Min(Vector3 a, Vector3 b) { return new Vector3(Math.Min(a.x, b.x), Math.Min(a.y, b.y), Math.Min(a.z, b.z)); }
    }
    public struct Bounds { public Bounds(Vector3 center, Vector3 size) { } }
    public struct Color
    {
        public float r, g, b, a;
        public Color(float r, float g, float b, float a) { this.r = r; this.g = g; this.b = b; this.a = a; }
    }
    public sealed class Mesh : Object
    {
        public Rendering.IndexFormat indexFormat { get; set; }
        public Vector3[] vertices { get; set; }
        public int[] triangles { get; set; }
        public Bounds bounds { get; set; }
        public void MarkDynamic() { }
        public void SetVertices(Vector3[] inVertices) { }
        public void SetVertices(Vector3[] inVertices, int start, int length, Rendering.MeshUpdateFlags flags) { }
        public void SetNormals(Vector3[] inNormals) { }
        public void SetColors(Color[] inColors) { }
        public void RecalculateBounds() { }
    }
    public static class Application { public static string streamingAssetsPath { get { return ""; } } }
    public static class Time { public static float deltaTime { get { return 0f; } } }
    public static class Debug { public static void LogError(object message, Object context) { } }
}

namespace UnityEngine.Rendering
{
    public enum IndexFormat { UInt16, UInt32 }
    [Flags] public enum MeshUpdateFlags { Default = 0, DontValidateIndices = 1, DontResetBoneBounds = 2, DontNotifyMeshUsers = 4, DontRecalculateBounds = 8 }
}
