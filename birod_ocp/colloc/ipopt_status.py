"""IPOPT's status space: every return_status IPOPT can end with, as CasADi reports it in
`solver.stats()["return_status"]` (IPOPT's ApplicationReturnStatus, IpReturnCodes.hpp), and
the outcome of one IPOPT call. What a status means for a result (status, message, success) is
decided in one place, birod_ocp.result.classify; nothing here interprets them."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum

__all__ = ["IpoptStatus", "IpoptOutcome"]


class IpoptStatus(StrEnum):
    SOLVE_SUCCEEDED = "Solve_Succeeded"
    SOLVED_TO_ACCEPTABLE_LEVEL = "Solved_To_Acceptable_Level"
    INFEASIBLE_PROBLEM_DETECTED = "Infeasible_Problem_Detected"
    SEARCH_DIRECTION_BECOMES_TOO_SMALL = "Search_Direction_Becomes_Too_Small"
    DIVERGING_ITERATES = "Diverging_Iterates"
    USER_REQUESTED_STOP = "User_Requested_Stop"
    FEASIBLE_POINT_FOUND = "Feasible_Point_Found"
    MAXIMUM_ITERATIONS_EXCEEDED = "Maximum_Iterations_Exceeded"
    RESTORATION_FAILED = "Restoration_Failed"
    ERROR_IN_STEP_COMPUTATION = "Error_In_Step_Computation"
    MAXIMUM_CPUTIME_EXCEEDED = "Maximum_CpuTime_Exceeded"
    MAXIMUM_WALLTIME_EXCEEDED = "Maximum_WallTime_Exceeded"  # IPOPT >= 3.14 (max_wall_time)
    NOT_ENOUGH_DEGREES_OF_FREEDOM = "Not_Enough_Degrees_Of_Freedom"
    INVALID_PROBLEM_DEFINITION = "Invalid_Problem_Definition"
    INVALID_OPTION = "Invalid_Option"
    INVALID_NUMBER_DETECTED = "Invalid_Number_Detected"
    UNRECOVERABLE_EXCEPTION = "Unrecoverable_Exception"
    NONIPOPT_EXCEPTION_THROWN = "NonIpopt_Exception_Thrown"
    INSUFFICIENT_MEMORY = "Insufficient_Memory"
    INTERNAL_ERROR = "Internal_Error"
    UNKNOWN = "Unknown"  # CasADi's name for a code it does not know


@dataclass(frozen=True)
class IpoptOutcome:
    """status: IPOPT's return_status ('unknown' when the stats have none); iterations: its count
    (-1 when unknown)."""
    status: str
    iterations: int

    @classmethod
    def of(cls, stats: Mapping) -> "IpoptOutcome":
        """From CasADi's nlpsol stats (solver.stats())."""
        return cls(str(stats.get("return_status", "unknown")), int(stats.get("iter_count", -1)))
