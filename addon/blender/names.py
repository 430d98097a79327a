"""Where the scene model lives in Blender's data: the names build.py writes and extract.py reads
back (as glTF-Blender-IO's blender/com holds what its importer and exporter share), so that
neither of the two directions imports the other."""
from __future__ import annotations

from ..core.scene import LIGHT_COMMON, LIGHT_FIELDS

PRESET_NAME_KEY = "sdf_preset_name"     # scene custom property: the preset a scene was built from
ORDER_KEY = "sdf_order"                 # light custom property: its position in the preset

# Light fields that Blender's light data names otherwise (the others have Blender's names)
BPY_LIGHT_PROPS = {"radius": "shadow_soft_size", "cast_shadows": "use_shadow"}


def light_data_fields(ltype: str) -> tuple[str, ...]:
    """The Light fields a light of this type keeps in Blender's light data (the placement is the object's)."""
    return tuple(f for f in LIGHT_COMMON + LIGHT_FIELDS[ltype] if f not in ("location", "rotation_euler"))


def world_background(world):
    """The Background node of a world's node tree, if it has one."""
    tree = getattr(world, "node_tree", None)
    if tree is None:
        return None
    for node in tree.nodes:
        if node.bl_idname == "ShaderNodeBackground":
            return node
    return None
