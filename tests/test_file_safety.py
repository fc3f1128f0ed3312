"""Issue 32, sections 1 and 4: write only under --out, remove only what this tool wrote there
(checked by content), never hang on another run's lock, never trust a checkpoint blindly.

Each test reproduces one defect found on main (its docstring says what happened) and fails on
it. Scenes: the line and planar examples of docs/guide/scene-format.md (tests/data/readme-*.yaml), the planar
bimetal template, the spatial helix template, configs/atlas-open-biring.yaml.
"""
import csv
import errno
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from birod_ocp.cli import main
from birod_ocp.templates import template_text

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
LINE, PLANAR = DATA / "readme-line.yaml", DATA / "readme-planar.yaml"
ATLAS = ROOT / "configs" / "atlas-open-biring.yaml"
ATLAS_ARGS = ["--grid", "Ep=0.01:100:3:log", "attachment.distance=0.05:0.15:3",
              "--quantities", "reference_curvature_uhat2.mean,end_angle", "--workers", "0", "--no-plots"]
SWEEP_ARGS = ["--over", "growth.time", "--from", "0", "--to", "0.5", "--steps", "3"]
ENGINE_COLUMNS = {"worker", "solve_s"}  # which process, how long: not part of the answer


def cli(*args, cwd=None):
    """`birod ARGS` in a child process (a traceback is seen as such)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600, env=env)


def tree(root: Path) -> dict:
    """Every entry under root: a file's sha256, a link's target, 'dir' (links not followed)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = "-> " + os.readlink(p)
            elif p.is_dir():
                out[rel] = "dir"
            else:
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def forged_manifest(kind, files: dict, dirs=()) -> str:
    """A format-2 manifest with a valid checksum, written independently of post/manifest.py:
    the sha256 of the sorted-keys JSON of format, kind, files, dirs (the documented format)."""
    m = {"format": 2, "kind": kind, "files": files, "dirs": list(dirs)}
    m["checksum"] = hashlib.sha256(json.dumps(m, sort_keys=True).encode()).hexdigest()
    return json.dumps(m)


def entry(path: Path) -> dict:
    data = path.read_bytes()
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def table(path: Path) -> list:
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k not in ENGINE_COLUMNS} for r in csv.DictReader(fh)]


# -- 1. IPOPT options that write files; validate writes nothing --------------------------------------
@pytest.mark.parametrize("option", ["output_file: ../victim.txt", "option_file_name: ../opts.txt",
                                    "file_append: yes"])
def test_ipopt_file_options_refused_and_validate_writes_nothing(tmp_path, option):
    """Was: `birod validate l.yaml --set 'solve.ipopt={output_file: ../victim.txt}'` overwrote
    the victim with IPOPT's log (the option probe ran it), and `solve` truncated it."""
    work = tmp_path / "work"
    work.mkdir()
    (work / "l.yaml").write_text(LINE.read_text())
    (tmp_path / "victim.txt").write_text("precious")
    (tmp_path / "opts.txt").write_text("output_file victim.txt\n")
    before = tree(tmp_path)
    for command in (["validate", "l.yaml"], ["solve", "l.yaml", "--out", "o", "--no-plots"]):
        p = cli(*command, "--set", "solve.method=ipopt", "--set", f"solve.ipopt={{{option}}}", cwd=work)
        key = option.split(":")[0]
        assert p.returncode == 2 and f"solve.ipopt.{key}" in p.stderr and "Traceback" not in p.stderr, p.stderr
        assert tree(tmp_path) == before  # nothing written, nothing truncated, anywhere


