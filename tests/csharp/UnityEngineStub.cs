// The UnityEngine and UnityEditor declarations the Unity package (bindings/unity: runtime,
// editor and the demo sample) uses, with Unity's signatures, so tests/embedding.rs can
// compile the package with mcs and play the component under mono (Unity itself is not
// available here). Bodies do the least that lets the component run: GetComponent hands out
// one component of each type, Mesh keeps nothing.
using System;
using System.Collections.Generic;

namespace UnityEngine
{
    public class Object
    {
        public string name { get; set; }
        public static void Destroy(Object o) { }
        public static void DestroyImmediate(Object o) { }
    }
    public class ScriptableObject : Object
    {
        public static T CreateInstance<T>() where T : ScriptableObject, new() { return new T(); }
    }
    public class Component : Object
    {
        readonly Dictionary<Type, object> components = new Dictionary<Type, object>();
        public T GetComponent<T>()
        {
            object c;
            if (!components.TryGetValue(typeof(T), out c) && !typeof(T).IsAbstract) components[typeof(T)] = c = Activator.CreateInstance(typeof(T));
            return (T)c;
        }
        public Transform transform { get { return GetComponent<Transform>(); } }
    }
    public class Transform : Component
    {
        public Vector3 InverseTransformPoint(Vector3 p) { return p; }
        public Vector3 InverseTransformDirection(Vector3 d) { return d; }
    }
    public class Behaviour : Component { public bool enabled { get; set; } }
    public class MonoBehaviour : Behaviour { }
    public sealed class MeshFilter : Component { public Mesh sharedMesh { get; set; } }
    public class Collider : Component { public bool Raycast(Ray ray, out RaycastHit hit, float maxDistance) { hit = new RaycastHit(); return false; } }
    public sealed class RequireComponent : Attribute { public RequireComponent(Type t) { } }
    public sealed class ExecuteAlways : Attribute { }
    public sealed class SerializeField : Attribute { }
    public sealed class HideInInspector : Attribute { }
    public sealed class TooltipAttribute : Attribute { public TooltipAttribute(string tooltip) { } }
    public struct Vector2
    {
        public float x, y;
        public Vector2(float x, float y) { this.x = x; this.y = y; }
    }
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
    public struct Vector4
    {
        public float x, y, z, w;
        public Vector4(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }
    }
    public struct Bounds { public Bounds(Vector3 center, Vector3 size) { } }
    public struct Color
    {
        public float r, g, b, a;
        public Color(float r, float g, float b, float a) { this.r = r; this.g = g; this.b = b; this.a = a; }
    }
    public struct Ray { public Vector3 direction; }
    public struct RaycastHit { public Vector3 point; }
    public sealed class Camera : Behaviour
    {
        public static Camera main { get { return null; } }
        public Ray ScreenPointToRay(Vector3 position) { return new Ray(); }
    }
    public static class Input
    {
        public static bool GetMouseButtonDown(int button) { return false; }
        public static Vector3 mousePosition { get { return new Vector3(); } }
    }
    public sealed class Mesh : Object
    {
        public Rendering.IndexFormat indexFormat { get; set; }
        public Vector3[] vertices { get; set; }
        public Vector2[] uv { get; set; }
        public int subMeshCount { get; set; }
        public Bounds bounds { get; set; }
        public void MarkDynamic() { }
        public void SetVertices(Vector3[] inVertices) { }
        public void SetVertices(Vector3[] inVertices, int start, int length, Rendering.MeshUpdateFlags flags) { }
        public void SetNormals(Vector3[] inNormals) { }
        public void SetTangents(Vector4[] inTangents) { }
        public void SetColors(Color[] inColors) { }
        public void SetTriangles(int[] triangles, int submesh) { }
        public void RecalculateBounds() { }
    }
    public class GUIStyle { }
    public static class GUILayout { public static bool Button(string text) { return false; } }
    public static class Application
    {
        public static string streamingAssetsPath { get { return ""; } }
        public static bool isPlaying { get { return true; } }
    }
    public static class Time { public static float deltaTime { get { return 0f; } } }
    public static class Debug { public static void LogError(object message, Object context) { } }
}

namespace UnityEngine.Rendering
{
    public enum IndexFormat { UInt16, UInt32 }
    [Flags] public enum MeshUpdateFlags { Default = 0, DontValidateIndices = 1, DontResetBoneBounds = 2, DontNotifyMeshUsers = 4, DontRecalculateBounds = 8 }
}

namespace UnityEditor
{
    public sealed class CustomEditor : Attribute { public CustomEditor(Type inspectedType) { } }
    public class Editor : UnityEngine.ScriptableObject
    {
        public UnityEngine.Object target;
        public virtual void OnInspectorGUI() { }
        public bool DrawDefaultInspector() { return false; }
    }
    public enum MessageType { None, Info, Warning, Error }
    public static class EditorStyles { public static UnityEngine.GUIStyle boldLabel = new UnityEngine.GUIStyle(); }
    public static class EditorGUILayout
    {
        public static void HelpBox(string message, MessageType type) { }
        public static void LabelField(string label, UnityEngine.GUIStyle style) { }
        public static void LabelField(string label, string label2) { }
    }
    public static class EditorApplication
    {
        public delegate void CallbackFunction();
        public static CallbackFunction update;
        public static double timeSinceStartup { get { return 0; } }
    }
    public sealed class SceneView { public static void RepaintAll() { } }
}

namespace UnityEditor.AssetImporters
{
    public sealed class ScriptedImporterAttribute : Attribute { public ScriptedImporterAttribute(int version, string ext) { } }
    public class AssetImportContext
    {
        public string assetPath { get; set; }
        public void AddObjectToAsset(string identifier, UnityEngine.Object obj) { }
        public void SetMainObject(UnityEngine.Object obj) { }
        public void LogImportError(string message) { }
    }
    public abstract class ScriptedImporter : UnityEngine.Object
    {
        public abstract void OnImportAsset(AssetImportContext ctx);
    }
}
