"""Continuation steppers behind one interface (issue 29): the registry, and a toy stepper added as
one module plus one registry entry drives a real sweep to the same equilibria as natural steps."""
import ast
from pathlib import Path

import numpy as np
import pytest

from birod_ocp import load_scenes
from birod_ocp.continuation import registry
from birod_ocp.continuation.stepper import Stepper
from birod_ocp.errors import SceneError
from birod_ocp.sweep import run_sweep
from toys import fixed_stepper, plug_in

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "birod_ocp"


def buckling(*overrides):
    return load_scenes(ROOT / "configs" / "sweep-buckling.yaml",
                       overrides=["sweep.switch_branches=false", *overrides])[0]


def test_every_stepper_module_is_registered_and_implements_the_interface():
    """A module of continuation/ that defines STEPPER is in PLUGINS, and every registered stepper
    satisfies the Stepper protocol with its name as key (no stepper outside the registry)."""
    defining = set()
    for path in (PACKAGE / "continuation").glob("*.py"):
        tree = ast.parse(path.read_text())
        if any(isinstance(n, ast.Assign) and any(getattr(t, "id", None) == "STEPPER" for t in n.targets)
               for n in tree.body):
            defining.add(path.stem)
    assert defining == {m.__name__.rsplit(".", 1)[1] for m in registry.PLUGINS}
    for name, st in registry.REGISTRY.items():
        assert isinstance(st, Stepper) and st.name == name
    assert registry.names() == ("natural", "arclength")
    with pytest.raises(KeyError, match="not available"):
        registry.stepper("euler")


def test_a_toy_stepper_is_one_module_and_one_registry_line(monkeypatch):
    """The toy (tests/toys/fixed_stepper.py) registered like a PLUGINS entry: `sweep.method: fixed`
    is accepted and its sweep lands on the same milestones at the same equilibria as the natural
    sweep (same NLP, same tolerance 1e-9 on scaled residuals: the end angles agree to 1e-7, far
    below the solution's O(1) and above Newton's converged-point spread of ~1e-10)."""
    plug_in(monkeypatch, registry, fixed_stepper)
    sc = buckling()
    toy = run_sweep(sc, stop=1.0, steps=4, method="fixed", max_step=0.25)
    ref = run_sweep(sc, stop=1.0, steps=4, method="natural", max_step=0.25)
    assert toy.status == "success" and ref.status == "success"
    mt = {round(s.parameter, 12): s.summary for s in toy.steps if s.milestone}
    mr = {round(s.parameter, 12): s.summary for s in ref.steps if s.milestone}
    assert set(mt) == set(mr) == {0.25, 0.5, 0.75, 1.0}  # the targets (the start is step 0)
    for lam in mt:
        a, b = mt[lam]["end_angle"], mr[lam]["end_angle"]
        assert np.isclose(a, b, rtol=0, atol=1e-7), (lam, a, b)


def test_an_unregistered_method_is_refused_with_the_registry_names():
    with pytest.raises(SceneError, match="natural | arclength"):
        run_sweep(buckling(), stop=1.0, steps=2, method="fixed")
