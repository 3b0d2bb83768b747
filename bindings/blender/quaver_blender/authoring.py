# From a Blender mesh to a quaver scene: the mesh as glTF (Blender's own exporter, +Y up),
# and the scene file (docs/SCENE.md) whose fixed and struck regions are the vertex
# groups' vertices (points regions), excitations the arrows of empties, obstacles the
# objects marked so. Positions go into glTF's frame as Blender's exporter puts them:
# Blender's (x, y, z) is glTF's (x, z, -y).
import math
import os

import bpy
from mathutils import Vector


class AuthoringError(Exception):
    """What is wrong with the scene, naming the object, group or field."""


def to_gltf(v):
    return (v.x, v.z, -v.y)


def group_points(obj, name, what):
    """World positions (glTF frame) of the vertices in vertex group `name` of `obj`."""
    group = obj.vertex_groups.get(name)
    if group is None:
        raise AuthoringError(f"{obj.name}: {what} names the vertex group \"{name}\", which the mesh does not have")
    world = obj.matrix_world
    points = [to_gltf(world @ v.co) for v in obj.data.vertices if any(g.group == group.index and g.weight > 0.0 for g in v.groups)]
    if not points:
        raise AuthoringError(f"{obj.name}: vertex group \"{name}\" ({what}) holds no vertex")
    return points


def arrow_of(excitation, obj):
    """The excitation's Δv (glTF frame) from its empty's +Z axis and length."""
    empty = excitation.arrow
    if empty is None:
        raise AuthoringError(f"{obj.name}: excitation \"{excitation.name}\" has no arrow (an empty)")
    axis = empty.matrix_world.to_3x3() @ Vector((0.0, 0.0, 1.0))
    length = axis.length * empty.empty_display_size
    if not (length > 1e-9):
        raise AuthoringError(f"{obj.name}: the arrow \"{empty.name}\" of excitation \"{excitation.name}\" has zero length")
    return [c * empty.empty_display_size for c in to_gltf(axis)]


def fmt(x):
    return repr(float(x))


def vec(v):
    return "[" + ", ".join(fmt(c) for c in v) + "]"


def points_region(points, radius):
    return "{ shape = \"points\", radius = " + fmt(radius) + ", points = [" + ", ".join(vec(p) for p in points) + "] }"


def obstacles(context, body):
    """TOML of every object marked as an obstacle."""
    out = []
    for obj in context.scene.objects:
        kind = getattr(obj, "quaver_obstacle", "NONE")
        if obj == body or kind == "NONE":
            continue
        world = obj.matrix_world
        if kind == "PLANE":
            normal = (world.to_3x3() @ Vector((0.0, 0.0, 1.0))).normalized()
            out.append(f"[[obstacles]]\nshape = \"plane\"\npoint = {vec(to_gltf(world.translation))}\nnormal = {vec(to_gltf(normal))}\n")
        elif kind == "SPHERE":
            out.append(f"[[obstacles]]\nshape = \"sphere\"\ncenter = {vec(to_gltf(world.translation))}\nradius = {fmt(max(obj.dimensions) / 2.0)}\n")
        elif kind == "BOX":
            corners = [to_gltf(world @ Vector(c)) for c in obj.bound_box]
            lo = [min(c[a] for c in corners) for a in range(3)]
            hi = [max(c[a] for c in corners) for a in range(3)]
            out.append(f"[[obstacles]]\nshape = \"box\"\nmin = {vec(lo)}\nmax = {vec(hi)}\n")
    return out


