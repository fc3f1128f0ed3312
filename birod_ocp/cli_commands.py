"""The `birod` subcommands as a table: each one's name, help, the arguments it accepts, and the
function that runs it as "module:function".

`cli.build_parser` declares every subcommand from COMMANDS without importing any subcommand's
module; `cli.main` imports the module of the chosen command only (Command.runner). So `birod
validate` and `birod new` load no atlas, sweep, design solver, scipy or matplotlib, and `birod
solve --no-plots` no matplotlib (issue 26; tests/test_imports_on_demand.py). This module imports
argparse and cli_common's option declarations only: a new subcommand is one add_arguments function and one row.
"""
from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from dataclasses import dataclass

from .cli_common import add_cache_option, add_output_options, add_scene_options, add_verbosity_options


__all__ = ["Command", "COMMANDS", "command"]


@dataclass(frozen=True)
class Command:
    """name: the subcommand; run: "module:function" taking the parsed args, returning the exit
    code (imported only when the command runs); add_arguments(parser): its arguments."""
    name: str
    help: str
    run: str
    add_arguments: Callable[[argparse.ArgumentParser], None]

    def runner(self) -> Callable[[argparse.Namespace], int]:
        module, function = self.run.split(":")
        return getattr(importlib.import_module(module), function)


# -- argument types (argparse reports their errors under the option's name) -----------------------
def int_list(text: str) -> tuple:
    try:
        vals = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, found {text!r}") from None
    if not vals or min(vals) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, found {text!r}")
    return vals


def positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text!r}")
    return v


def scheme_list(text: str) -> tuple:
    vals = tuple(t.strip() for t in text.split(","))
    bad = [v for v in vals if v not in ("legendre", "radau")]
    if bad:
        raise argparse.ArgumentTypeError(f"expected legendre and/or radau, found {text!r}")
    return vals


# -- each subcommand's arguments ----------------------------------------------------------------
def _exaggerate_option(p) -> None:
    p.add_argument("--exaggerate", type=positive, default=None, metavar="K",
                   help="draw the sub-rods K times farther from the centreline in shape figures (default: "
                        "automatic when the sub-rods' gap is below 6 px, said on the figure; 1: the true geometry)")


def solve_arguments(p) -> None:
    add_scene_options(p, optional=True, scene_help="scene YAML file (default: the embedded default scene)")
    add_output_options(p, out="birod-out")
    p.add_argument("--branches", choices=("one", "all"), help="all: every equilibrium (the analytic "
                   "enumeration of Sec. 7 where it applies, else deflation; as solve.branches)")
    p.add_argument("--descend", action="store_true", help="if the equilibrium is unstable, leave it along "
                   "its unstable mode for a stable neighbour (as solve.descend: true)")
    _exaggerate_option(p)
    add_cache_option(p)

def modes_arguments(p) -> None:
    add_scene_options(p)
    p.add_argument("--count", type=int, default=10, metavar="K", help="the K lowest modes (default 10)")
    add_output_options(p, out="birod-modes")


def validate_arguments(p) -> None:
    add_scene_options(p)
    add_verbosity_options(p)


def accuracy_arguments(acc) -> None:
    add_scene_options(acc)
    add_output_options(acc, out="birod-accuracy", plots=False, exports=False)  # pareto.png is the study's answer
    acc.add_argument("--intervals", type=int_list, default=(8, 16, 32, 64, 128),
                     help="mesh sizes, comma-separated (default 8,16,32,64,128)")
    acc.add_argument("--degrees", type=int_list, default=(2, 3, 4, 5),
                     help="collocation degrees 1..9, comma-separated (default 2,3,4,5)")
    acc.add_argument("--schemes", type=scheme_list, default=("legendre", "radau"),
                     help="collocation schemes, comma-separated: legendre, radau (default both)")
    acc.add_argument("--branch", type=int, metavar="K", help="spatial homogeneous birods: study the "
                     "k-oscillating unloaded branch (0: the lowest-energy helix), found as solve.branches all does")
    acc.add_argument("--recommend", type=positive, metavar="ERROR", help="the cheapest measured scheme, degree "
                     "and intervals for this error (interpolated by the asymptotic order), checked by a solve")


