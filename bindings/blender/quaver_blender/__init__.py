# quaver for Blender: author a scene on a mesh (vertex groups, arrows, obstacles), bake it
# with the quaver command in the background, and preview the portrait as shape keys
# driven each frame by the real player (through its C library), hits placed as timeline
# markers; render it like any animation.
bl_info = {
    "name": "quaver",
    "author": "The quaver authors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Object > quaver",
    "description": "Bake and preview precomputed interactive deformable dynamics (quaver portraits)",
    "category": "Physics",
}

if "bpy" in locals():
    import importlib

    for module in (settings, authoring, native, preview, baking, panels):  # noqa: F821
        importlib.reload(module)
else:
    from . import settings, authoring, native, preview, baking, panels

import bpy

MODULES = (settings, baking, preview, panels)


def register():
    for module in MODULES:
        module.register()


def unregister():
    for module in reversed(MODULES):
        module.unregister()
