"""`birod fit SCENE --data points.csv [--out DIR] [--profile VAR]`: the CLI face of fitting
(design/fitting.py). The scene's design: block names the variables; the data come from --data
(or the scene's data terms). Exit codes: 0 a verified fit (a non-identifiable direction is
reported, by name, in the output and on stderr, and keeps exit 0); 1 the fit did not converge
or verify; 2 bad input, a bad data file included (file:line:column; nothing written).
"""
from __future__ import annotations

import sys

import numpy as np

from ..cli_common import (EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVE_FAILED as EXIT_FAILED, load_args_scenes, report_written,
                          reporter_of)
from ..post.outdir import check_out_dir
from ..post.rundir import RunDir
from ..post.safewrite import writing
from ..post.writers import registry as writers
from ..words import plural
from .fit_report import write_fit
from .fitting import fit

__all__ = ["cmd_fit"]


def cmd_fit(args) -> int:
    try:  # the --format names against the writers' registry, before any work (exit 2)
        formats = writers.parse_formats(",".join(args.format)) if args.format else ("npz",)
    except ValueError as exc:
        print(f"birod: argument --format: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = check_out_dir(args.out)  # before any work (issue 17): not a file, creatable, writable
    scenes = load_args_scenes(args)
    if len(scenes) != 1:
        print(f"birod: {args.scene}: expected one scene for `birod fit`, found {len(scenes)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sc = scenes[0]
    protect = [p for p in (args.scene, args.data) if p is not None]
    with RunDir(out, "fit", protect=protect) as run:  # held for the whole run; left empty, it is removed
        return _fit(args, sc, out, formats, run)


def _fit(args, sc, out, formats, run) -> int:
    rep = reporter_of(args)
    say = rep.say
    say(f"{sc.name}: fit{' to ' + args.data if args.data else ''}")
    res = fit(sc, args.data, profile=args.profile)
    with writing(out):
        paths = write_fit(res, out, plots=sc.data["outputs"]["plots"] and not args.no_plots, formats=formats)
    c = res.cost
    passes = plural(c.get("passes", 0), "pass", "passes")
    say(f"{sc.name}: {res.status}: {res.message} ({c.get('wall_s', 0.0):.2f} s, {passes})")
    if res.values:
        say(f"  chi^2 = {res.chi2:.6g} on {res.dof} degrees of freedom"
            + ("" if res.sigma.get("given") else f"; sigma estimated {res.sigma['estimate']:.4g}"))
        for n, e, s, iv in zip(res.names, res.estimate, res.se, res.intervals):
            band = f"[{iv[0]:.8g}, {iv[1]:.8g}]" if np.isfinite(s) else "not identifiable"
            say(f"  {n} = {e:.8g} +- {s:.3g}  (95 %: {band})")
        if res.profile is not None:
            lo, hi = res.profile["interval_95"]
            fmt = lambda v: "beyond the grid" if v is None else f"{v:.8g}"
            say(f"  profile of {res.profile['variable']}: 95 % [{fmt(lo)}, {fmt(hi)}]")
    for w in res.warnings:
        print(f"birod: warning: {w}", file=sys.stderr)
    if not res.success:
        print(f"birod: {sc.name}: fit failed: {res.message}", file=sys.stderr)
    with writing(out):
        report_written(run, paths, out, rep)
    return EXIT_OK if res.success else EXIT_FAILED