def sweep_arguments(sw) -> None:
    add_scene_options(sw, scene_help="scene YAML file (its sweep: block gives the defaults)")
    sw.add_argument("--over", help="NLP parameter or scene key path (default growth.time)")
    sw.add_argument("--from", dest="start", help="first parameter value")
    sw.add_argument("--to", dest="stop", help="last parameter value")
    grp = sw.add_mutually_exclusive_group()
    grp.add_argument("--steps", type=int, help="N equal steps (each end a milestone)")
    grp.add_argument("--milestones", help="comma-separated values to land on exactly, e.g. 1,2.5,4")
    sw.add_argument("--method", help="natural | arclength (passes folds)")
    sw.add_argument("--quantity", help="summary key for the diagram, e.g. reference_curvature_uhat2.mean")
    sw.add_argument("--max-step", dest="max_step", metavar="H",
                    help="largest step in the parameter (default span/10; arclength: in its scaled arc length)")
    sw.add_argument("--min-step", dest="min_step", metavar="H",
                    help="smallest step before the sweep gives up (default 1e-6 x span)")
    sw.add_argument("--switch-branches", nargs="?", const="true", metavar="N",
                    help="follow both branches at branch points (all, or the first N)")
    sw.add_argument("--deflation", nargs="?", const="true", metavar="N", help="deflated continuation: every "
                    "branch continued, a deflated search for new ones at every (or every N-th) step")
    sw.add_argument("--frames", metavar="DIR", help="write one PNG of the shape per accepted step into DIR")
    add_output_options(sw, out="birod-sweep")
    sw.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    sw.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no sweep of "
                    "birod (files of the sweep's names are replaced; no other file is touched)")
    sw.add_argument("--modes", type=int, metavar="K", help="record the K lowest omega^2 of the vibration modes at "
                    "every step (sweep-modes.json, sweep-modes.png; needs rods.<r>.density)")
    sw.add_argument("--animate", action="store_true",
                    help="write DIR/sweep.gif: the shape at every step of branch 0 (planar, spatial)")
    add_cache_option(sw)


def new_arguments(new) -> None:
    new.add_argument("model", metavar="MODEL", help="birod model: line, planar or spatial (paper Sec. 4, 5, "
                     "6-7; checked against the model registry when the command runs)")
    new.add_argument("--example", metavar="NAME", help="which template: line strip|pulled, planar bimetal|ring, "
                     "spatial helix|cantilever (default the first)")
    add_verbosity_options(new)


def design_arguments(de) -> None:
    add_scene_options(de, scene_help="scene YAML file with a design: block")
    de.add_argument("--starts", type=int, help="multistart: number of starts (the given ones, then seeded "
                    "random ones)")
    add_output_options(de, out="birod-design")
    add_cache_option(de)


def fit_arguments(ft) -> None:
    add_scene_options(ft, scene_help="scene YAML file with a design: block (the variables to fit)")
    ft.add_argument("--data", metavar="CSV", help="measured data: a header x, y[, z][, s][, sigma] (or s, value[, "
                    "sigma] for a term with quantity:), scene units; replaces the scene's data term's file")
    ft.add_argument("--profile", metavar="VAR", help="profile likelihood of one design variable (its parameter "
                    "name, or key[k] of a profile): the others re-optimised on a grid")
    add_output_options(ft, out="birod-fit")
    add_cache_option(ft)


