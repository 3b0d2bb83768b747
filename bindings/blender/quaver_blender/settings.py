# What the add-on stores on a mesh object (its scene), on empties (excitations) and on
# obstacle objects, with the defaults of the scene file (docs/SCENE.md).
import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty


class QuaverExcitation(bpy.types.PropertyGroup):
    name: StringProperty(name="Name", default="push")
    arrow: PointerProperty(name="Arrow", type=bpy.types.Object, description="An empty (Single Arrow): its +Z is the direction, its length (display size × scale) the velocity change in m/s")
    vertex_group: StringProperty(name="Vertex group", description="The vertices struck; empty: those within Radius of the arrow's origin")
    radius: FloatProperty(name="Radius", default=0.05, min=0.0, unit="LENGTH")
    duration_s: FloatProperty(name="Duration", default=1.0, min=0.01, unit="TIME_ABSOLUTE")


class QuaverBody(bpy.types.PropertyGroup):
    enabled: BoolProperty(name="quaver body", default=False)
    fixed_group: StringProperty(name="Fixed vertex group", description="Vertices that never move")
    excitations: CollectionProperty(type=QuaverExcitation)
    active_excitation: IntProperty(default=0)
    youngs_modulus_pa: FloatProperty(name="Young's modulus (Pa)", default=3.0e4, min=1.0)
    poisson_ratio: FloatProperty(name="Poisson ratio", default=0.4, min=0.0, max=0.499)
    density_kg_m3: FloatProperty(name="Density (kg/m³)", default=1000.0, min=1.0)
    mass_damping_per_s: FloatProperty(name="Mass damping (1/s)", default=1.0, min=0.0)
    stiffness_damping_s: FloatProperty(name="Stiffness damping (s)", default=0.0, min=0.0)
    cell_m: FloatProperty(name="Cell size", default=0.025, min=0.0001, unit="LENGTH", description="Edge of the tet lattice the mesh is embedded in")
    dt_s: FloatProperty(name="Time step (s)", default=1.0 / 60.0, min=0.0001)
    walks: IntProperty(name="Walks", default=8, min=1)
    hits_per_walk: IntProperty(name="Hits per walk", default=6, min=1)
    continuation_s: FloatProperty(name="Continuation (s)", default=0.5, min=0.01)
    max_chain: IntProperty(name="Longest chain", default=12, min=1)
    tuning_scripts: IntProperty(name="Tuning scripts", default=2, min=0)
    directory: StringProperty(name="Bake folder", subtype="DIR_PATH", default="//quaver/", description="Where the scene, the mesh and the portrait are written")
    portrait: StringProperty(name="Portrait", subtype="FILE_PATH", description="The baked portrait (.qvp)")
    status: StringProperty(name="Status", default="")


OBSTACLES = [("NONE", "None", ""), ("PLANE", "Plane", "Its +Z side is free"), ("SPHERE", "Sphere", "Its location and half its largest dimension"), ("BOX", "Box", "Its world bounding box")]


class QuaverPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__
    executable: StringProperty(name="quaver command", subtype="FILE_PATH", default="quaver", description="The quaver executable (release archive: bin/quaver)")
    library: StringProperty(name="quaver library", subtype="FILE_PATH", default="", description="libquaver.so / quaver.dll / libquaver.dylib (release archive: lib/); empty: QUAVER_LIBRARY or next to the command")

    def draw(self, context):
        self.layout.prop(self, "executable")
        self.layout.prop(self, "library")


CLASSES = (QuaverExcitation, QuaverBody, QuaverPreferences)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Object.quaver = PointerProperty(type=QuaverBody)
    bpy.types.Object.quaver_obstacle = EnumProperty(name="quaver obstacle", items=OBSTACLES, default="NONE")


def unregister():
    del bpy.types.Object.quaver_obstacle
    del bpy.types.Object.quaver
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
