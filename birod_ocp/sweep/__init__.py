"""Sweeps: quasi-static evolution of a birod by continuation over one parameter (growth time t or
any numeric scene value), with step control, fold and branch-point detection, branch switching,
checkpoints and resume. The driver uses only `Problem`, `SolveResult` and the NLP: no physics.

    from birod_ocp.sweep import sweep, run_sweep
    for step in sweep(scene, over="growth.time", start=0, stop=5, steps=50):
        ...
"""
from .checkpoint import CheckpointMismatch
from .api import run_sweep, sweep
from .driver import Sweep
from .records import Step, SweepResult, flatten
from .spec import SweepSpec

__all__ = ["sweep", "run_sweep", "Sweep", "Step", "SweepResult", "SweepSpec", "CheckpointMismatch", "flatten"]
