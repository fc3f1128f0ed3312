#!/usr/bin/env python
"""The cold path (issue 26): every row of the issue's table, measured in one run. Not a test.

Run: ``python benchmarks/cold_path.py [--reps 5]`` (writes benchmarks/cold_path.md, ~2 min idle).

Rows, each a ratio or a time (medians; the repetitions of a row are interleaved with its
comparison, and the fresh-process rows with each other, so machine load hits both alike):
1-2. the planar cantilever, `Problem()` + `solve()` against scipy's solve_bvp at equal accuracy
     (both against the same reference, the same target error): benchmarks/run.py's planar section,
     reused as it is (the cheapest mesh reaching the target, and the scene's 20 intervals);
3.   `Problem()` of the planar cantilever at N = 400: the first and the second build of the same
     structure in one process, and the first build in a second fresh process, with BIROD_CACHE=off
     and with a temporary BIROD_CACHE directory shared by the two processes (the structure cache;
     before it exists, both settings measure the same uncached build);
4.   the stability formulation's build at 8,206 unknowns (the cantilever at N = 200, Legendre 4):
     `stability.assess` first call minus second call on a fresh Problem (the formulation is built
     on the first call);
5.   `birod solve` on the embedded default scene with figures against `--no-plots`, wall time of
     fresh processes;
6.   `birod validate` wall time in a fresh process, with python alone and `import casadi` alone (what
     bounds it from below) and whether scipy / matplotlib were imported;
7.   `branches: all` per atlas point on the Fig. 13 scene (configs/atlas-fig13.yaml on a 3 x 3
     grid, serial, nothing written): wall per point, and how many `Problem()` builds per point at
     what cost (cProfile's count and cumulative time of Problem.__init__).
"""
from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy
sys.path.insert(0, str(ROOT / "benchmarks"))

# the in-process rows' structure cache (issue 26 item 1, once it exists): a temporary directory
# unless BIROD_CACHE is set (e.g. BIROD_CACHE=off); set before birod_ocp is imported
IN_PROCESS_CACHE = tempfile.mkdtemp(prefix="birod-cold-cache-")
os.environ.setdefault("BIROD_CACHE", IN_PROCESS_CACHE)

import numpy as np  # noqa: E402

from run import interleaved, load, med, planar_section, ratio  # noqa: E402  (benchmarks/run.py)

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp import stability  # noqa: E402
from birod_ocp.atlas import run_atlas  # noqa: E402
from birod_ocp.cli_common import default_scene_text  # noqa: E402

CANTILEVER = ROOT / "configs" / "cantilever-large-deflection.yaml"
FIG13 = ROOT / "configs" / "atlas-fig13.yaml"
perf = time.perf_counter

BUILD_CHILD = r"""
import json, sys, time
from birod_ocp import Problem, load_scenes
sc = load_scenes(sys.argv[1], overrides=["solve.intervals=400"])[0]
T = time.perf_counter
t0 = T(); Problem(sc); t1 = T(); Problem(sc); t2 = T()
print(json.dumps([t1 - t0, t2 - t1]))
"""


