"""Nonlinear solvers' status spaces (issue 29): Newton (colloc.newton.NewtonStatus) and IPOPT
(colloc.ipopt_status.IpoptStatus) each return statuses of their own space; result.classify
(through result.termination) is the one map from them to a result's status. Every status of
each space has its entry there, and no other module of the package interprets a raw status
(no module but the spaces' own and result.py holds one as a string literal)."""
import ast
import inspect
from pathlib import Path

import pytest

from birod_ocp import result
from birod_ocp.colloc.ipopt_status import IpoptOutcome, IpoptStatus
from birod_ocp.colloc.newton import NewtonStats, NewtonStatus
from birod_ocp.colloc.solvers import SPACES
from birod_ocp.result import CONVERGED, TERMINATION_MESSAGES, classify, termination
from tolerances import SOLVE_TOL

PACKAGE = Path(result.__file__).parent
CHECKS = {"success", "residual_too_large", "inequality_violated", "not_stationary"}  # classify's own verdicts


@pytest.mark.parametrize("raw", [s for space in SPACES.values() for s in space], ids=str)
def test_every_status_of_each_solver_maps_to_a_result_status(raw):
    assert raw.value in TERMINATION_MESSAGES, f"{raw.value}: no entry in result.TERMINATION_MESSAGES"
    status, message, converged = termination(raw)
    assert (status, message) == TERMINATION_MESSAGES[raw.value] and message
    assert status not in CHECKS  # a solver's status never claims the verdicts of the checks
    # converged -> the checks decide (a clean answer: success); otherwise the solver's status stands
    got = classify(raw, 0.0, SOLVE_TOL)
    assert got == (("success", got[1], True) if converged else (status, message, False))


def test_the_spaces_are_disjoint_and_only_converged_statuses_count_as_convergence():
    assert set(SPACES) == {"newton", "ipopt"}  # SolveResult.method's values
    newton, ipopt = {s.value for s in NewtonStatus}, {s.value for s in IpoptStatus}
    assert not newton & ipopt
    assert CONVERGED <= newton | ipopt  # no convergence claimed for a status no solver returns
    assert {s for s in newton if s in CONVERGED} == {"Newton_Converged"}
    assert termination("not_run")[0] == "solver_error"  # outside every space: a solver error


def test_each_solver_reports_in_its_own_space():
    assert NewtonStats(NewtonStatus.SINGULAR, 3, 1.0, 0.0).success is False
    assert NewtonStats(NewtonStatus.CONVERGED, 3, 0.0, 0.0).success is True
    assert IpoptOutcome.of({"return_status": "Solve_Succeeded", "iter_count": 7}) == IpoptOutcome("Solve_Succeeded", 7)
    assert IpoptOutcome.of({}) == IpoptOutcome("unknown", -1)


def _literals(path: Path) -> list:
    return [(n.value, n.lineno) for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Constant)
            and isinstance(n.value, str)]


def _space_bodies(path: Path) -> set:
    """Line numbers of the status enums' bodies in a solver module (where a space is defined)."""
    lines = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ClassDef) and node.name in {e.__name__ for e in SPACES.values()}:
            lines |= set(range(node.lineno, node.end_lineno + 1))
    return lines


def test_no_module_but_the_status_authority_interprets_a_raw_status():
    raw = {s.value for space in SPACES.values() for s in space}
    owners = {Path(inspect.getsourcefile(e)) for e in SPACES.values()}
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == PACKAGE / "result.py":
            continue
        inside = _space_bodies(path) if path in owners else set()
        found += [f"{path.relative_to(PACKAGE)}:{line}: {v!r}" for v, line in _literals(path)
                  if v in raw and line not in inside]
    assert not found, "raw solver statuses outside their space and result.py:\n" + "\n".join(found)
