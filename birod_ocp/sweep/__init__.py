"""Sweeps: quasi-static evolution of a birod by continuation over one parameter (growth time t or
any numeric scene value), with step control, fold and branch-point detection, branch switching,
checkpoints and resume. The driver uses only `Problem`, `SolveResult` and the NLP: no physics.

Branch points are sign changes of det G_V (natural) or of the bordered determinant (arclength).
Two crossings in one step leave that sign unchanged; the even-crossing guard (continuation/guard.py) tracks
the signed smallest singular value sign(det) sigma_min (inverse iteration with the same LU,
continuation/linalg.py) and halves a step that it predicted to cross zero but did not, so such a pair is
resolved into two located branch points. Optional frames (frames.py): one PNG per step. With
`deflation` (deflated.py) every branch is followed, those born at folds or disconnected included.

    from birod_ocp.sweep import sweep, run_sweep
    for step in sweep(scene, over="growth.time", start=0, stop=5, steps=50):
        ...
"""
from .checkpoint import CheckpointMismatch
from .api import run_sweep, sweep
from .deflated import DeflatedSweep
from .driver import Sweep
from .records import Step, SweepResult, flatten
from .spec import SweepSpec

__all__ = ["sweep", "run_sweep", "Sweep", "DeflatedSweep", "Step", "SweepResult", "SweepSpec", "CheckpointMismatch",
           "flatten"]
