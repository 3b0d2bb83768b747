# The add-on under `blender -b`, driven by cli/tests/blender_addon.rs:
#   blender -b --factory-startup --python test_addon.py -- ADDON.zip WORK QUAVER LIBRARY OUT.json [RENDER.png]
# Installs the add-on from its zip, authors a scene on a cylinder it makes (a vertex group
# clamps the base, two arrows strike it), bakes it, places hits on the timeline, and
# writes the preview's evaluated positions at every frame (glTF's frame), the markers,
# and the messages of three bad inputs. With RENDER.png, renders a frame of the hit
# (Cycles) for the README.
import json
import math
import sys

import addon_utils
import bmesh
import bpy
import numpy

# Blender 3.4's glTF importer still says numpy.bool (see check_gltf.py).
if not hasattr(numpy, "bool"):
    numpy.bool = bool

args = sys.argv[sys.argv.index("--") + 1:]
addon_zip, work, quaver, library, out_path = args[:5]
render_path = args[5] if len(args) > 5 else None

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_install(filepath=addon_zip, overwrite=True)
addon_utils.enable("quaver_blender", default_set=True)
prefs = bpy.context.preferences.addons["quaver_blender"].preferences
prefs.executable, prefs.library = quaver, library
from quaver_blender import authoring  # noqa: E402 (installed just above)

scene = bpy.context.scene
scene.render.fps = 30
scene.frame_start, scene.frame_end = 1, 60


def cylinder(name):
    bpy.ops.mesh.primitive_cylinder_add(vertices=16, radius=0.05, depth=0.2, location=(0.0, 0.0, 0.1))
    obj = bpy.context.active_object
    obj.name = name
    mesh = bmesh.new()
    mesh.from_mesh(obj.data)
    sides = [e for e in mesh.edges if abs(e.verts[0].co.z - e.verts[1].co.z) > 0.1]
    bmesh.ops.subdivide_edges(mesh, edges=sides, cuts=5, use_grid_fill=True)
    bmesh.ops.triangulate(mesh, faces=mesh.faces)
    mesh.to_mesh(obj.data)
    mesh.free()
    for face in obj.data.polygons:
        face.use_smooth = True
    material = bpy.data.materials.new("jelly")
    material.use_nodes = True
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.85, 0.3, 0.25, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.35
    bsdf.inputs["Subsurface"].default_value = 0.2
    obj.data.materials.append(material)
    group = obj.vertex_groups.new(name="base")
    group.add([v.index for v in obj.data.vertices if v.co.z < -0.099], 1.0, "REPLACE")
    return obj


def arrow(name, location, rotation, size):
    empty = bpy.data.objects.new(name, None)
    empty.empty_display_type = "SINGLE_ARROW"
    empty.location, empty.rotation_euler, empty.empty_display_size = location, rotation, size
    scene.collection.objects.link(empty)
    return empty


def author(obj):
    q = obj.quaver
    q.enabled, q.fixed_group = True, "base"
    q.youngs_modulus_pa, q.poisson_ratio, q.density_kg_m3, q.mass_damping_per_s = 3.0e4, 0.4, 1000.0, 1.0
    q.cell_m, q.dt_s = 0.025, 0.02
    q.walks, q.hits_per_walk, q.continuation_s, q.max_chain, q.tuning_scripts = 2, 2, 0.4, 4, 0
    q.directory = work
    for name, location, rotation, size in [("push", (0.0, 0.0, 0.19), (0.0, math.pi / 2, 0.0), 0.8), ("shove", (0.0, 0.0, 0.1), (-math.pi / 2, 0.0, 0.0), 0.5)]:
        e = q.excitations.add()
        e.name, e.arrow, e.radius, e.duration_s = name, arrow(f"{obj.name} {name}", location, rotation, size), 0.2 if name == "shove" else 0.06, 0.8
    return obj


body = author(cylinder("jelly"))
bpy.context.view_layer.objects.active = body
result = bpy.ops.quaver.bake(blocking=True)
assert result == {"FINISHED"}, f"bake: {result} ({body.quaver.status})"
preview = bpy.data.objects["jelly (quaver)"]
for frame, name in [(1, "push"), (12, "shove"), (20, "push"), (34, "push+shove 0.4")]:
    scene.timeline_markers.new(name, frame=frame)
frames = []
for f in range(scene.frame_start, scene.frame_end + 1):
    scene.frame_set(f)
    evaluated = preview.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = evaluated.to_mesh()
    frames.append([c for v in mesh.vertices for c in (v.co.x, v.co.z, -v.co.y)])
    evaluated.to_mesh_clear()

# Bad inputs: each gives a message naming what is wrong.
errors = {}
bad = author(cylinder("no group"))
bad.quaver.fixed_group = "clamp"
try:
    authoring.scene_text(bpy.context, bad, "x.glb")
except authoring.AuthoringError as e:
    errors["missing group"] = str(e)
zero = author(cylinder("zero arrow"))
zero.quaver.excitations[0].arrow.scale = (0.0, 0.0, 0.0)
try:
    authoring.scene_text(bpy.context, zero, "x.glb")
except authoring.AuthoringError as e:
    errors["zero arrow"] = str(e)
refused = author(cylinder("refused"))
refused.quaver.cell_m = 0.0005
bpy.context.view_layer.objects.active = refused
try:
    # In background mode an operator that reports an error raises it.
    errors["refused bake"] = (str(bpy.ops.quaver.bake(blocking=True)), refused.quaver.status)
except RuntimeError as e:
    errors["refused bake"] = ("CANCELLED", str(e), refused.quaver.status)

if render_path:
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 48
    scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
    scene.render.resolution_x, scene.render.resolution_y = 640, 480
    for o in list(bpy.data.objects):
        if o.type == "MESH" and o not in (preview,):
            o.hide_render = True
    bpy.ops.object.camera_add(location=(0.45, -0.5, 0.28), rotation=(math.radians(78), 0.0, math.radians(42)))
    scene.camera = bpy.context.active_object
    bpy.ops.object.light_add(type="SUN", rotation=(math.radians(40), 0.0, math.radians(30)))
    bpy.context.active_object.data.energy = 4.0
    bpy.ops.mesh.primitive_plane_add(size=2.0, location=(0.0, 0.0, 0.0))
    floor = bpy.data.materials.new("floor")
    floor.use_nodes = True
    floor.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.55, 0.6, 0.66, 1.0)
    bpy.context.active_object.data.materials.append(floor)
    world = bpy.data.worlds.new("quaver") if scene.world is None else scene.world
    scene.world = world
    world.color = (0.35, 0.38, 0.42)
    scene.frame_set(7)
    scene.render.filepath = render_path
    bpy.ops.render.render(write_still=True)

json.dump({"fps": scene.render.fps, "frame_start": scene.frame_start, "markers": [[m.frame, m.name] for m in scene.timeline_markers], "portrait": bpy.path.abspath(body.quaver.portrait), "frames": frames, "errors": errors}, open(out_path, "w"))
