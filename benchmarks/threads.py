"""Thread-policy benchmark (issue 27): what BLAS threads buy and cost on this machine.

1. Where threads could pay: one process, a large 3D scene (the forward problem of
   configs/design-helix-3d.yaml at N = 250 and 1,000 intervals, stability off), each NLP built
   once and solved cold from the model's guess with 1 and 2 BLAS threads set at run time
   (BIROD_THREADS, read by birod_ocp.threads.apply before every solve), the runs interleaved
   (1, 2, 1, 2, ...); Newton (SuperLU) and IPOPT (MUMPS) separately. The solve
   seconds (medians) and whether the two thread counts give the same iterations and unknowns.
   This sets threads.AUTO_UNKNOWNS.
2. The commands of the issue, each in a child process, interleaved: the 3D helix design
   (configs/design-helix-3d.yaml with target radius 1.2, pitch 3.7, twist_ratio 0.5 on both rods,
   distance 0.8) and the pitchfork sweep (configs/sweep-pitchfork-3d.yaml), under the default
   environment (the policy: one thread), OMP_NUM_THREADS=1, and BIROD_THREADS=2 (what the default
   was before the policy on this 2-core machine: OpenBLAS starts one thread per core). Wall
   time, system time (resource.getrusage of the children), IPOPT iterations.

The machine is shared: the load average is printed with the numbers, and runs are interleaved
so that load changes hit every variant alike. Run: python benchmarks/threads.py [--quick]
(writes benchmarks/threads.md).
"""
from __future__ import annotations

import csv
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from birod_ocp import Problem, load_scenes, threads

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {"default": {}, "OMP_NUM_THREADS=1": {"OMP_NUM_THREADS": "1"},
            "BIROD_THREADS=2": {"BIROD_THREADS": "2"}}
BLAS_KEYS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BIROD_THREADS")


def load() -> str:
    return " / ".join(f"{a:.2f}" for a in os.getloadavg())


# -- 1. in one process: 1 vs 2 threads on large 3D solves ----------------------------------------
def scale_rows(sizes, repeats: int) -> list[dict]:
    rows = []
    base = load_scenes(ROOT / "configs" / "design-helix-3d.yaml")[0]  # its forward problem: 2 iterations
    for N in sizes:
        for method in ("newton", "ipopt"):
            prob = Problem(base.with_overrides([f"solve.intervals={N}", f"solve.method={method}",
                                                "solve.stability=off"]))
            p, guess = prob.parameters(), prob.model.guess()
            times, iters, xs = {1: [], 2: []}, {1: set(), 2: set()}, {}
            for _ in range(repeats):
                for n in (1, 2):
                    os.environ[threads.ENV] = str(n)  # BIROD_THREADS wins over solve.threads, at every solve
                    res = prob.solver.solve(p, guess)
                    times[n].append(res.timing["solve_s"])
                    iters[n].add(res.iterations)
                    xs[n] = res.raw["x"]
            same = iters[1] == iters[2] and len(iters[1]) == 1
            rows.append({"N": N, "unknowns": prob.solver.tr.nv, "method": method,
                         "t1": statistics.median(times[1]), "t2": statistics.median(times[2]),
                         "iters": f"{sorted(iters[1])} / {sorted(iters[2])}", "same_iters": same,
                         "dx": float(np.abs(xs[1] - xs[2]).max()), "load": load()})
            print(rows[-1], flush=True)
    os.environ.pop(threads.ENV)
    return rows


# -- 2. the commands, in child processes ---------------------------------------------------------
def helix_scene(folder: Path) -> Path:
    doc = yaml.safe_load((ROOT / "configs" / "design-helix-3d.yaml").read_text())
    for rod in ("minus", "plus"):
        doc["rods"][rod]["stiffness"]["twist_ratio"] = 0.5
    doc["attachment"]["distance"] = 0.8
    doc["design"]["objective"] = [{"term": "helix", "radius": 1.2, "pitch": 3.7}]
    path = folder / "helix-issue27.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def run_child(args: list, env_extra: dict, out: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in BLAS_KEYS}
    env.update(env_extra, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "birod_ocp.cli", *args, "--out", str(out)], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"wall": wall, "user": after.ru_utime - before.ru_utime, "sys": after.ru_stime - before.ru_stime,
            "load": os.getloadavg()[0]}


