"""birod_ocp: growing birods (Lessinnes, Moulton, Goriely: Morphoelastic rods Part II) as CasADi
direct-collocation NLPs solved by IPOPT.

Layers: scene (validated YAML) -> model (line / planar / spatial physics) -> transcription
(collocation scheme) -> solve (IPOPT, honest result) -> post (files, figures).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .version import package_version

if TYPE_CHECKING:  # the lazy names' real types for type checkers (mypy, IDEs)
    from .errors import SceneError
    from .problem import Problem, solve_scene
    from .scene import load_scene_text, load_scenes

__version__: str = package_version()  # pyproject's version, via the package metadata (version.py)


def __getattr__(name: str) -> Any:  # lazy public API, keeps `import birod_ocp` light
    if name in ("load_scenes", "load_scene_text"):
        from . import scene

        return getattr(scene, name)
    if name in ("Problem", "solve_scene"):
        from . import problem

        return getattr(problem, name)
    if name == "SceneError":
        from .errors import SceneError

        return SceneError
    if name == "fit":  # fitting growth to measured shapes (design/fitting.py), on first use
        from .design import fit

        return fit
    raise AttributeError(name)


__all__ = ["load_scenes", "load_scene_text", "Problem", "solve_scene", "SceneError", "fit"]
