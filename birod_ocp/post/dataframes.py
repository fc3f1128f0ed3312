"""Tables for notebooks: a solution, a sweep and an atlas as pandas DataFrames, a solution as an
xarray Dataset, with their units (post/units.py, as solution.csv's header has them).

    solution_frame(data, units)      one row per sample along the rod, one column per array
    solution_dataset(data, units)    the same arrays as variables on the coordinate s0
    table_frame(rows, columns, units)   a sweep (a row per step and branch) or an atlas (a row per point)

A frame's units are in ``df.attrs["units"]`` ({column: unit}); a dataset's in each variable's
``attrs["units"]``. '-' is dimensionless (counts too), '' a column without a unit (text, flags),
'?' a number whose unit post/units.py does not know. pandas and xarray are the optional extra
``pip install "birod_ocp[notebook]"``, imported when a table is asked for (`optional`).
"""
from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..scene.parameters import is_time
from .units import parameter_unit, quantity_unit, unit_of

__all__ = ["optional", "solution_frame", "solution_dataset", "table_frame", "solution_units", "sweep_units",
           "atlas_units", "describe", "COORDINATE", "EXTRA"]

EXTRA = 'pip install "birod_ocp[notebook]"'
COORDINATE = "s0"  # the dimension of a solution's dataset: S0-, the reference arc length every model samples

# the arrays whose meaning a name alone does not say (docs/guide/result-files.md); the others are
# described by their name and rod (describe)
MEANINGS = {
    "sigma": "normalised coordinate along the rod", "s0": "reference arc length S0- (minus sub-rod)",
    "S": "birod reference arc length", "r": "current position", "x": "centreline x", "y": "centreline y",
    "theta": "angle theta", "omega": "dtheta/ds0", "N3": "birod tension N3", "N1": "birod shear force N1",
    "nx": "internal force nx", "ny": "internal force ny", "m": "internal moment m", "alpha": "stretch alpha",
    "g": "g = dS+/dS- (3.6)", "uhat2": "reference curvature uhat2", "u2": "curvature u2",
    "energy_density": "elastic energy per unit reference length", "l1": "glue moment about c1 per unit s0",
    "Nx": "total internal force Nx", "Ny": "total internal force Ny", "Nz": "total internal force Nz",
    "Ax": "total moment about r- Ax", "Ay": "total moment about r- Ay", "Az": "total moment about r- Az",
    "quat_norm": "quaternion norm",
}
# a sub-rod's arrays (suffix _minus / _plus) whose base name means the same on either rod
SUBROD = {"x": "centreline x", "y": "centreline y", "z": "centreline z", "alpha": "stretch alpha",
          "n3": "tension n3", "m1": "moment m1", "m2": "moment m2", "u1": "Darboux component u1",
          "u2": "curvature u2", "u3": "Darboux component u3", "curvature": "centreline curvature",
          "torsion": "centreline torsion"}
ROD = {"_minus": "minus", "_plus": "plus"}
# a sweep's and an atlas' own columns: counts '-' and text ''; the summary columns get quantity_unit
OWN_UNITS = {"step": "-", "branch": "-", "k": "-", "point": "-", "milestone": "-", "iterations": "-",
             "max_residual": "-", "solution_norm": "-", "solve_s": "s", "status": "", "events": "", "id": "",
             "success": "", "method": "", "start": "", "worker": "", "message": ""}


def optional(name: str) -> Any:
    """The optional package `name` (pandas, xarray), or an ImportError naming the extra."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise ImportError(f"{name} is needed for this table (to_pandas / to_xarray) but is not installed: "
                          f"{EXTRA}  (or pip install {name})") from exc


def describe(key: str) -> tuple[str, str]:
    """(rod, long name) of sample array `key`: rod 'minus' / 'plus' for a sub-rod's array (suffix
    _minus / _plus), 'birod' otherwise; 'n3_minus' -> ('minus', 'tension n3 of the minus sub-rod'),
    'g_minus' -> ('minus', 'g_minus (minus sub-rod)')."""
    for suffix, rod in ROD.items():
        if key.endswith(suffix):
            base = key[: -len(suffix)]
            return rod, f"{SUBROD[base]} of the {rod} sub-rod" if base in SUBROD else f"{key} ({rod} sub-rod)"
    return "birod", MEANINGS.get(key, key)


def solution_units(keys: Iterable[str], units: Mapping[str, str]) -> dict[str, str]:
    """{key: unit} of sample arrays in the scene's `units:` (length, force)."""
    L, F = units.get("length", "m"), units.get("force", "N")
    return {k: unit_of(k, L, F) for k in keys}


