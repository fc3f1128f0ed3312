"""Constrained design optimisation: which growth, material or intrinsic shape gives the birod I
want? The scene's ``design:`` block (spec.py) names the variables, the objective and the
constraints; the equilibrium NLP with the design variables as unknowns is solved by IPOPT
(nlp.py), from every start of a multistart, and each optimum is verified by a forward solve
(run.py).

    from birod_ocp.design import design
    res = design(scene)                 # DesignResult
    res.success, res.status, res.values, res.objective, res.optima, res.designed_yaml()
    from birod_ocp.design import fit    # the growth behind measured shapes, with uncertainty
    res = fit(scene, "points.csv")      # FitResult: values, se, intervals, correlation, warnings

The block's declaration (spec.py) is imported with the package; the optimiser (run.py, which
builds on the problem layer: scipy, the solvers) when `design`, `DesignResult` or `DesignRun` is
first used, so `birod validate` checks a design: block without loading the solvers (issue 26).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .spec import DesignSpec, parse_design

if TYPE_CHECKING:  # the lazy names' real types for type checkers
    from .fitting import FitResult, fit
    from .run import DesignResult, DesignRun, design

__all__ = ["design", "DesignResult", "DesignRun", "DesignSpec", "parse_design", "fit", "FitResult"]


def __getattr__(name: str) -> Any:  # the optimiser on first use (module doc)
    if name in ("design", "DesignResult", "DesignRun"):
        from . import run

        return getattr(run, name)
    if name in ("fit", "FitResult"):  # fitting to measured data (fitting.py, issue 24)
        from . import fitting

        return getattr(fitting, name)
    raise AttributeError(name)
