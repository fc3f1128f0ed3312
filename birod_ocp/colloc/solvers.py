"""The nonlinear solvers' status spaces, by the method name a result carries (SolveResult.method).

Each solver returns statuses of its own space (a StrEnum in its module); birod_ocp.result maps
them, in TERMINATION_MESSAGES (and CONVERGED), to a result's status, message and success --
the one place that interprets them. To add a solver, write its module with its status StrEnum,
add one line to SPACES below and one TERMINATION_MESSAGES entry per status;
tests/test_solver_status.py checks every status of every space has its entry and that no other
module holds a raw status.
"""
from __future__ import annotations

from enum import StrEnum

from .ipopt_status import IpoptStatus
from .newton import NewtonStatus

__all__ = ["SPACES"]

SPACES: dict[str, type[StrEnum]] = {"newton": NewtonStatus, "ipopt": IpoptStatus}  # one line per solver
