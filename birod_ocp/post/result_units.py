"""The units of result.json's dimensional numbers: one "units" map beside the values, from a
number's key path in the record (dotted: "summary.elastic_energy", "stability.lowest_eigenvalues")
to its unit in the scene's `units:` (post/units.py's dimensions). The values keep their places
and types, so a reader of an older result.json (no "units") reads the same numbers.

    "units": {"summary.elastic_energy": "N m", "summary.end_position": "m",
              "summary.stiffness_matrix": [["N", "N m"], ["N m", "N m^2"]], "timing": "s", ...}

A key path names a number, a list of numbers or a mapping of numbers (then every entry has that
unit: "summary.g" for g.min, g.max, g.mean; "timing" for every timing); a matrix of mixed units
maps to a matrix of units. "-" is dimensionless. A number with no entry is a count, a ratio of
like quantities (residuals, error estimates) or a flag. Stability eigenvalues are dimensionless:
the second variation of the energy divided by the model's energy scale, per unit squared L2 norm
of the scaled configuration (stability/index.py).
"""
from __future__ import annotations

from .units import format_unit, parameter_unit, quantity_unit

__all__ = ["result_units", "UNITS_KEY"]
UNITS_KEY = "units"

# d(N3, M2)/d(alpha, u2) (models/planar.py stiffness_matrix; App. E): F, F L / F L, F L^2; an
# inextensible birod's 1 x 1 matrix is dM2/du2 alone
STIFFNESS = (("F", "M"), ("M", "F L^2"))


def _unit(dim: str, L: str, F: str) -> str:
    return f"{F} {L}^2" if dim == "F L^2" else format_unit(dim, L, F)


def _stiffness(matrix, L: str, F: str):
    if len(matrix) == 1:
        return [[_unit("F L^2", L, F)]]
    return [[_unit(d, L, F) for d in row] for row in STIFFNESS]


def _summary_units(summary: dict, L: str, F: str, prefix: str = "summary") -> dict:
    out = {}
    for key, value in summary.items():
        path = f"{prefix}.{key}"
        if key == "stiffness_matrix" and isinstance(value, list) and value:
            out[path] = _stiffness(value, L, F)
        elif key == "stability" and isinstance(value, dict):
            out[f"{path}.lowest_eigenvalue"] = "-"
        elif key == "helix_minus" and isinstance(value, dict):
            for k in value:
                u = quantity_unit(f"helix_minus.{k}", L, F)
                if u != "?":
                    out[f"{path}.{k}"] = u
        else:
            u = quantity_unit(key, L, F)
            if u != "?":
                out[path] = u
    return out


def result_units(record: dict, scene) -> dict:
    """The "units" map of a result.json `record` (SolveResult.to_dict) of `scene` (module doc)."""
    L, F = scene.data["units"]["length"], scene.data["units"]["force"]
    units = {"timing": "s"}
    units.update(_summary_units(record.get("summary") or {}, L, F))
    if record.get("energy"):
        units["energy"] = format_unit("M", L, F)
    st = record.get("stability")
    if st:
        units.update({"stability.lowest_eigenvalues": "-", "stability.marginal_tolerance": "-",
                      "stability.time_s": "s"})
        if (st.get("descended") or {}).get("from_energy") is not None:
            units["stability.descended.from_energy"] = units["stability.descended.to_energy"] = format_unit("M", L, F)
    for name in record.get("parameters") or {}:
        u = parameter_unit(name, scene)
        if u:
            units[f"parameters.{name}"] = u
    if (record.get("homotopy") or {}).get("time_s") is not None:
        units["homotopy.time_s"] = "s"
    return units