def design_iterations(out: Path) -> str:
    runs = json.loads((out / "design.json").read_text())["runs"]
    return " / ".join(str(r["iterations"]) for r in runs)


def sweep_iterations(out: Path) -> str:
    with open(out / "sweep.csv", newline="") as f:
        its = [int(row["iterations"]) for row in csv.DictReader(f)]
    return f"{sum(its)} in {len(its)} steps"


def command_rows(repeats: int, folder: Path) -> list[dict]:
    helix = helix_scene(folder)
    cases = {"3D helix design (issue 27)": (["design", str(helix), "--no-plots"], design_iterations),
             "pitchfork sweep 3D": (["sweep", str(ROOT / "configs" / "sweep-pitchfork-3d.yaml")], sweep_iterations)}
    runs = {(c, v): [] for c in cases for v in VARIANTS}
    for r in range(repeats):
        for case, (args, iterations) in cases.items():
            for variant, env in VARIANTS.items():
                out = folder / f"{len(runs)}-{r}-{abs(hash((case, variant))) % 10**6}"
                row = run_child(args, env, out)
                row["iterations"] = iterations(out)
                runs[case, variant].append(row)
                print(case, variant, row, flush=True)
    rows = []
    for (case, variant), rs in runs.items():
        rows.append({"case": case, "variant": variant, "walls": [r["wall"] for r in rs],
                     "sys": statistics.median(r["sys"] for r in rs), "user": statistics.median(r["user"] for r in rs),
                     "iterations": sorted({r["iterations"] for r in rs}), "load": [r["load"] for r in rs]})
    return rows


def report(scale: list, commands: list, started: str) -> str:
    lines = ["# Thread policy (benchmarks/threads.py, issue 27)", "",
             f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores, shared with other engineers: "
             f"load average (1/5/15 min) {started} at the start, {load()} at the end.", "",
             "## 1. Large 3D solves, 1 vs 2 BLAS threads (one process, interleaved)", "",
             "| intervals | unknowns | method | 1 thread s | 2 threads s | 2 / 1 | iterations (1 / 2) "
             "| max abs difference of the unknowns | load (1/5/15) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in scale:
        lines.append(f"| {r['N']} | {r['unknowns']:,} | {r['method']} | {r['t1']:.3f} | {r['t2']:.3f} | "
                     f"{r['t2'] / r['t1']:.2f} | {r['iters']} | {r['dx']:.1e} | {r['load']} |")
    lines += ["", "## 2. The issue's commands, each in a child process (interleaved)", "",
              "| command | environment | wall s (each run) | median wall / OMP_NUM_THREADS=1 | sys s (median) "
              "| user s (median) | CPU (user + sys) / OMP_NUM_THREADS=1 "
              "| iterations (design: IPOPT per start; sweep: all steps) | 1-min load at each run |",
              "|---|---|---|---|---|---|---|---|---|"]
    ref = {r["case"]: r for r in commands if r["variant"] == "OMP_NUM_THREADS=1"}
    for r in commands:
        walls = ", ".join(f"{w:.1f}" for w in r["walls"])
        base = ref[r["case"]]
        lines.append(f"| {r['case']} | {r['variant']} | {walls} | "
                     f"{statistics.median(r['walls']) / statistics.median(base['walls']):.2f} | "
                     f"{r['sys']:.2f} | {r['user']:.2f} | "
                     f"{(r['user'] + r['sys']) / (base['user'] + base['sys']):.2f} | "
                     f"{'; '.join(r['iterations'])} | {', '.join(f'{x:.1f}' for x in r['load'])} |")
    lines += ["", "`default` and `OMP_NUM_THREADS=1` now run the same thread counts (one in every library, "
              "set at run time: tests/test_threads.py), so their wall times differ only by what the other "
              "users of the machine did meanwhile; with a load average several times the core count the CPU "
              "time is the fair comparison. `BIROD_THREADS=2` is what OpenBLAS did by itself before the "
              "policy on this 2-core machine (one thread per core)."]
    return "\n".join(lines) + "\n"


def main(quick: bool = False):
    started = load()
    scale = scale_rows((100,) if quick else (250, 1000), 1 if quick else 3)
    with tempfile.TemporaryDirectory() as tmp:
        commands = command_rows(1 if quick else 2, Path(tmp))
    text = report(scale, commands, started)
    if not quick:
        (ROOT / "benchmarks" / "threads.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
