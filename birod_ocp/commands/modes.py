"""`birod modes SCENE [--count K] [--out DIR]`: the K lowest natural frequencies and mode shapes of
the scene's equilibrium (stability/modes.py), written by post/modes.py under --out only.

Exit codes as every command: 2 for bad input (no inertia in the scene, K <= 0 or larger than the
mesh allows: checked before the solve, nothing written), 1 if the solve fails (no modes of it,
nothing written)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..cli_common import (EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVE_FAILED, load_args_scenes, report_written,
                          reporter_of)
from ..models.registry import ModelNotAvailable
from ..post.modes import write_modes
from ..post.outdir import check_out_dir
from ..post.rundir import RunDir
from ..post.safewrite import writing
from ..problem import Problem
from ..stability.inertia import NoInertia, rod_inertia
from ..stability.modes import ModesError, modes_refusal
from ..strategy import solve_as_asked

__all__ = ["cmd_modes"]
EXPORTS = ("npz", "vtk")  # modes.json is always written


def cmd_modes(args) -> int:
    fmt = set(args.format or ("all",))
    bad = sorted(fmt - set(EXPORTS) - {"all"})
    if bad:
        print(f"birod: argument --format: expected a comma-separated list of {', '.join(EXPORTS)} or all, "
              f"found {bad[0]!r}", file=sys.stderr)
        return EXIT_BAD_INPUT
    fmt = set(EXPORTS) if "all" in fmt else fmt
    scenes = load_args_scenes(args)
    if len(scenes) != 1:
        print(f"birod: {args.scene}: expected one scene for `birod modes`, found {len(scenes)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sc = scenes[0]
    out = check_out_dir(args.out)  # before any work (issue 17)
    try:
        rod_inertia(sc.data)
    except NoInertia as exc:
        raise sc.error(exc.keypath.rsplit(".", 1)[0], "a 'density' (mass per volume, with a section) or a "
                       "'line_density' (mass per length) for the vibration modes", "no inertia") from None
    try:
        prob = Problem(sc)
    except ModelNotAvailable as exc:
        print(f"birod: {sc.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    prob.spec.check_built(sc, prob.model)
    why = modes_refusal(prob, args.count)
    if why is not None:
        what, text = why
        print(f"birod: {sc.source}: model: {text}" if what == "model" else f"birod: argument --count: {text}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    res = solve_as_asked(prob)
    if not res.success:
        print(f"birod: {sc.name}: solve failed, no modes: {res.message}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    try:
        rep = prob.modes(res, args.count)
    except (ModesError, ArithmeticError, RuntimeError) as exc:
        print(f"birod: {sc.name}: modes not computed: {exc}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    protect = [Path(str(sc.source))] if Path(str(sc.source)).is_file() else []
    with RunDir(out, "modes", subdirs=["vtk"] if "vtk" in fmt else [], protect=protect) as run:
        plots = sc.data["outputs"]["plots"] and not args.no_plots
        written = write_modes(prob, res, rep, out, samples=sc.data["outputs"]["samples"], plots=plots,
                              vtk="vtk" in fmt, npz="npz" in fmt)
        _print(sc, res, rep, reporter_of(args))
        with writing(out):
            report_written(run, written, out, reporter_of(args))
    return EXIT_OK


def _print(sc, res, rep, say) -> None:
    st = res.stability or {}
    idx = "" if st.get("index") is None else f"; stability index {st['index']}"
    say.say(f"{sc.name}: {rep.count} modes ({rep.unknowns} unknowns, {rep.constraints} constraints; "
          f"{rep.time_s:.2f} s{idx})")
    for k in range(rep.count):
        w2, w = rep.omega2[k], rep.omega[k]
        kind = "rigid" if rep.rigid[k] else ("UNSTABLE" if w2 < 0 else "")
        say.say(f"  {k + 1:3d}  omega^2 {w2: .8e}  omega {w:.8g}  {kind}".rstrip())
