// The inspector of QuaverDeformable: a button per excitation and a preview that plays the
// portrait in edit mode, so an artist sees a hit without entering play mode.
using UnityEditor;
using UnityEngine;

namespace Quaver.Editor
{
    [CustomEditor(typeof(QuaverDeformable))]
    public sealed class QuaverDeformableEditor : UnityEditor.Editor
    {
        double last;
        bool previewing;

        public override void OnInspectorGUI()
        {
            DrawDefaultInspector();
            var body = (QuaverDeformable)target;
            if (body.Palette.Count == 0)
            {
                EditorGUILayout.HelpBox("Set a portrait (import a .qvp file) to play it here.", MessageType.Info);
                return;
            }
            EditorGUILayout.LabelField("Excitations", EditorStyles.boldLabel);
            for (int i = 0; i < body.Palette.Count; i++)
            {
                if (GUILayout.Button(body.Palette[i]))
                {
                    body.Excite(i);
                    StartPreview();
                }
            }
            if (GUILayout.Button("Rest")) body.ResetToRest();
            if (body.MaterialNames.Count > 0)
            {
                EditorGUILayout.LabelField("Materials, in submesh order", string.Join(", ", body.MaterialNames));
            }
        }

        void StartPreview()
        {
            if (previewing || Application.isPlaying) return;
            previewing = true;
            last = EditorApplication.timeSinceStartup;
            EditorApplication.update += Tick;
        }

        void Tick()
        {
            var body = target as QuaverDeformable;
            if (body == null)
            {
                StopPreview();
                return;
            }
            double now = EditorApplication.timeSinceStartup;
            body.Step((float)(now - last));
            last = now;
            SceneView.RepaintAll();
        }

        void StopPreview()
        {
            EditorApplication.update -= Tick;
            previewing = false;
        }

        void OnDisable() { StopPreview(); }
    }
}
