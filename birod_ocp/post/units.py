"""Units of every sample array and summary quantity, in the scene's `units:` (length, force).

Dimensions: '-' dimensionless, L length, F force, M = F L (moment, energy), 1/L (curvature),
rad, rad/L. Energy densities and the glue moment l1 are per unit reference length (F L / L = F).
"""
from __future__ import annotations

from ..scene.parameters import is_time

__all__ = ["SAMPLE_DIMENSIONS", "SUMMARY_DIMENSIONS", "unit_of", "quantity_unit", "format_unit"]

SAMPLE_DIMENSIONS = {
    "-": ("sigma", "alpha", "alpha_minus", "alpha_plus", "g", "g_minus", "g_plus", "dS_ds0", "beta",
          "ahat_minus", "ahat_plus", "e1_x", "e1_y", "e1_z", "quat_norm", "part", "sample", "stretch"),
    "L": ("s0", "S", "r", "x", "y", "x_minus", "y_minus", "z_minus", "x_plus", "y_plus", "z_plus",
          "dS_dsigma"),
    "F": ("N3", "N1", "nx", "ny", "n3_minus", "n3_plus", "Nx", "Ny", "Nz", "tension", "energy_density", "l1"),
    "M": ("m", "m2_minus", "m2_plus", "m1_minus", "m1_plus", "Ax", "Ay", "Az"),
    "1/L": ("u2", "u2_minus", "u2_plus", "uhat2", "U", "q1", "q2", "q3", "u1_minus", "u3_minus", "u1_plus",
            "u3_plus", "curvature_minus", "torsion_minus"),
    "rad": ("theta",),
    "rad/L": ("omega",),
}
# summary keys by their first dotted component (sweep quantities such as 'theta.max')
SUMMARY_DIMENSIONS = {
    "-": ("g", "g_minus", "g_plus", "beta", "max_quat_norm_error", "birod_stiffness_dN3_dalpha_per_F",
          "solution_norm", "stability"),
    "L": ("reference_length_L", "end_position", "end_position_minus", "position_start", "position_end",
          "current_length"),
    "F": ("N3_start", "N3_end", "start_force", "birod_stiffness_dN3_dalpha"),
    "M": ("start_moment", "elastic_energy", "total_energy", "energy_components", "glue_energy", "load_potential"),
    "1/L": ("reference_curvature_uhat2", "max_abs_u2"),
    "rad": ("theta", "end_angle"),
}
_SAMPLE = {k: d for d, keys in SAMPLE_DIMENSIONS.items() for k in keys}
_SUMMARY = {k: d for d, keys in SUMMARY_DIMENSIONS.items() for k in keys}


def format_unit(dim: str | None, length: str = "m", force: str = "N") -> str:
    return {"-": "-", "L": length, "F": force, "M": f"{force} {length}", "1/L": f"1/{length}",
            "rad": "rad", "rad/L": f"rad/{length}"}.get(dim, "?")


def unit_of(key: str, length: str = "m", force: str = "N") -> str:
    """The unit of sample array `key` ('?' if unknown)."""
    return format_unit(_SAMPLE.get(key), length, force)


def quantity_unit(key: str, length: str = "m", force: str = "N") -> str:
    """The unit of a summary quantity ('theta.max', 'end_position.1', 'helix_minus.radius', ...)."""
    parts = key.split(".")
    if parts[0] == "helix_minus" and len(parts) > 1:
        return format_unit({"curvature": "1/L", "torsion": "1/L", "radius": "L", "pitch": "L"}.get(parts[1]),
                           length, force)
    if parts[0] == "youngs_modulus_effective":
        return f"{force}/{length}^2"
    return format_unit(_SUMMARY.get(parts[0]), length, force)


def default_sweep_quantity(scene) -> str | None:
    """The default sweep quantity of the scene's model (ModelSpec.sweep_quantity)."""
    from ..models import registry

    return registry.spec(scene.model).sweep_quantity


def parameter_unit(over: str, scene) -> str:
    """Unit of a swept scene value or NLP parameter ('' if it has none we know)."""
    u = scene.data["units"]
    L, F = u["length"], u["force"]
    last = over.split(".")[-1].split("[")[0]
    if is_time(over):
        thermal = any((scene.data["growth"].get(k) or {}).get("form") == "thermal" for k in ("minus", "plus"))
        return u["temperature"] if thermal else ""  # thermal growth: t is the temperature change
    if "force" in over and "loads" in over:
        return f"{F}/{L}"
    if "moment" in over and "loads" in over:
        return F
    return {"force": F, "moment": f"{F} {L}", "length": L, "distance": L, "position": L, "angle": "rad",
            "stretch": "-", "bend": f"{F} {L}^2", "bend2": f"{F} {L}^2", "twist": f"{F} {L}^2",
            "youngs_modulus": f"{F}/{L}^2"}.get(last, "")


def axis_label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name
