"""Issue 23, "One CLI grammar": the shared options (--set, --out, --no-plots, --format, -q/-v) mean
the same on every subcommand (declared once, cli_common), --help states the true defaults, the
files written are summarised (manifest.json lists them all), numbers are printed to the digits
they hold, plurals and counts are right, unstable / continued / re-estimated solves say what
happened and what to do, result.json carries units, and a warning is said once per run.

The consistency test walks cli_commands.COMMANDS, whatever it holds (new subcommands included).
"""
import argparse
import dataclasses
import json
import logging
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from birod_ocp.cli import build_parser, main
from birod_ocp.cli_commands import COMMANDS
from birod_ocp.cli_common import SHARED_HELP, Reporter, add_output_options, add_scene_options, out_help, written_summary
from birod_ocp.continuation.control import StepControl
from birod_ocp import Problem, load_scene_text
from birod_ocp.stability.descend import descend_result
from birod_ocp.words import at_accuracy, plural

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from test_homotopy import cantilever  # noqa: E402  (the large-load cantilever of the homotopy tests)
from test_stability_descend import COLUMN  # noqa: E402  (the column that is unstable straight)

# commands that draw figures / write a solution's exports: these must take --no-plots / --format
DRAWS = {"solve", "sweep", "design", "atlas"}
EXPORTS = {"solve", "sweep", "design", "fit", "modes"}


def birod(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *map(str, args)], env=env, capture_output=True,
                          text=True, cwd=cwd)


def subparsers():
    ap = build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    return {c.name: sub.choices[c.name] for c in COMMANDS}


def options(parser) -> dict:
    return {s: a for a in parser._actions for s in a.option_strings}


# -- the grammar: one declaration of each shared option ----------------------------------------------
def test_every_subcommand_shares_the_options_with_the_same_help_and_defaults():
    reference = argparse.ArgumentParser()
    add_scene_options(reference)
    add_output_options(reference, out="x")
    ref = options(reference)
    writers = 0
    for name, p in subparsers().items():
        opts = options(p)
        for flag in ("-v", "-q"):  # every subcommand, as the top-level flag
            assert flag in opts, (name, flag)
        for flag in ("--set", "--no-plots", "--format", "-v", "-q"):
            if flag in opts:
                a, r = opts[flag], ref[flag]
                assert (a.help, a.default, a.dest, a.const, type(a)) == (r.help, r.default, r.dest, r.const,
                                                                          type(r)), (name, flag)
        if "--out" not in opts:
            continue
        writers += 1  # a command that writes results: the whole grammar
        assert "--set" in opts, name
        assert opts["--out"].help == out_help(f"./{opts['--out'].default}") or opts["--out"].default is None, name
        assert opts["--out"].help.startswith(out_help("")[:-1]), name
        assert ("--no-plots" in opts) >= (name in DRAWS) and ("--format" in opts) >= (name in EXPORTS), name
    assert writers >= 5  # solve, accuracy, sweep, design, atlas (and any new one)


def test_sweep_takes_no_plots_and_its_help_states_the_default_exports():
    """Was: `birod sweep --no-plots` exit 2 (unknown option); --help said 'default npz only' while
    a sweep writes vtk/step-NNNNN.vtu and sweep.pvd."""
    sw = options(subparsers()["sweep"])
    assert "--no-plots" in sw
    text = sw["--format"].help
    assert text == SHARED_HELP["--format"] and "npz only" not in text
    assert "sweep writes npz,vtk" in text and "sweep.pvd" in text


def test_verbosity_flag_before_or_after_the_subcommand():
    """Was: `birod validate SCENE -q` and `birod solve -v` were refused (only `birod -v CMD` existed)."""
    ap = build_parser()
    scene = str(ROOT / "configs" / "open-biring.yaml")
    assert ap.parse_args(["-v", "validate", scene]).verbosity == 1  # not reset by the subparser
    assert ap.parse_args(["validate", scene, "-q"]).verbosity == -1
    assert ap.parse_args(["validate", scene]).verbosity == 0