def atlas_arguments(at) -> None:
    """The flags of atlas/command.py (its FLAGS name them in errors)."""
    add_scene_options(at, scene_help="scene YAML file (its atlas: block gives the defaults)")
    g = at.add_mutually_exclusive_group()
    g.add_argument("--grid", action="extend", nargs="+", metavar="KEY=START:STOP:N[:log]",
                   help="grid axis (repeatable); any numeric scene value or symbol")
    g.add_argument("--sample", nargs="+", metavar="lhs:N KEY=LO:HI[:log]", help="Latin hypercube sample")
    at.add_argument("--seed", type=int, help="random seed of --sample (default 0)")
    at.add_argument("--quantities", help="comma-separated summary keys to record (default: all)")
    at.add_argument("--no-chain", dest="chain", action="store_false", default=None,
                    help="cold-start every point (default: warm starts along grid lines)")
    e = at.add_mutually_exclusive_group()
    e.add_argument("--workers", type=int, help="local worker processes (0: serial, in this process)")
    e.add_argument("--dask", metavar="ADDRESS", help="'local' (a LocalCluster) or a scheduler address tcp://host:port")
    at.add_argument("--force-workers", dest="force_workers", action="store_true", default=None,
                    help="start --workers N processes even beyond the cores and the chains of points "
                         "(capped otherwise)")
    at.add_argument("--dask-timeout", dest="dask_timeout", type=float, metavar="S",
                    help="seconds to wait for the --dask scheduler to answer (default 10)")
    at.add_argument("--max-points", dest="max_points", type=int, metavar="N",
                    help="the limit on the grid's or sample's points (default 100000; at most 1000000)")
    at.add_argument("--start-method", dest="start_method", choices=("spawn", "forkserver"),
                    help="how local worker processes start (default spawn)")
    at.add_argument("--time-limit", dest="time_limit", type=float, metavar="S", help="seconds per point")
    at.add_argument("--branches", choices=("one", "all"),
                    help="one: a row per point; all: a row per enumerated branch (models that enumerate them)")
    at.add_argument("--stability", action="store_true", default=None,
                    help="a stability index (and lowest eigenvalue) per row; off by default: it about doubles "
                         "a point's cost")
    add_output_options(at, out=None, out_default_text="the scene's atlas.out, else ./birod-atlas",
                       exports=False)  # a table (atlas.csv, atlas.parquet), not a solution's exports
    at.add_argument("--resume", action="store_true", help="skip the points already in --out")
    at.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no atlas of "
                    "birod (files of the atlas' names are replaced; no other file is touched)")
    at.add_argument("--retry-failed", dest="retry_failed", action="store_true",
                    help="with --resume: recompute the points that failed")
    add_cache_option(at)

COMMANDS = (
    Command("solve", "solve a scene (the embedded default scene if none is given)",
            "birod_ocp.commands.solve:cmd_solve", solve_arguments),
    Command("validate", "check a scene file and report the first error", "birod_ocp.commands.validate:cmd_validate",
            validate_arguments),
    Command("accuracy", "refinement study: error vs wall time over schemes, degrees, meshes",
            "birod_ocp.commands.accuracy:cmd_accuracy", accuracy_arguments),
    Command("modes", "natural frequencies and mode shapes of the scene's equilibrium (needs rods.<r>.density)",
            "birod_ocp.commands.modes:cmd_modes", modes_arguments),
    Command("sweep", "continuation over one parameter (growth time or any numeric scene value)",
            "birod_ocp.sweep.command:cmd_sweep", sweep_arguments),
    Command("new", "print a commented scene template (redirect it into a file)", "birod_ocp.commands.validate:cmd_new",
            new_arguments),
    Command("design", "design optimisation: the scene's design: block (variables, objective, constraints) "
            "solved all at once by IPOPT, every optimum verified", "birod_ocp.design.command:cmd_design",
            design_arguments),
    Command("fit", "fit the design variables to measured shapes (a CSV of points or a measured quantity), with "
            "covariance, identifiability and profile likelihood", "birod_ocp.design.fit_command:cmd_fit",
            fit_arguments),
    Command("atlas", "solve a scene at every point of a grid or sample of scene values (local processes or "
            "Dask; one table; resumable)", "birod_ocp.atlas.command:cmd_atlas", atlas_arguments),
)


def command(name: str) -> Command:
    """The row of COMMANDS named `name` (KeyError if none)."""
    return {c.name: c for c in COMMANDS}[name]
