# The add-on's panel (Properties > Object > quaver) and its viewport overlay, which draws
# the held (blue) and struck (orange) vertices before any bake.
import bpy

from . import authoring


class QUAVER_PT_body(bpy.types.Panel):
    bl_label = "quaver"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type in {"MESH", "EMPTY"}

    def draw(self, context):
        obj = context.active_object
        layout = self.layout
        if obj.type != "MESH":
            layout.label(text="An empty's +Z arrow is an excitation's direction and Δv")
            return
        layout.prop(obj, "quaver_obstacle")
        q = obj.quaver
        layout.prop(q, "enabled")
        if not q.enabled:
            return
        layout.prop_search(q, "fixed_group", obj, "vertex_groups")
        box = layout.box()
        box.label(text="Excitations")
        for e in q.excitations:
            row = box.row()
            row.prop(e, "name", text="")
            row.prop(e, "arrow", text="")
            row = box.row()
            row.prop_search(e, "vertex_group", obj, "vertex_groups", text="")
            row.prop(e, "radius")
            row.prop(e, "duration_s")
        box.operator("quaver.add_excitation", icon="ADD")
        col = layout.column(align=True)
        for key in ("youngs_modulus_pa", "poisson_ratio", "density_kg_m3", "mass_damping_per_s", "stiffness_damping_s", "cell_m", "dt_s"):
            col.prop(q, key)
        col = layout.column(align=True)
        for key in ("walks", "hits_per_walk", "continuation_s", "max_chain", "tuning_scripts"):
            col.prop(q, key)
        layout.prop(q, "directory")
        row = layout.row()
        row.operator("quaver.write_scene")
        row.operator("quaver.bake", icon="PHYSICS")
        if q.portrait:
            layout.prop(q, "portrait")
            layout.operator("quaver.preview")
            row = layout.row()
            for e in q.excitations:
                op = row.operator("quaver.add_hit", text=f"Hit {e.name}")
                op.excitation = e.name
        if q.status:
            layout.label(text=q.status)


HANDLE = None


def draw_regions():
    obj = bpy.context.active_object
    if obj is None or obj.type != "MESH" or not obj.quaver.enabled:
        return
    import gpu
    from gpu_extras.batch import batch_for_shader

    points = authoring.highlighted(obj)
    if not points:
        return
    shader = gpu.shader.from_builtin("3D_FLAT_COLOR")
    batch = batch_for_shader(shader, "POINTS", {"pos": [p for p, _ in points], "color": [c for _, c in points]})
    gpu.state.point_size_set(6.0)
    batch.draw(shader)


def register():
    global HANDLE
    bpy.utils.register_class(QUAVER_PT_body)
    if not bpy.app.background:
        HANDLE = bpy.types.SpaceView3D.draw_handler_add(draw_regions, (), "WINDOW", "POST_VIEW")


def unregister():
    global HANDLE
    if HANDLE is not None:
        bpy.types.SpaceView3D.draw_handler_remove(HANDLE, "WINDOW")
        HANDLE = None
    bpy.utils.unregister_class(QUAVER_PT_body)