def test_quiet_prints_nothing_but_errors(capsys):
    scene = str(ROOT / "configs" / "open-biring.yaml")
    assert main(["validate", scene, "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["validate", scene]) == 0
    assert "is valid" in capsys.readouterr().out


# -- words, numbers, files -----------------------------------------------------------------------------
def test_plural_and_integral_counts():
    assert plural(1, "design variable") == "1 design variable"
    assert plural(4, "design variable") == "4 design variables"
    assert plural(1.0, "NLP") == "1 NLP" and plural(2, "NLP") == "2 NLPs"
    assert plural(1, "equilibrium", "equilibria") == "1 equilibrium"
    assert plural(3, "branch", "branches") == "3 branches"


def test_numbers_to_the_digits_their_accuracy_holds():
    assert at_accuracy(3.2569690262990987, 6e-7) == "3.2569690"  # 7 decimals: the 7th is the last that holds
    assert at_accuracy(12345.678, 20.0) == "12350"
    assert at_accuracy(0.5, None) == "0.5"


def test_written_files_are_summarised_by_directory_and_kind(tmp_path, monkeypatch):
    paths = ([tmp_path / "frames" / f"step-{i:05d}.vtu" for i in range(146)] + [tmp_path / "frames" / "sweep.pvd"]
             + [tmp_path / n for n in ("a.png", "b.png", "c.png", "d.png", "result.json", "manifest.json")])
    text = written_summary(paths, tmp_path)
    assert text == "manifest.json, result.json, 4 .png; 146 .vtu + 1 .pvd in frames/"
    monkeypatch.chdir(tmp_path)  # a relative root and absolute paths (a sweep's store, --frames) group alike
    assert written_summary(paths, ".") == text
    branches = [tmp_path / "branches" / f"helix-{k}" / n for k in range(10) for n in ("result.json", "theta.png")]
    assert written_summary(branches, tmp_path) == "10 .json + 10 .png in branches/ (10 directories)"


def _counts(obj, path=""):
    """(key path, value) of every count-like key (COUNTS) in a JSON document, at any depth."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from ([(f"{path}{k}", v)] if k in COUNTS else _counts(v, f"{path}{k}."))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _counts(v, f"{path}{i}.")


COUNTS = {"index", "from_index", "to_index", "descents", "unknowns", "constraints", "steps", "iterations"}


def test_stability_index_is_written_as_an_int():
    """Was: an index written as 1.0. The counts of a real result.json are ints as their sources make
    them (the stability index, a descent's from/to index, the NLP's size), with no repair by key
    name at writing (result.counts_as_ints is gone): the clamped-free column of
    test_stability_descend, straight and of index 1, and its descent."""
    prob = Problem(load_scene_text(COLUMN)[0])
    res = prob.solve()
    down = descend_result(prob, res)
    for r, index in ((res, 1), (down, 0)):
        d = json.loads(json.dumps(r.to_dict()))
        counts = dict(_counts(d))
        assert d["stability"]["index"] == index and d["summary"]["stability"]["index"] == index
        assert "nlp.constraints" in counts and "stability.index" in counts
        assert [k for k, v in counts.items() if v is not None and not isinstance(v, int)] == []
    assert down.to_dict()["stability"]["descended"]["from_index"] == 1


def test_reporter_says_a_warning_once_and_explains_it(capsys):
    rep = Reporter()
    log = logging.getLogger("birod_ocp.test_grammar")
    handler = logging.StreamHandler(sys.stderr)
    handler.addFilter(rep)
    log.addHandler(handler)
    try:
        for _ in range(3):
            log.warning("stability not assessed: %s", "the configuration's ODEs depend on stress unknowns")
    finally:
        log.removeHandler(handler)
    err = capsys.readouterr().err
    assert err.count("stability not assessed") == 1 and "what it means:" in err
    assert sum(rep.repeats.values()) == 2


# -- whole commands ---------------------------------------------------------------------------------------
def test_solve_reports_files_by_kind_and_lists_them_all_in_the_manifest(tmp_path, capsys):
    """Was: 'wrote 7 files:' then every name of every directory."""
    out = tmp_path / "o"
    assert main(["solve", "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    lines = [ln for ln in stdout.splitlines() if "wrote" in ln]
    assert len(lines) == 1 and lines[0].startswith("wrote 7 files in ") and "manifest.json" in lines[0]
    on_disk = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {"manifest.json"}
    assert set(json.loads((out / "manifest.json").read_text())["files"]) == on_disk


def test_result_json_carries_the_units_of_its_numbers(tmp_path):
    """A planar scene in mm and N: energies N mm, the stiffness matrix d(N3, M2)/d(alpha, u2) in
    N, N mm / N mm, N mm^2, stability eigenvalues dimensionless (scaled); every number of the
    summary has its unit (the values themselves are unchanged: readers of older files agree)."""
    out = tmp_path / "o"
    assert main(["solve", str(ROOT / "configs" / "buckling-clamped.yaml"), "--out", str(out), "--no-plots",
                 "--set", "units.length=mm"]) == 0
    rec = json.loads((out / "result.json").read_text())
    u = rec["units"]
    for key in ("elastic_energy", "total_energy", "energy_components"):
        assert u[f"summary.{key}"] == "N mm", key
    assert u["summary.end_position"] == "mm" and u["summary.start_moment"] == "N mm"
    K = rec["summary"]["stiffness_matrix"]
    want = [["N mm^2"]] if len(K) == 1 else [["N", "N mm"], ["N mm", "N mm^2"]]
    assert u["summary.stiffness_matrix"] == want
    assert u["stability.lowest_eigenvalues"] == "-" and u["timing"] == "s"
    numeric = [k for k, v in rec["summary"].items() if isinstance(v, (int, float, list, dict)) and k != "stability"]
    assert numeric and [k for k in numeric if f"summary.{k}" not in u] == []


def test_unstable_result_names_descend(tmp_path, capsys):
    """Was: 'stability: index 1 (UNSTABLE)' and no word of the remedy the CLI has."""
    sc = tmp_path / "column.yaml"
    sc.write_text(COLUMN)
    assert main(["solve", str(sc), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "stability:" in ln)
    assert "UNSTABLE" in line and "--descend" in line


def test_descended_result_says_why_its_estimate_is_the_defect(tmp_path, capsys):
    """solve.estimate halving (the default) but the descended equilibrium is re-solved with the
    defect estimate: was '(defect)' with no word of why."""
    sc = tmp_path / "column.yaml"
    sc.write_text(COLUMN)
    assert main(["solve", str(sc), "--out", str(tmp_path / "o"), "--no-plots", "--descend"]) == 0
    rec = json.loads((tmp_path / "o" / "result.json").read_text())
    assert rec["error_estimate_method"] == "defect"
    first = capsys.readouterr().out.splitlines()[0]
    assert "defect, not halving as solve.estimate asks: the equilibrium reached by --descend" in first


def test_solve_reached_by_load_continuation_reports_those_solves(tmp_path, capsys):
    """Was: 'success (0 newton iterations, ...)' for an answer that took 15 solves of the loading path."""
    sc = tmp_path / "s.yaml"
    sc.write_text(cantilever(1e6, 3e4).to_yaml())
    assert main(["solve", str(sc), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    rec = json.loads((tmp_path / "o" / "result.json").read_text())["homotopy"]
    first = capsys.readouterr().out.splitlines()[0]
    route = "load continuation" if rec["reason"].startswith("load continuation") else "homotopy"
    assert f"reached by {route} in {plural(rec['steps'], 'solve')}, {plural(rec['iterations'], 'iteration')}" \
        in first, first


def test_design_plurals_the_manifest_and_one_note_per_run(tmp_path):
    """Was: 'design, 1 variable(s)' ... '1 design variables'; no manifest.json; and 'stability not
    assessed: ...' on stderr once per assessment (4 times in this design)."""
    r = birod("design", ROOT / "configs" / "design-growth-profile.yaml", "--out", tmp_path / "o", "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "1 variable of the design: block" in r.stdout and "4 design variables" in r.stdout
    assert "(s)" not in r.stdout.replace("start(s)", "")  # start(s): design/run.py's message
    assert r.stderr.count("stability not assessed") == 1 and "what it means:" in r.stderr, r.stderr
    assert (tmp_path / "o" / "manifest.json").is_file()
    r1 = birod("design", ROOT / "configs" / "design-bimetal-curvature.yaml", "--out", tmp_path / "b", "--no-plots")
    assert r1.returncode == 0 and "1 design variable;" in r1.stdout, r1.stdout


def test_sweep_grammar_no_plots_default_exports_and_located_digits(tmp_path):
    """One sweep with a branch point: --no-plots draws no bifurcation.png; the default exports are
    the ones --help names (steps.npz, vtk/*.vtu, sweep.pvd); the summary counts the step files
    instead of naming them; the branch point is printed to its located accuracy, locate_tol x the
    span (continuation/control.py), and agrees with sweep.json to that accuracy."""
    out = tmp_path / "o"
    r = birod("sweep", ROOT / "configs" / "sweep-buckling.yaml", "--out", out, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert not (out / "bifurcation.png").exists()
    assert (out / "steps.npz").is_file() and (out / "sweep.pvd").is_file() and list((out / "vtk").glob("*.vtu"))
    assert "step-00000.vtu" not in r.stdout and re.search(r"\d+ \.vtu in vtk/", r.stdout), r.stdout
    rec = json.loads((out / "sweep.json").read_text())
    spec = rec["spec"]
    acc = {f.name: f.default for f in dataclasses.fields(StepControl)}["locate_tol"] * abs(spec["stop"] - spec["start"])
    m = re.search(r"branch_point at growth\.time = ([0-9.]+) \(located to ([0-9.e+-]+);", r.stdout)
    assert m, r.stdout
    printed = m.group(1)
    assert len(printed.split(".")[1]) == -math.floor(math.log10(acc))
    assert abs(float(printed) - rec["events"][0]["parameter"]) <= acc


def test_design_takes_format_like_solve(tmp_path):
    """Was: design had no --format and always wrote npz, csv and vtu of the designed solution."""
    out = tmp_path / "d"
    r = birod("design", ROOT / "configs" / "design-bimetal-curvature.yaml", "--out", out, "--no-plots",
              "--format", "npz")
    assert r.returncode == 0, r.stderr
    assert (out / "solution.npz").is_file() and not (out / "solution.csv").exists()
    assert not (out / "solution.vtu").exists()
    bad = birod("design", ROOT / "configs" / "design-bimetal-curvature.yaml", "--out", tmp_path / "e", "--format",
                "nosuch")
    assert bad.returncode == 2 and "--format" in bad.stderr and not (tmp_path / "e").exists()


def test_sweep_table_writes_counts_as_ints():
    """Was: sweep.csv wrote the stability index of every step as 0.0 (records.flatten made every
    leaf a float)."""
    from birod_ocp.sweep.records import flatten

    flat = flatten({"stability": {"index": 2, "lowest_eigenvalue": -0.5}, "g": [1.0, np.int64(3)]})
    assert flat == {"stability.index": 2, "stability.lowest_eigenvalue": -0.5, "g.0": 1.0, "g.1": 3}
    assert isinstance(flat["stability.index"], int) and isinstance(flat["g.1"], int)