def _env(pycache: Path, **extra) -> dict:
    """The children's environment: this tree first; byte-code cached under `pycache` (as an
    installed package has its .pyc; PYTHONDONTWRITEBYTECODE would make every process compile
    birod_ocp's sources again, ~0.3 s of a validate) without writing into the source tree."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "PYTHONPYCACHEPREFIX": str(pycache), **extra}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _run(argv, env, cwd) -> subprocess.CompletedProcess:
    p = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd, timeout=600)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, argv[:6]))} failed: {p.stderr[-600:]}")
    return p


def fresh_process_rows(reps, tmp: Path, log) -> dict:
    """Rows 3, 5, 6: fresh processes, interleaved."""
    scene = tmp / "default.yaml"
    scene.write_text(default_scene_text())
    cache = tmp / "cache"
    py = sys.executable
    mods = ("import json, sys\nfrom birod_ocp.cli import main\nassert main(sys.argv[1:]) == 0\n"
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    builds = {"off": [], "dir": []}

    def build_pair(mode):
        def f():
            env = _env(tmp / "pyc", BIROD_CACHE="off" if mode == "off" else str(cache))
            a = json.loads(_run([py, "-c", BUILD_CHILD, str(CANTILEVER)], env, tmp).stdout.strip().splitlines()[-1])
            b = json.loads(_run([py, "-c", BUILD_CHILD, str(CANTILEVER)], env, tmp).stdout.strip().splitlines()[-1])
            builds[mode].append((a[0], a[1], b[0]))  # first, second in process 1; first in process 2
            if mode == "dir":
                subprocess.run(["rm", "-rf", str(cache)], check=True)  # the next repetition starts cold
        return f

    env = _env(tmp / "pyc", BIROD_CACHE=str(tmp / "solve-cache"))
    fns = {
        "plots": lambda: _run([py, "-m", "birod_ocp.cli", "solve", "--out", str(tmp / "o1")], env, tmp),
        "noplots": lambda: _run([py, "-m", "birod_ocp.cli", "solve", "--no-plots", "--out", str(tmp / "o2")], env, tmp),
        "plots_b": lambda: _run([py, "-m", "birod_ocp.cli", "solve", "--out", str(tmp / "o1")], env, tmp),
        "noplots_b": lambda: _run([py, "-m", "birod_ocp.cli", "solve", "--no-plots", "--out", str(tmp / "o2")], env,
                                  tmp),  # a second pair per round: the ratio is the row most hit by load bursts
        "validate": lambda: _run([py, "-m", "birod_ocp.cli", "validate", str(scene)], env, tmp),
        "python": lambda: _run([py, "-c", "pass"], env, tmp),
        "casadi": lambda: _run([py, "-c", "import casadi"], env, tmp),
        "build_off": build_pair("off"),
        "build_dir": build_pair("dir"),
    }
    log(f"[fresh processes] {reps} rounds ({load()})")
    ts = interleaved(fns, reps)
    for k in ("plots", "noplots"):
        ts[k] = ts[k] + ts.pop(f"{k}_b")
    for k in ("build_off", "build_dir"):
        builds[k[6:]] = builds[k[6:]][1:]  # the warm-up round
    top = set(json.loads(_run([py, "-c", mods, "validate", str(scene)], env, tmp).stdout.strip().splitlines()[-1]))
    top_np = set(json.loads(_run([py, "-c", mods, "solve", "--no-plots", "--out", str(tmp / "o3")], env,
                                 tmp).stdout.strip().splitlines()[-1]))
    b = {k: np.median(np.array(v), axis=0) for k, v in builds.items()}
    return {"ts": ts, "builds": b, "validate_heavy": sorted(top & {"scipy", "matplotlib"}),
            "no_plots_heavy": sorted(top_np & {"matplotlib"})}


def stability_row(reps, log) -> dict:
    """Row 4: assess() first call minus second call, fresh Problem each repetition."""
    sc = load_scenes(str(CANTILEVER), overrides=["solve.intervals=200", "solve.stability=off"])[0]
    out = []
    for i in range(reps + 1):
        prob = Problem(sc)
        res = prob.solve()
        t0 = perf()
        a = stability.assess(prob.solver, res)
        t1 = perf()
        stability.assess(prob.solver, res)
        t2 = perf()
        if i:
            out.append((t1 - t0, t2 - t1))
        unknowns = res.nlp["variables"]
    first, second = np.median(np.array(out), axis=0)
    log(f"[stability] {unknowns} unknowns: first {first:.3f} s, second {second:.3f} s (index {a['index']})")
    return {"unknowns": unknowns, "first": first, "second": second}


def atlas_row(log) -> dict:
    """Row 7: the Fig. 13 atlas with branches: all on a 3 x 3 grid, serial, in this process."""
    sc = load_scenes(str(FIG13))[0]
    grid = ["g=0.5:3.0:3", "U2=-1.0:1.0:3"]
    run_atlas(sc, grid=["g=0.5:1.0:2", "U2=0:1:1"], workers=0, out=None)  # warm-up: imports, first-use costs
    pr = cProfile.Profile()
    t0 = perf()
    pr.enable()
    res = run_atlas(sc, grid=grid, workers=0, out=None)
    pr.disable()
    wall = perf() - t0
    t0 = perf()
    run_atlas(sc, grid=grid, workers=0, out=None)  # the wall per point without the profiler
    wall_np = perf() - t0
    st = pstats.Stats(pr)
    calls, cum = 0, 0.0
    for (file, _, name), (_, nc, _, ct, _) in st.stats.items():
        if file.endswith("birod_ocp/problem.py") and name == "__init__":
            calls, cum = nc, ct
    rows, points = res.rows, 9
    log(f"[atlas] {points} points, {len(rows)} rows: {wall_np / points * 1e3:.0f} ms per point; "
        f"{calls} Problem() builds, {cum / max(calls, 1) * 1e3:.0f} ms each (profiled)")
    return {"points": points, "rows": len(rows), "per_point": wall_np / points, "builds": calls,
            "nlps_built": res.stats.get("nlps_built"),
            "build_each": cum / max(calls, 1), "profiled_per_point": wall / points}


def report(R, reps, wall, loads) -> str:
    label_of = lambda r: r["what"].split(" — ")[1].split(";")[0].split("(")[1]
    a = {label_of(r): r for r in R["planar"]["rows"] if r["what"].startswith("Problem()")}
    built = {label_of(r): r for r in R["planar"]["rows"] if r["what"].startswith("built solve()")}
    fp, st, at = R["fresh"], R["stability"], R["atlas"]
    ts = fp["ts"]
    off, cdir = fp["builds"]["off"], fp["builds"]["dir"]
    r_fig = ratio(ts, "plots", "noplots")
    ms = lambda t: f"{t * 1e3:.1f} ms" if t < 0.01 else f"{t * 1e3:.0f} ms"
    cache = os.environ["BIROD_CACHE"]
    cache = "a temporary directory" if cache == IN_PROCESS_CACHE else cache
    rows = []
    for label, goal, issue in (("cheapest", 3.0, "24-27x"), ("as written", 5.0, "34x")):
        r = a[label]
        rows.append((f"planar cantilever `Problem()` + `solve()` vs solve_bvp, equal accuracy ({label}: "
                     f"{r['what'].split(' — ')[1].split(' (')[0]})", issue, f"{r['ratio']:.1f}x "
                     f"({ms(r['ours'])} vs {ms(r['theirs'])}; the built problem's solve() alone "
                     f"{built[label]['ratio']:.1f}x)", f"<= {goal:g}x",
                     "met" if r["ratio"] <= goal else "not met"))
    rows.append(("`Problem()` at N = 400 (planar): first / second in one process / first in a 2nd process; "
                 "BIROD_CACHE=off", "55 ms", f"{ms(off[0])} / {ms(off[1])} / {ms(off[2])}", "", ""))
    rows.append(("the same with a BIROD_CACHE directory (cold at the first build)", "",
                 f"{ms(cdir[0])} / {ms(cdir[1])} / {ms(cdir[2])}", "second <= 15 ms, any process",
                 "met" if max(cdir[1], cdir[2]) <= 0.015 else "not met"))
    build = st["first"] - st["second"]
    rows.append((f"stability formulation build at {st['unknowns']:,} unknowns (assess first - second call)",
                 "0.21 s", f"{build:.3f} s (assess {st['first']:.3f} / {st['second']:.3f} s)", "<= 0.03 s",
                 "met" if build <= 0.03 else "not met"))
    rows.append(("`birod solve` with figures / `--no-plots` (default scene, wall)", "1.86x",
                 f"{r_fig:.2f}x ({med(ts['plots']):.2f} s vs {med(ts['noplots']):.2f} s)", "<= 1.3x",
                 "met" if r_fig <= 1.3 else "not met"))
    v = med(ts["validate"])
    heavy = ", ".join(fp["validate_heavy"]) or "neither scipy nor matplotlib"
    rows.append(("`birod validate` wall, fresh process (default scene)", "- (imported scipy)",
                 f"{v:.2f} s; imports {heavy}; python alone {med(ts['python']):.2f} s, "
                 f"`import casadi` alone {med(ts['casadi']):.2f} s", "<= 0.4 s, no scipy/matplotlib",
                 "met" if v <= 0.4 and not fp["validate_heavy"] else "not met"))
    rows.append((f"`branches: all` per atlas point (Fig. 13 scene, {at['points']} points, {at['rows']} rows, serial)",
                 "45 ms rebuild per point", f"{ms(at['per_point'])} per point; {at['builds'] / at['points']:.1f} "
                 f"`Problem()` per point at {ms(at['build_each'])} each (profiled; the atlas' nlps_built: "
                 f"{at['nlps_built']})", "no rebuild per point",
                 "met" if at["builds"] <= 1 or at["build_each"] <= 0.005 else "not met"))  # 5 ms: a cache hit
    L = ["# The cold path (issue 26)", "",
         f"Generated by `python benchmarks/cold_path.py --reps {reps}` in {wall:.0f} s; {'; '.join(loads)} "
         f"(2 cores, shared); in-process rows with BIROD_CACHE={cache}. Medians; each row's repetitions "
         "interleaved with its comparison (rows 1-2: "
         "benchmarks/run.py's planar section; fresh-process rows interleaved with each other).", "",
         "| measurement | issue's 'now' | measured | goal | |", "|---|---|---|---|---|"]
    L += [f"| {' | '.join(r)} |" for r in rows]
    L += ["", f"`birod solve --no-plots` imports matplotlib: {'yes' if fp['no_plots_heavy'] else 'no'}. "
          f"Reference of rows 1-2: {R['planar']['ref']}; {R['planar']['bvp']}.",
          "What limits each unmet row: benchmarks/notes.md, \"Issue 26: cold path\"."]
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "cold_path.md"))
    args = ap.parse_args(argv)
    import logging

    logging.disable(logging.WARNING)
    log = lambda m: print(m, flush=True)
    t0 = perf()
    loads = [f"start: {load()}"]
    R = {"planar": planar_section(args.reps, log)}
    R["stability"] = stability_row(args.reps, log)
    R["atlas"] = atlas_row(log)
    loads.append(f"after the in-process rows: {load()}")
    with tempfile.TemporaryDirectory(prefix="birod-cold-") as tmp:
        R["fresh"] = fresh_process_rows(args.reps, Path(tmp), log)
    loads.append(f"end: {load()}")
    shutil.rmtree(IN_PROCESS_CACHE, ignore_errors=True)
    text = report(R, args.reps, perf() - t0, loads)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
