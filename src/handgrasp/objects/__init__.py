"""The objects to grasp (docs/formats.md §"Object"): box, cylinder and sphere primitives with
analytic signed distances, triangle meshes read from STL, OBJ or PLY with a cached
signed-distance grid, their poses in the world frame, the object documents (:mod:`.spec`, their
owner) and the shipped mug. Every shape answers the
same queries in W (signed distance negative inside, closest point, outward normal, capsule
penetration for the hand's segments, a surface mesh, surface samples); it knows nothing of
hands or search.
"""

from .assets import asset_path
from .frame import Pose
from .mesh import MeshObject, read_mesh
from .primitives import Box, Cylinder, Sphere
from .sdf_cache import default_cache_dir
from .sdf_grid import GridSettings
from .shape import Shape
from .spec import OBJECT_FORMAT, load_object, object_file_spec, object_json, read_object_file

__all__ = [
    "OBJECT_FORMAT",
    "Box",
    "Cylinder",
    "GridSettings",
    "MeshObject",
    "Pose",
    "Shape",
    "Sphere",
    "asset_path",
    "default_cache_dir",
    "load_object",
    "object_file_spec",
    "object_json",
    "read_mesh",
    "read_object_file",
]
