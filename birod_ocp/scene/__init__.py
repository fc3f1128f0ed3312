"""Scene files: YAML documents describing one growing-birod problem each.

The format is documented key by key in :mod:`birod_ocp.scene.schema`.
"""

from ..errors import SceneError
from .loader import Scene, build_scene, load_scene_text, load_scenes

__all__ = ["Scene", "SceneError", "build_scene", "load_scene_text", "load_scenes"]
