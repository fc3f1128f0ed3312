"""What a model plug-in declares (models/registry.py collects one `ModelSpec` per model module).

A model module defines its physics (a `Model` subclass: bvp, guess, summary), its typed effects
(an `Effects` subclass) and `SPEC = ModelSpec(...)`: the schema rules the scene validator applies
(data only, no physics in the schema), the scene checks that `birod validate` and `birod solve`
both run (so they accept exactly the same scenes), the figures it offers and its capabilities
(closed rings, branch enumeration, sweep frames). Nothing here imports the physics.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields

__all__ = ["ModelSpec", "SchemaRules", "Effects", "flag", "Branches", "held_end_kinds"]


@dataclass(frozen=True)
class SchemaRules:
    """What the scene schema needs to know of one model (read by scene/*: no model names there).

    dim, moment_dim     components of a position or force, of a moment (0: the model has none)
    unused              key-path patterns ('*' = one segment) the model rejects as not used
    needed              keys the model needs (a missing parent mapping counts as missing)
    stiffness_needed    (key, only when extensible) each rod must have
    stiffness_keys      the stiffnesses the model reads; others stay None in Scene.data
    section_moments     stiffness key -> second moment of a section ('I1' about d1, 'I2' about d2)
                        giving E*I; 'twist' in stiffness_keys gives G*J
    end_kinds           the string forms of an end and their normalized mappings
    end_angle           an end mapping may give 'angle' (exclusive with 'moment')
    end_frame           an end mapping may hold its frame: 'rotation' (a rotation vector) or
                        'tangent' + 'chord' (two vectors), and 'twist' about the tangent (all
                        exclusive with 'moment'); normalized as end['frame'] (models/spatial_ends.py)
    end_requires_one    an end mapping must give one of 'position', 'force' (no default)
    closed_ring         `boundary: closed` is allowed (App. C)
    attachment_defaults raw values validated as if the scene gave them (model-specific defaults,
                        e.g. the planar polar angles pi/2 and rigid glue, Sec. 3.1.3)
    """

    dim: int
    moment_dim: int
    unused: tuple[str, ...] = ()
    needed: tuple[str, ...] = ()
    stiffness_needed: tuple[tuple[str, bool], ...] = ()
    stiffness_keys: tuple[str, ...] = ("stretch",)
    section_moments: dict = field(default_factory=dict)
    end_kinds: dict = field(default_factory=dict)
    end_angle: bool = False
    end_frame: bool = False
    end_requires_one: bool = False
    closed_ring: bool = False
    attachment_defaults: dict = field(default_factory=dict)


def held_end_kinds(dim: int, moment_dim: int, rotation: str) -> dict:
    """String forms of an end of a bending birod: clamped (= fixed), pinned, free; `rotation` is
    the key that holds the end's orientation ('angle' planar, 'frame' spatial)."""
    zero = lambda n: 0.0 if n == 1 else [0.0] * n
    clamped = {"position": None, rotation: None}
    return {"clamped": clamped, "fixed": dict(clamped),
            "pinned": {"position": None, "moment": zero(moment_dim)},
            "free": {"force": zero(dim), "moment": zero(moment_dim)}}


@dataclass(frozen=True)
class Effects:
    """Base of a model's typed effects: one bool flag per effect, in report order. A field's
    label is its name, or metadata 'on' / 'off' (a label for the False value too, e.g.
    'extensible:minus'); `labels()` is the `effects` list of result.json."""

    def labels(self) -> tuple[str, ...]:
        out = []
        for f in fields(self):
            on = getattr(self, f.name)
            label = f.metadata.get("on", f.name) if on else f.metadata.get("off")
            if label is not None:
                out.append(label)
        return tuple(out)

    def __contains__(self, label: str) -> bool:  # reports and tests: "distributed_force" in effects
        return label in self.labels()


def flag(on: str | None = None, off: str | None = None):
    """A field of an Effects dataclass with its report labels (default: the field name if True)."""
    meta = {k: v for k, v in (("on", on), ("off", off)) if v is not None}
    return field(default=False, metadata=meta)


@dataclass(frozen=True)
class Branches:
    """Capability: enumeration of every unloaded branch (Sec. 7). check(model) raises what the
    enumeration does not cover; enumerate(problem) -> branches; classify(model) -> V's shape;
    potential(model, thetas) -> V(theta)."""

    check: Callable
    enumerate: Callable
    classify: Callable
    potential: Callable


@dataclass(frozen=True)
class Kinetics:
    """Capability: how the configuration states move, for the kinetic energy of the vibration modes
    (stability/inertia.py). rates(x, xd, names, aux) -> (v-, v+, w-, w+), the sub-rods' centreline
    velocities and director-frame angular velocities (3-vectors, CasADi) for the states' rates xd
    (aux: stability.inertia.AUX); positions: the translation states (the rigid modes'
    directions); requires: {state: why} states the rates need; beta_output: the output giving the
    centreline's beta per sample (None: the scene's attachment.centreline is only drawn)."""

    rates: Callable
    positions: tuple[str, ...]
    requires: dict = field(default_factory=dict)
    beta_output: str | None = None


@dataclass(frozen=True)
class ModelSpec:
    """One model plug-in.

    name, paper     the scene's `model:` value and the paper section
    model           the Model class: scene -> BVP, guess(), summary(result), effects
    schema          SchemaRules for the scene validator
    checks          (data, fail) -> None: scene checks on the normalized data, run at the end of
                    validation (so `birod validate` and `birod solve` accept the same scenes);
                    fail(keypath, expected, found, hint=None) raises a located SceneError
    built_checks    (scene, model) -> None: checks that need the built model (e.g. whether the
                    branch enumeration covers it); `birod validate` builds the model to run them
    figures         names of the figures post/plots.py draws for a solve (FIGURES there)
    frame           the figure drawn per accepted sweep step, or None (no shape to draw)
    branches        Branches capability or None
    centrelines     {'birod' | 'minus' | 'plus': output names of that centreline's coordinates}
                    (design targets, shape plots, VTK exports, animations; 3 names: a 3D model;
                    the same names for 'birod' and 'minus': the birod's own line is between them)
    sweep_quantity  the summary key a sweep plots by default (what a researcher plots against
                    the parameter)
    balance         (model, result) -> the global balance checks of its stresses (models/balance.py)
    templates       the `birod new` templates (birod_ocp/templates/<name>-<template>.yaml), the
                    first being the default
    jacobi          whether the Jacobi equation checks the index (stability/jacobi.py): with an
                    inextensible sub-rod the configuration is one tangent angle theta(S) (planar)
    kinetics        Kinetics capability or None (no vibration modes)
    mirror_odd      the states a reflection of the model's space negates (planar: y -> -y), so that
                    a symmetric scene's roots come in mirror pairs (strategy/deflation.py); empty: none
    """

    name: str
    paper: str
    model: type
    schema: SchemaRules
    checks: tuple[Callable, ...] = ()
    built_checks: tuple[Callable, ...] = ()
    figures: tuple[str, ...] = ()
    frame: str | None = None
    branches: Branches | None = None
    centrelines: dict = field(default_factory=dict)
    sweep_quantity: str | None = None
    templates: tuple = ()
    balance: Callable | None = None
    jacobi: bool = False
    kinetics: Kinetics | None = None
    mirror_odd: frozenset = frozenset()

    def check_built(self, scene, model) -> None:
        for check in self.built_checks:
            check(scene, model)