def test_validate_of_a_good_scene_writes_nothing(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    (work / "p.yaml").write_text(PLANAR.read_text())
    before = tree(tmp_path)
    p = cli("validate", "p.yaml", "--set", "solve.ipopt={max_iter: 50}", cwd=work)
    assert p.returncode == 0, p.stderr
    assert tree(tmp_path) == before


def test_ipopt_options_file_in_the_working_directory_is_not_read(tmp_path):
    """Was: IPOPT read ./ipopt.opt, so a stray one with `output_file` made every solve write a
    log file in the working directory."""
    (tmp_path / "l.yaml").write_text(LINE.read_text())
    (tmp_path / "ipopt.opt").write_text("output_file stray-log.txt\n")
    p = cli("solve", "l.yaml", "--out", "o", "--no-plots", "--set", "solve.method=ipopt", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert not (tmp_path / "stray-log.txt").exists()


# -- 2. the manifest is untrusted input ------------------------------------------------------------
@pytest.fixture
def line_out(tmp_path):
    """o/ with a solve of the line example (its manifest of the new format) and a precious file
    outside o/ reached by an absolute path, '..' and a symlinked directory."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "precious.txt").write_text("precious")
    out = tmp_path / "o"
    assert main(["solve", str(LINE), "--out", str(out), "--no-plots"]) == 0
    (out / "link").symlink_to(elsewhere, target_is_directory=True)
    return out, elsewhere / "precious.txt"


@pytest.mark.parametrize("how", ["old-format-absolute", "absolute", "dotdot", "symlinked-dir"])
def test_manifest_entries_outside_out_are_never_removed(tmp_path, capsys, line_out, how):
    """Was: {"kind":"solve","files":["/abs/elsewhere/precious.txt"]} in o/manifest.json made the
    next solve delete the file and its empty parents; a symlinked directory in an entry deleted
    the link's target, then a traceback."""
    out, precious = line_out
    name = {"old-format-absolute": str(precious), "absolute": str(precious),
            "dotdot": "../elsewhere/precious.txt", "symlinked-dir": "link/precious.txt"}[how]
    text = (json.dumps({"kind": "solve", "files": [name]}) if how == "old-format-absolute"
            else forged_manifest("solve", {name: entry(precious)}))
    (out / "manifest.json").write_text(text)
    assert main(["solve", str(LINE), "--out", str(out), "--no-plots"]) == 0
    assert precious.read_text() == "precious" and (out / "link").is_symlink()
    assert "removed stale" not in capsys.readouterr().out


def test_a_file_is_removed_only_if_its_content_matches_the_recorded_hash(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "edited.png").write_bytes(b"the user's own figure")
    (out / "ours.png").write_bytes(b"a figure an earlier run wrote")
    (out / "keep").mkdir()  # a directory the user made: never removed, even when emptied
    (out / "keep" / "ours.txt").write_text("written by an earlier run")
    (out / "manifest.json").write_text(forged_manifest("solve", {
        "edited.png": {"size": 3, "sha256": hashlib.sha256(b"old").hexdigest()},
        "ours.png": entry(out / "ours.png"), "keep/ours.txt": entry(out / "keep" / "ours.txt")}))
    assert main(["solve", str(LINE), "--out", str(out), "--no-plots"]) == 0
    assert (out / "edited.png").read_bytes() == b"the user's own figure"
    assert not (out / "ours.png").exists() and not (out / "keep" / "ours.txt").exists()
    assert (out / "keep").is_dir()
    man = json.loads((out / "manifest.json").read_text())
    assert man["format"] == 2 and man["files"]["result.json"] == entry(out / "result.json")


def test_files_without_a_recorded_hash_are_never_removed(tmp_path):
    """Was: a solve into a folder with the user's own line.png or branches/mine/result.json (no
    manifest: the fixed-name fallback) deleted them."""
    out = tmp_path / "o"
    (out / "branches" / "mine").mkdir(parents=True)
    (out / "branches" / "mine" / "result.json").write_text("{}")
    (out / "line.png").write_bytes(b"mine")
    (out / "guess.npz").write_bytes(b"mine")
    before = {k: v for k, v in tree(out).items()}
    assert main(["solve", str(PLANAR), "--out", str(out), "--no-plots", "--format", "npz"]) == 0
    after = tree(out)
    assert {k: after.get(k) for k in before} == before


# -- 3. a re-solve in place keeps its inputs -------------------------------------------------------
def test_resolve_a_branch_in_place_twice(tmp_path):
    """Was: `birod solve S/branches/x/scene.yaml --out S/branches/x` removed guess.npz as
    stale, and every later re-solve exited 2."""
    (tmp_path / "s.yaml").write_text(template_text("spatial", "helix"))
    S = tmp_path / "S"
    assert main(["solve", str(tmp_path / "s.yaml"), "--out", str(S), "--no-plots", "--format", "npz"]) == 0
    b = S / "branches" / "helix-0-left"
    inputs = {n: sha(b / n) for n in ("scene.yaml", "guess.npz")}
    first = json.loads((b / "result.json").read_text())
    for _ in range(2):
        assert main(["solve", str(b / "scene.yaml"), "--out", str(b), "--no-plots", "--format", "npz"]) == 0
        assert {n: sha(b / n) for n in inputs} == inputs  # never removed, never overwritten
    again = json.loads((b / "result.json").read_text())
    # the same branch: its energy to the solver's tolerance (Newton from the saved guess)
    assert again["summary"]["total_energy"] == pytest.approx(first["summary"]["total_energy"], rel=1e-8)


# -- 4. sweeps and atlases do not take over foreign folders ----------------------------------------
def test_sweep_into_a_foreign_folder_exit_2_and_force(tmp_path, capsys):
    """Was: with o/steps/mine.txt present, `birod sweep` deleted it and overwrote sweep.csv."""
    out = tmp_path / "o"
    (out / "steps").mkdir(parents=True)
    (out / "steps" / "mine.txt").write_text("mine")
    (out / "sweep.csv").write_text("my,table\n")
    before = tree(out)
    assert main(["sweep", str(PLANAR), *SWEEP_ARGS, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and "--force" in err
    assert tree(out) == before
    assert main(["sweep", str(PLANAR), *SWEEP_ARGS, "--out", str(out), "--force"]) == 0
    assert (out / "steps" / "mine.txt").read_text() == "mine" and (out / "steps" / "00000.npz").is_file()
    # its own directory: a second sweep needs no --force; the user's file still stays
    assert main(["sweep", str(PLANAR), *SWEEP_ARGS[:-1], "2", "--out", str(out)]) == 0
    assert (out / "steps" / "mine.txt").read_text() == "mine"
    assert len(table(out / "sweep.csv")) == 3


def test_atlas_into_a_foreign_folder_exit_2(tmp_path, capsys):
    """Was: `birod atlas` deleted the user's chains/* and overwrote points.jsonl."""
    out = tmp_path / "o"
    (out / "chains").mkdir(parents=True)
    (out / "chains" / "0-0.state").write_bytes(b"mine")
    (out / "points.jsonl").write_text('{"my": "data"}\n')
    before = tree(out)
    assert main(["atlas", str(ATLAS), *ATLAS_ARGS, "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err and tree(out) == before


@pytest.mark.parametrize("where", ["afile/sub", "afile"])
def test_atlas_out_checked_like_solve(tmp_path, capsys, where):
    """Was: `--out afile/sub` a NotADirectoryError traceback."""
    (tmp_path / "afile").write_text("x")
    assert main(["atlas", str(ATLAS), *ATLAS_ARGS, "--out", str(tmp_path / where)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "file" in err and (tmp_path / "afile").read_text() == "x"


# -- 5. --frames is a path; sweep.frames stays under --out ------------------------------------------
@pytest.mark.parametrize("name", ["fr #1", "x: y"])
def test_frames_flag_is_a_path_not_yaml(tmp_path, name):
    """Was: `--frames "fr #1"` wrote to `fr` (a YAML comment), `--frames "x: y"` was refused as a mapping."""
    (tmp_path / "p.yaml").write_text(PLANAR.read_text())
    p = cli("sweep", "p.yaml", *SWEEP_ARGS[:-1], "1", "--out", "o", "--frames", name, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert sorted(os.listdir(tmp_path / name)) == ["00000.png", "00001.png"]


@pytest.mark.parametrize("frames, why", [("../../esc", "inside --out"), ("/tmp/birod-frames-abs", "inside --out"),
                                         ("afile", "existing file"), ("ro/fr", "not writable")])
def test_scene_frames_checked_before_any_work(tmp_path, frames, why):
    """Was: sweep.frames: ../../esc wrote two levels above --out; an existing file gave a
    FileExistsError traceback; an unwritable place failed only after the results were written."""
    out = tmp_path / "w" / "o"
    out.mkdir(parents=True)
    (out / "afile").write_text("x")
    (out / "ro").mkdir()
    os.chmod(out / "ro", 0o500)
    if os.access(out / "ro", os.W_OK) and frames == "ro/fr":
        os.chmod(out / "ro", 0o700)
        pytest.skip("running as root: a read-only directory is writable")
    before = tree(tmp_path)
    p = cli("sweep", PLANAR, *SWEEP_ARGS, "--set", f"sweep.frames={frames}", "--out", out, cwd=tmp_path)
    os.chmod(out / "ro", 0o700)
    assert p.returncode == 2 and "sweep.frames" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert tree(tmp_path) == before


# -- 6. a lock on the output directory -------------------------------------------------------------
COMMANDS = {
    "solve": ["solve", str(LINE), "--no-plots"],
    "sweep": ["sweep", str(PLANAR), *SWEEP_ARGS],
    "atlas": ["atlas", str(ATLAS), *ATLAS_ARGS],
    "accuracy": ["accuracy", str(LINE), "--intervals", "4", "--degrees", "2", "--schemes", "radau"],
    "design": ["design", str(ROOT / "configs" / "design-bimetal-curvature.yaml"), "--no-plots"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_second_run_into_a_locked_out_exit_2(tmp_path, capsys, command):
    """Was: two runs into one --out could leave a mix of files from both."""
    out = tmp_path / "o"
    out.mkdir()
    fd = os.open(out / ".birod.lock", os.O_RDWR | os.O_CREAT)
    os.write(fd, b"4242\n")
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another run holds it
    try:
        assert main([*COMMANDS[command], "--out", str(out)]) == 2
    finally:
        os.close(fd)
    err = capsys.readouterr().err
    assert "another birod run (pid 4242)" in err and os.listdir(out) == [".birod.lock"]


def test_a_stale_lock_of_a_dead_process_is_taken_over(tmp_path):
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # its pid is now dead
    out = tmp_path / "o"
    out.mkdir()
    (out / ".birod.lock").write_text(f"{child.pid}\n")
    assert main(["solve", str(LINE), "--out", str(out), "--no-plots"]) == 0
    assert not (out / ".birod.lock").exists() and (out / "result.json").is_file()


# -- 7. a full disk: exit 3, a plain message, the previous result intact ---------------------------
def _enospc(*args, **kw):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_full_disk_during_solve_exit_3_previous_result_intact(tmp_path, capsys, monkeypatch):
    """Was: an ENOSPC traceback with exit 1 (the code of a solver failure)."""
    out = tmp_path / "o"
    assert main(["solve", str(LINE), "--out", str(out), "--no-plots"]) == 0
    before = tree(out)
    capsys.readouterr()
    monkeypatch.setattr(np, "savez", _enospc)
    assert main(["solve", str(LINE), "--out", str(out), "--no-plots", "--set", "growth.time=0.5"]) == 3
    err = capsys.readouterr().err
    assert "could not write the results" in err and "disk is full" in err
    assert tree(out) == before


def test_full_disk_during_sweep_exit_3(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(np, "savez", _enospc)
    assert main(["sweep", str(PLANAR), *SWEEP_ARGS, "--out", str(tmp_path / "o")]) == 3
    assert "could not write the results" in capsys.readouterr().err


# -- 8. checkpoints verified before resuming -------------------------------------------------------
@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    """A finished planar sweep (4 steps) and its table."""
    out = tmp_path_factory.mktemp("sweep") / "o"
    assert main(["sweep", str(PLANAR), *SWEEP_ARGS, "--out", str(out)]) == 0
    return out, table(out / "sweep.csv")


def _interrupted_copy(src: Path, dst: Path, keep: int) -> Path:
    """The directory a sweep killed after `keep` chunks leaves: those chunks and sweep.csv."""
    shutil.copytree(src, dst, symlinks=True)
    for name in ("sweep.done", "manifest.json", "steps.npz", "sweep.json", "bifurcation.png"):
        (dst / name).unlink(missing_ok=True)
    for p in sorted((dst / "steps").glob("*.npz"))[keep:]:
        p.unlink()
    return dst


@pytest.mark.parametrize("damage", ["empty", "garbled", "truncated", "edited"])
def test_damaged_sweep_chunk_is_recomputed(tmp_path, capsys, sweep_dir, damage):
    """Was: a garbled or empty steps/NNNNN.npz made --resume end in an EOFError or ValueError
    traceback; an edited value would have been trusted."""
    src, full = sweep_dir
    out = _interrupted_copy(src, tmp_path / "o", keep=3)
    chunk = out / "steps" / "00001.npz"
    data = chunk.read_bytes()
    if damage == "empty":
        chunk.write_bytes(b"")
    elif damage == "garbled":
        chunk.write_bytes(data[:100] + bytes(b ^ 0x5A for b in data[100:300]) + data[300:])
    elif damage == "truncated":
        chunk.write_bytes(data[: len(data) // 2])
    else:  # a valid npz whose recorded parameter was changed: only the checksum can tell
        with np.load(chunk) as z:
            arrays = {k: np.array(z[k]) for k in z.files}
        arrays["meta"] = np.array(str(arrays["meta"]).replace('"parameter": ', '"parameter": 123', 1))
        np.savez(chunk, **arrays)
    capsys.readouterr()
    assert main(["sweep", str(PLANAR), *SWEEP_ARGS, "--out", str(out), "--resume"]) == 0
    assert "failed their checksum and were recomputed" in capsys.readouterr().err
    assert table(out / "sweep.csv") == full  # the uninterrupted run's table, exactly


@pytest.fixture(scope="module")
def atlas_dirs(tmp_path_factory):
    """An uninterrupted atlas (9 points, 3 chains) and one cut after 4 points (the second chain
    holds a saved warm-start state)."""
    base = tmp_path_factory.mktemp("atlas")
    assert main(["atlas", str(ATLAS), *ATLAS_ARGS, "--out", str(base / "full")]) == 0
    cut_atlas(base / "cut")
    return table(base / "full" / "atlas.csv"), base / "cut"


def cut_atlas(out, at: int = 5):
    """The atlas of ATLAS_ARGS into `out`, interrupted (Ctrl-C) before its `at`-th solve."""
    from birod_ocp.atlas import run_atlas
    from birod_ocp.scene import load_scenes

    n = [0]

    def hook(values):
        n[0] += 1
        if n[0] == at:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_atlas(load_scenes(ATLAS)[0], grid=ATLAS_ARGS[1:3], quantities=ATLAS_ARGS[4].split(","),
                  out=out, hook=hook)


@pytest.mark.parametrize("damage", ["bare-number", "no-id", "edited-value", "state-without-newline",
                                    "truncated-atlas-json", "garbled-state"])
def test_damaged_atlas_records_are_recomputed(tmp_path, capsys, atlas_dirs, damage):
    """Was: a chain state without its newline, a points.jsonl line that is a bare number or
    lacks `id`, a truncated atlas.json: tracebacks; a value edited to 123 was in the table."""
    full, cut = atlas_dirs
    out = tmp_path / "o"
    shutil.copytree(cut, out)
    log = out / "points.jsonl"
    lines = log.read_text().splitlines()
    state = sorted((out / "chains").glob("*.state"))[0]
    if damage == "bare-number":
        log.write_text("\n".join(lines + ["123"]) + "\n")
    elif damage == "no-id":
        rec = json.loads(lines[1])
        del rec["id"]
        log.write_text("\n".join([lines[0], json.dumps(rec)] + lines[2:]) + "\n")
    elif damage == "edited-value":
        rec = json.loads(lines[1])
        rec["rows"][0]["end_angle"] = 123
        log.write_text("\n".join([lines[0], json.dumps(rec)] + lines[2:]) + "\n")
    elif damage == "state-without-newline":
        state.write_bytes(state.read_bytes().replace(b"\n", b"", 1))
    elif damage == "garbled-state":
        data = bytearray(state.read_bytes())
        data[-3] ^= 0xFF
        state.write_bytes(bytes(data))
    else:
        text = (out / "atlas.json").read_text()
        (out / "atlas.json").write_text(text[: len(text) // 2])
    capsys.readouterr()
    assert main(["atlas", str(ATLAS), *ATLAS_ARGS, "--out", str(out), "--resume"]) == 0
    assert "failed their checksum and were recomputed" in capsys.readouterr().err
    assert table(out / "atlas.csv") == full  # the uninterrupted run's table, warm starts included
