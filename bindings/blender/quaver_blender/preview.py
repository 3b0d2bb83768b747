# The portrait in Blender: `quaver export` writes it as a glTF whose shape keys are its
# basis, Blender's importer makes the preview object, and on every frame change the real
# player (native.py) replays the timeline's hits (markers named "push", "push 1.5" for a
# strength, "push+flick 0.3" for a mix) from the first frame and sets each shape key to
# q_i × scale_i, and the baked ambient occlusion into a colour attribute. Renders (EEVEE,
# Cycles) see the same frames, so a hit renders like any animation.
import os
import subprocess

import bpy
from bpy.app.handlers import persistent

from . import native

# Per preview object: its playback (player, hits, the q of each frame played so far).
PLAYBACKS = {}


def preferences():
    addon = bpy.context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def executable():
    prefs = preferences()
    return os.environ.get("QUAVER_EXECUTABLE") or (prefs.executable if prefs else "") or "quaver"


def library():
    prefs = preferences()
    return native.Library(native.find_library(bpy.path.abspath(prefs.library) if prefs and prefs.library else ""))


def parse_marker(name):
    """(excitation, strength, mix_with, weight) of a marker's name, or None."""
    parts = name.split()
    if not parts:
        return None
    head, number = parts[0], float(parts[1]) if len(parts) > 1 else None
    if "+" in head:
        a, b = head.split("+", 1)
        return (a, None, b, number if number is not None else 0.5)
    return (head, number, None, 0.0)


class Playback:
    def __init__(self, portrait_path):
        self.library = library()
        self.portrait = native.Portrait.load(self.library, portrait_path)
        self.player = native.Player(self.portrait)
        self.names = self.portrait.names()
        self.scales = self.portrait.weight_scales()
        self.signature = None
        self.frames = []
        self.occlusion = []

    def hits(self, scene):
        """Markers that name an excitation: {frame: [hit, ...]}, and a signature of them."""
        out = {}
        for m in sorted(scene.timeline_markers, key=lambda m: (m.frame, m.name)):
            hit = parse_marker(m.name)
            if hit and hit[0] in self.names:
                out.setdefault(m.frame, []).append(hit)
        return out, tuple((f, tuple(h)) for f, hs in sorted(out.items()) for h in hs)

    def q_at(self, scene, frame):
        hits, signature = self.hits(scene)
        fps = scene.render.fps / scene.render.fps_base
        if (signature, fps) != self.signature:
            self.player.reset()
            self.frames, self.occlusion, self.signature = [], [], (signature, fps)
        k = max(0, frame - scene.frame_start)
        while len(self.frames) <= k:
            if self.frames:
                self.player.advance(1.0 / fps)
            for excitation, strength, mix_with, weight in hits.get(scene.frame_start + len(self.frames), []):
                self.player.hit(self.names, excitation, strength, mix_with, weight)
            self.player.advance(0.0)
            self.frames.append(self.player.q())
            ao = self.player.ambient_occlusion()
            self.occlusion.append(list(ao) if ao is not None else None)
        return self.frames[k], self.occlusion[k]


def apply(obj, scene):
    playback = PLAYBACKS.get(obj.name)
    if playback is None:
        playback = PLAYBACKS[obj.name] = Playback(bpy.path.abspath(obj["quaver_portrait"]))
    q, ao = playback.q_at(scene, scene.frame_current)
    keys = obj.data.shape_keys.key_blocks if obj.data.shape_keys else []
    for i, (x, s) in enumerate(zip(q, playback.scales)):
        key = keys.get(f"q{i}") if keys else None
        if key is not None:
            key.value = x * s
    if ao is not None:
        layer = obj.data.color_attributes.get("quaver AO") or obj.data.color_attributes.new("quaver AO", "FLOAT_COLOR", "POINT")
        for v, value in enumerate(ao):
            layer.data[v].color = (value, value, value, 1.0)


@persistent
def on_frame_change(scene, depsgraph=None):
    for obj in scene.objects:
        if obj.type == "MESH" and "quaver_portrait" in obj:
            try:
                apply(obj, scene)
            except native.QuaverError as e:
                print(f"quaver: {obj.name}: {e}")


def export_and_import(context, source, portrait_path, scene_path):
    """Writes the portrait as a glTF beside it and imports it as the preview of `source`
    (replacing an earlier preview); returns the preview object."""
    glb = os.path.splitext(portrait_path)[0] + ".preview.glb"
    run = subprocess.run([executable(), "export", portrait_path, "--gltf", glb, "--scene", scene_path], capture_output=True, text=True)
    if run.returncode != 0:
        raise native.QuaverError((run.stderr or run.stdout).strip())
    name = f"{source.name} (quaver)"
    old = bpy.data.objects.get(name)
    if old is not None:
        PLAYBACKS.pop(old.name, None)
        bpy.data.objects.remove(old, do_unlink=True)
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=glb)
    made = [o for o in bpy.data.objects if o not in before and o.type == "MESH"]
    if len(made) != 1:
        raise native.QuaverError(f"{glb}: expected one mesh from the import, got {len(made)}")
    preview = made[0]
    preview.name = name
    preview["quaver_portrait"] = bpy.path.relpath(portrait_path) if bpy.data.filepath else portrait_path
    preview["quaver_source"] = source.name
    for key in preview.data.shape_keys.key_blocks[1:]:
        key.slider_min, key.slider_max = -10.0, 10.0
    source.hide_set(True)
    source.hide_render = True
    apply(preview, context.scene)
    return preview


def register():
    if on_frame_change not in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.append(on_frame_change)


def unregister():
    if on_frame_change in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.remove(on_frame_change)
    PLAYBACKS.clear()
