// A quaver portrait (.qvp) as an asset: imported by Editor/QuaverPortraitImporter.cs,
// serialised with the project and built into players on every platform (Android and
// WebGL included, where StreamingAssets is not a folder).
using UnityEngine;

namespace Quaver
{
    public sealed class QuaverPortraitAsset : ScriptableObject
    {
        [SerializeField, HideInInspector] byte[] bytes;

        /// <summary>The portrait's bytes as imported (validated by the importer).</summary>
        public byte[] Bytes { get { return bytes; } }

        /// <summary>For importers and tools: the portrait's bytes.</summary>
        public void SetBytes(byte[] portrait) { bytes = portrait; }
    }
}
