# The add-on's operators: write the scene and mesh, bake them with the quaver command in
# the background (its progress in the status bar; cancelling leaves the checkpoints, so
# baking again resumes), and import the portrait as its preview.
import os
import subprocess
import time

import bpy

from . import authoring, native, preview


def body(context):
    obj = context.active_object
    return obj if obj is not None and obj.type == "MESH" and obj.quaver.enabled else None


def paths(context, obj):
    folder = authoring.bake_folder(obj)
    stem = bpy.path.clean_name(obj.name)
    return os.path.join(folder, stem + ".toml"), os.path.join(folder, stem + ".qvp")


class QUAVER_OT_add_excitation(bpy.types.Operator):
    """Add an excitation, struck along a new arrow at the 3D cursor"""

    bl_idname = "quaver.add_excitation"
    bl_label = "Add excitation"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = body(context)
        if obj is None:
            self.report({"ERROR"}, "select a mesh marked as a quaver body")
            return {"CANCELLED"}
        e = obj.quaver.excitations.add()
        e.name = f"hit{len(obj.quaver.excitations)}"
        arrow = bpy.data.objects.new(f"{obj.name} {e.name}", None)
        arrow.empty_display_type = "SINGLE_ARROW"
        arrow.location = context.scene.cursor.location
        context.collection.objects.link(arrow)
        e.arrow = arrow
        return {"FINISHED"}


class QUAVER_OT_write_scene(bpy.types.Operator):
    """Write the body's mesh (glTF) and its scene file into the bake folder"""

    bl_idname = "quaver.write_scene"
    bl_label = "Write scene"

    def execute(self, context):
        obj = body(context)
        if obj is None:
            self.report({"ERROR"}, "select a mesh marked as a quaver body")
            return {"CANCELLED"}
        try:
            path = authoring.write(context, obj)
        except authoring.AuthoringError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote {path}")
        return {"FINISHED"}


class QUAVER_OT_bake(bpy.types.Operator):
    """Bake the body with the quaver command, then preview the portrait"""

    bl_idname = "quaver.bake"
    bl_label = "Bake"

    blocking: bpy.props.BoolProperty(name="Wait", default=False, description="Bake in the foreground (scripts, background mode)")

    def start(self, context):
        obj = body(context)
        if obj is None:
            raise authoring.AuthoringError("select a mesh marked as a quaver body")
        scene_path = authoring.write(context, obj)
        _, portrait = paths(context, obj)
        command = [preview.executable(), "bake", scene_path, "-o", portrait]
        return obj, scene_path, portrait, command

    def finish(self, context, obj, scene_path, portrait, output):
        obj.quaver.portrait = portrait
        obj.quaver.status = "baked"
        preview.export_and_import(context, obj, portrait, scene_path)
        self.report({"INFO"}, f"baked {portrait}")

    def execute(self, context):
        try:
            obj, scene_path, portrait, command = self.start(context)
        except authoring.AuthoringError as e:
            if context.active_object is not None and context.active_object.type == "MESH":
                context.active_object.quaver.status = "failed: " + str(e)
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not (self.blocking or bpy.app.background):
            return self.begin_modal(context, obj, scene_path, portrait, command)
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            lines = (run.stderr or run.stdout).strip().splitlines()
            obj.quaver.status = "failed: " + (lines[-1] if lines else f"exit {run.returncode}")
            self.report({"ERROR"}, "quaver bake " + obj.quaver.status)
            return {"CANCELLED"}
        try:
            self.finish(context, obj, scene_path, portrait, run.stdout)
        except native.QuaverError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        return {"FINISHED"}

    def begin_modal(self, context, obj, scene_path, portrait, command):
        self.obj, self.scene_path, self.portrait = obj, scene_path, portrait
        self.log = open(os.path.splitext(portrait)[0] + ".bake.log", "w")
        self.process = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT, text=True)
        self.started = time.monotonic()
        self.timer = context.window_manager.event_timer_add(0.5, window=context.window)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self.process.terminate()
            self.done(context, f"bake cancelled; the finished runs are kept in {self.portrait}.bake/ and baking again resumes")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        code = self.process.poll()
        elapsed = time.monotonic() - self.started
        if code is None:
            last = self.last_line()
            context.workspace.status_text_set(f"quaver: baking {self.obj.name}, {elapsed:.0f} s{(': ' + last) if last else ''} (Esc cancels)")
            return {"PASS_THROUGH"}
        if code != 0:
            self.obj.quaver.status = "failed: " + (self.last_line() or f"exit {code}")
            self.done(context, "quaver bake " + self.obj.quaver.status, error=True)
            return {"CANCELLED"}
        self.done(context, None)
        try:
            self.finish(context, self.obj, self.scene_path, self.portrait, "")
        except native.QuaverError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        return {"FINISHED"}

    def last_line(self):
        self.log.flush()
        try:
            with open(self.log.name) as f:
                lines = [l.strip() for l in f.read().replace("\r", "\n").splitlines() if l.strip()]
            return lines[-1][:120] if lines else ""
        except OSError:
            return ""

    def done(self, context, message, error=False):
        context.window_manager.event_timer_remove(self.timer)
        context.workspace.status_text_set(None)
        self.log.close()
        if message:
            self.report({"ERROR"} if error else {"INFO"}, message)


class QUAVER_OT_preview(bpy.types.Operator):
    """Import the baked portrait as a preview driven by the player (hits: timeline markers)"""

    bl_idname = "quaver.preview"
    bl_label = "Preview"

    def execute(self, context):
        obj = body(context)
        if obj is None or not obj.quaver.portrait:
            self.report({"ERROR"}, "bake the body first")
            return {"CANCELLED"}
        scene_path, _ = paths(context, obj)
        try:
            preview.export_and_import(context, obj, bpy.path.abspath(obj.quaver.portrait), scene_path)
        except native.QuaverError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        return {"FINISHED"}


class QUAVER_OT_add_hit(bpy.types.Operator):
    """Hit the preview at the current frame (a timeline marker named after the excitation)"""

    bl_idname = "quaver.add_hit"
    bl_label = "Hit here"

    excitation: bpy.props.StringProperty()
    strength: bpy.props.FloatProperty(default=1.0, min=0.0)

    def execute(self, context):
        name = self.excitation if self.strength == 1.0 else f"{self.excitation} {self.strength:g}"
        context.scene.timeline_markers.new(name, frame=context.scene.frame_current)
        preview.on_frame_change(context.scene)
        return {"FINISHED"}


CLASSES = (QUAVER_OT_add_excitation, QUAVER_OT_write_scene, QUAVER_OT_bake, QUAVER_OT_preview, QUAVER_OT_add_hit)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
