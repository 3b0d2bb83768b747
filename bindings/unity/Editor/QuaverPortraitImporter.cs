// Imports a .qvp file as a QuaverPortraitAsset: validated by the player first, so a
// damaged or unsupported portrait is refused on import with its status.
using System.IO;
using UnityEditor.AssetImporters;
using UnityEngine;

namespace Quaver.Editor
{
    [ScriptedImporter(1, "qvp")]
    public sealed class QuaverPortraitImporter : ScriptedImporter
    {
        public override void OnImportAsset(AssetImportContext ctx)
        {
            byte[] bytes = File.ReadAllBytes(ctx.assetPath);
            try
            {
                using (var portrait = Quaver.Portrait.Open(bytes)) { }
            }
            catch (QuaverException e)
            {
                ctx.LogImportError("quaver: " + ctx.assetPath + ": " + e.Message);
                return;
            }
            var asset = ScriptableObject.CreateInstance<QuaverPortraitAsset>();
            asset.SetBytes(bytes);
            asset.name = Path.GetFileNameWithoutExtension(ctx.assetPath);
            ctx.AddObjectToAsset("portrait", asset);
            ctx.SetMainObject(asset);
        }
    }
}