def _columns(data: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of shape (m,) of a solution's samples (Problem.samples), as floats."""
    return {k: np.asarray(v, float) for k, v in data.items() if np.ndim(v) == 1}


def solution_frame(data: Mapping[str, Any], units: Mapping[str, str], meta: Mapping[str, Any] | None = None) -> Any:
    """A pandas DataFrame of a solution's samples `data` ({key: array (m,)}): one row per sample,
    one column per array (solution.csv's); attrs: units {column: unit}, and `meta` (scene, model,
    status...)."""
    pd = optional("pandas")
    cols = _columns(data)
    df = pd.DataFrame(cols)
    df.attrs.update(meta or {})
    df.attrs["units"] = solution_units(cols, units)
    return df


def solution_dataset(data: Mapping[str, Any], units: Mapping[str, str],
                     meta: Mapping[str, Any] | None = None) -> Any:
    """An xarray Dataset of a solution's samples `data`: the dimension and coordinate s0 (reference
    arc length, units attrs), sigma (and S where sampled) further coordinates along it, every other
    array a variable with attrs units, long_name and rod ('minus', 'plus' or 'birod');
    attrs: `meta`."""
    xr = optional("xarray")
    cols = _columns(data)
    if COORDINATE not in cols:
        raise ValueError(f"the samples have no {COORDINATE} (arrays: {', '.join(cols)})")
    unit = solution_units(cols, units)

    def attrs(k: str) -> dict:
        rod, name = describe(k)
        return {"units": unit[k], "long_name": name, "rod": rod}

    coords = {k: ((COORDINATE,), cols[k], attrs(k)) for k in (COORDINATE, "sigma", "S") if k in cols}
    variables = {k: ((COORDINATE,), v, attrs(k)) for k, v in cols.items() if k not in coords}
    return xr.Dataset(variables, coords=coords, attrs=dict(meta or {}))


def sweep_units(columns: Iterable[str], over: str, scene: Any = None) -> dict[str, str]:
    """{column: unit} of a sweep's table: `parameter` in the unit of `over`, the summary columns by
    quantity_unit, the table's own columns (OWN_UNITS)."""
    return {c: _table_unit(c, scene, {"parameter": over}) for c in columns}


def atlas_units(columns: Iterable[str], keys: Iterable[str], scene: Any = None) -> dict[str, str]:
    """{column: unit} of an atlas table: each atlas key in its own unit, the rest as a sweep's."""
    return {c: _table_unit(c, scene, {k: k for k in keys}) for c in columns}


def _table_unit(column: str, scene: Any, swept: Mapping[str, str]) -> str:
    if column in swept:
        over = swept[column]
        unit = parameter_unit(over, scene) if scene is not None else ""
        return unit or ("-" if is_time(over) else "?")  # a growth time has no unit (thermal: the temperature)
    if column in OWN_UNITS:
        return OWN_UNITS[column]
    if column == "stability.index":
        return "-"
    u = scene.data["units"] if scene is not None else {}
    return quantity_unit(column, u.get("length", "m"), u.get("force", "N"))


def table_frame(rows: list[dict], columns: list[str], units: Mapping[str, str],
                meta: Mapping[str, Any] | None = None) -> Any:
    """A pandas DataFrame of a tidy table (rows: dicts; columns: their order; a missing cell is
    NaN / None); attrs: units {column: unit} and `meta`."""
    pd = optional("pandas")
    df = pd.DataFrame.from_records(rows, columns=columns)
    df.attrs.update(meta or {})
    df.attrs["units"] = {c: units.get(c, "?") for c in columns}
    return df