def scene_text(context, obj, mesh_file):
    """The scene file of `obj`, its mesh at `mesh_file` (relative to the scene)."""
    q = obj.quaver
    if obj.type != "MESH":
        raise AuthoringError(f"{obj.name} is not a mesh")
    # World matrices as the objects' current transforms say (a script may have just set them).
    context.view_layer.update()
    if not q.excitations:
        raise AuthoringError(f"{obj.name}: add at least one excitation")
    lines = [
        "# Written by the quaver Blender add-on from the object \"%s\"; docs/SCENE.md explains every key." % obj.name,
        "[mesh]",
        "kind = \"surface\"",
        f"path = \"{mesh_file}\"",
        f"cell_m = {fmt(q.cell_m)}",
        "",
        "[material]",
        f"youngs_modulus_pa = {fmt(q.youngs_modulus_pa)}",
        f"poisson_ratio = {fmt(q.poisson_ratio)}",
        f"density_kg_m3 = {fmt(q.density_kg_m3)}",
        f"mass_damping_per_s = {fmt(q.mass_damping_per_s)}",
        f"stiffness_damping_s = {fmt(q.stiffness_damping_s)}",
        "",
        "[simulation]",
        f"dt_s = {fmt(q.dt_s)}",
        "",
    ]
    # A struck or held vertex group reaches the lattice vertices within a cell of it.
    reach = q.cell_m * math.sqrt(3.0)
    if q.fixed_group:
        points = group_points(obj, q.fixed_group, "the fixed region")
        lines += ["[[fixed]]", "shape = \"points\"", f"radius = {fmt(reach)}", "points = [" + ", ".join(vec(p) for p in points) + "]", ""]
    lines += obstacles(context, obj)
    names = set()
    for e in q.excitations:
        if not e.name or e.name in names:
            raise AuthoringError(f"{obj.name}: excitation names must be set and distinct (\"{e.name}\")")
        names.add(e.name)
        dv = arrow_of(e, obj)
        if e.vertex_group:
            region = points_region(group_points(obj, e.vertex_group, f"excitation \"{e.name}\""), reach)
        else:
            if not (e.radius > 0.0):
                raise AuthoringError(f"{obj.name}: excitation \"{e.name}\" needs a vertex group or a radius")
            region = "{ shape = \"sphere\", center = " + vec(to_gltf(e.arrow.matrix_world.translation)) + ", radius = " + fmt(e.radius) + " }"
        lines += ["[[excitations]]", f"name = \"{e.name}\"", f"region = {region}", f"delta_velocity_m_s = {vec(dv)}", f"duration_s = {fmt(e.duration_s)}", ""]
    lines += [
        "[sampling]",
        f"walks = {q.walks}",
        f"hits_per_walk = {q.hits_per_walk}",
        f"continuation_s = {fmt(q.continuation_s)}",
        f"max_chain = {q.max_chain}",
        f"tuning_scripts = {q.tuning_scripts}",
        "",
    ]
    return "\n".join(lines)


def bake_folder(obj):
    return bpy.path.abspath(obj.quaver.directory or "//quaver/")


def write(context, obj):
    """Writes OBJ.glb and OBJ.toml into the bake folder; returns the scene's path."""
    folder = bake_folder(obj)
    os.makedirs(folder, exist_ok=True)
    stem = bpy.path.clean_name(obj.name)
    mesh_file = stem + ".glb"
    text = scene_text(context, obj, mesh_file)
    # Only this object, with its modifiers, UVs, normals, tangents and materials.
    selected = list(context.selected_objects)
    active = context.view_layer.objects.active
    for o in selected:
        o.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    try:
        bpy.ops.export_scene.gltf(
            filepath=os.path.join(folder, mesh_file),
            export_format="GLB",
            use_selection=True,
            export_apply=True,
            export_yup=True,
            export_texcoords=True,
            export_normals=True,
            export_tangents=True,
            export_materials="EXPORT",
            export_animations=False,
        )
    finally:
        obj.select_set(False)
        for o in selected:
            o.select_set(True)
        context.view_layer.objects.active = active
    scene_path = os.path.join(folder, stem + ".toml")
    with open(scene_path, "w") as f:
        f.write(text)
    return scene_path


def highlighted(obj):
    """World positions of the vertices the scene holds or strikes, with a colour each:
    the fixed group blue, each excitation's region orange (drawn in the viewport)."""
    out = []
    q = obj.quaver
    world = obj.matrix_world
    groups = [(q.fixed_group, (0.2, 0.5, 1.0, 1.0))] + [(e.vertex_group, (1.0, 0.55, 0.1, 1.0)) for e in q.excitations]
    for name, color in groups:
        group = obj.vertex_groups.get(name) if name else None
        if group is None:
            continue
        for v in obj.data.vertices:
            if any(g.group == group.index and g.weight > 0.0 for g in v.groups):
                out.append((tuple(world @ v.co), color))
    for e in q.excitations:
        if not e.vertex_group and e.arrow is not None:
            center = e.arrow.matrix_world.translation
            for v in obj.data.vertices:
                p = world @ v.co
                if (p - center).length <= e.radius:
                    out.append((tuple(p), (1.0, 0.55, 0.1, 1.0)))
    return out
