# Blender's own glTF importer reads a quaver export; for each frame of weights its
# evaluated mesh (shape keys applied by Blender) is written back out, in glTF's frame,
# with the UV layers and the materials Blender made. Run by cli/tests/export.rs:
#   blender -b --factory-startup --python tests/blender/check_gltf.py -- IN.glb WEIGHTS.json OUT.json
# WEIGHTS.json: [[w_0, ..., w_{r-1}], ...], one list per frame.
import json
import sys

import bpy
import numpy

# Blender 3.4's glTF importer still says numpy.bool, an alias numpy 1.24 removed (Debian
# 12 ships the two together); the alias was bool itself.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

glb, weights_path, out_path = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
objects = [o for o in bpy.context.scene.objects if o.type == "MESH"]
assert len(objects) == 1, f"expected one mesh object, Blender made {len(objects)}"
obj = objects[0]
keys = obj.data.shape_keys.key_blocks
frames = json.load(open(weights_path))
result = {
    "vertices": len(obj.data.vertices),
    "shape_keys": [k.name for k in keys],
    "materials": [m.name for m in obj.data.materials],
    "uv_layers": [],
    "frames": [],
}
for layer in obj.data.uv_layers:
    uv = [None] * len(obj.data.vertices)
    for loop, value in zip(obj.data.loops, layer.data):
        uv[loop.vertex_index] = [value.uv[0], value.uv[1]]
    result["uv_layers"].append(uv)
for weights in frames:
    for key, w in zip(keys[1:], weights):
        key.slider_min = -10.0
        key.slider_max = 10.0
        key.value = w
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    # Blender is +Z up: its (x, y, z) is glTF's (x, -z, y).
    result["frames"].append([c for v in mesh.vertices for c in (v.co.x, v.co.z, -v.co.y)])
    evaluated.to_mesh_clear()
json.dump(result, open(out_path, "w"))
