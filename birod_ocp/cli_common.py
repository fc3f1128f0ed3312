"""What every `birod` subcommand shares (cli.py and the subcommands' modules, so that they do
not import each other): the shared options (one declaration each: --set, --out, --no-plots,
--format, -q/-v), loading the scenes of the command line, the per-run Reporter (what a person
sees, each note once) and the summary of the files written (plurals and numbers: words.py).

A new subcommand that writes results declares its options with

    add_scene_options(p)                       # SCENE and --set
    add_output_options(p, out="birod-modes")   # --out, --no-plots, --format, -q/-v

and prints through `reporter_of(args)` (docs/guide/cli.md; tests/test_cli_grammar.py checks
every parser of cli_commands.COMMANDS against these declarations).
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
from collections import Counter
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

from .progress import Progress
from .words import plural

__all__ = ["default_scene_text", "load_args_scenes", "report_written", "EXIT_OK", "EXIT_SOLVE_FAILED",
           "EXIT_BAD_INPUT", "EXIT_WRITE_FAILED", "add_cache_option", "cache_setting", "add_scene_options",
           "add_output_options", "add_verbosity_options", "SHARED_HELP", "Reporter",
           "reporter_of", "written_summary", "NOTES", "formats", "out_help", "scene_overrides"]

# the exit codes of every command: 0 success, 1 a solve failed (message and advice printed), 2 bad
# input (nothing written), 3 the results could not be written (the files already in place are kept)
EXIT_OK, EXIT_SOLVE_FAILED, EXIT_BAD_INPUT, EXIT_WRITE_FAILED = 0, 1, 2, 3

# the help of each shared option, the same on every subcommand (tests/test_cli_grammar.py)
SHARED_HELP = {
    "--set": "override a scene value (validated like the file); repeatable",
    "--no-plots": "skip the PNG figures (as outputs.plots: false, for this run)",
    "--format": "solution exports, comma-separated: npz, csv, vtk, any registered writer, or all "
                "(default: solve writes all: solution.npz, solution.csv with units in its header, solution.vtu; "
                "sweep writes npz,vtk: steps.npz, which it always writes, and vtk/step-NNNNN.vtu with sweep.pvd "
                "for ParaView; csv adds csv/step-NNNNN.csv; design writes all, fit npz; modes writes npz,vtk: "
                "modes.npz and a ParaView series per mode)",
    "--verbose": "log progress and details (INFO)",
    "--quiet": "print errors only: no summary or progress lines, no warnings (the exit code and "
               "manifest.json tell the outcome)",
}


def out_help(default: str) -> str:
    """The --out help naming the command's default directory."""
    return f"output directory, created if needed; the command writes only below it (default {default})"


def default_scene_text() -> str:
    return resources.files("birod_ocp").joinpath("data/default.yaml").read_text()


# -- the shared options ------------------------------------------------------------------------------
def formats(text: str) -> tuple:
    """'npz,CSV' -> ('npz', 'csv'): the names only; the command checks them against the writers'
    registry (post/writers/registry.parse_formats), which a contributor's writer joins."""
    items = tuple(dict.fromkeys(t.strip().lower() for t in str(text).split(",") if t.strip()))
    if not items:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of export formats (or all), found {text!r}")
    return items


def add_scene_options(p, optional: bool = False, scene_help: str = "scene YAML file") -> None:
    """SCENE (optional: the embedded default scene when absent) and --set KEY.PATH=VALUE."""
    p.add_argument("scene", nargs="?" if optional else None, help=scene_help)
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help=SHARED_HELP["--set"])


def add_output_options(p, out: str | None, out_default_text: str | None = None, plots: bool = True,
                       exports: bool = True) -> None:
    """--out DIR (default `out`; `out_default_text` when the default is decided later, e.g. by the
    scene), --no-plots (plots: the command draws figures), --format LIST (exports: the command
    writes a solution's exports) and -q/-v, each declared once here."""
    p.add_argument("--out", default=out, metavar="DIR", help=out_help(out_default_text or f"./{out}"))
    if plots:
        p.add_argument("--no-plots", dest="no_plots", action="store_true", help=SHARED_HELP["--no-plots"])
    if exports:
        p.add_argument("--format", type=formats, default=None, metavar="LIST", help=SHARED_HELP["--format"])
    add_verbosity_options(p)


def add_verbosity_options(p, default=argparse.SUPPRESS) -> None:
    """-v/--verbose and -q/--quiet (dest 'verbosity': 1 / -1). On a subcommand the default is
    SUPPRESS, so `birod -v solve` (the top-level flag) is not reset by the subcommand's parser."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1, default=default,
                   help=SHARED_HELP["--verbose"])
    g.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1, default=default,
                   help=SHARED_HELP["--quiet"])


def add_cache_option(parser) -> None:
    """--no-cache on a subcommand that builds NLPs (solve, sweep, design, atlas)."""
    parser.add_argument("--no-cache", dest="no_cache", action="store_true",
                        help="build every NLP from scratch, neither reading nor writing the structure cache "
                        "(as BIROD_CACHE=off)")


def scene_overrides(args) -> list:
    """args.set, and outputs.plots=false with --no-plots: for a command that reads outputs.plots
    from the scene (sweep) and writes no scene.yaml back."""
    return list(getattr(args, "set", None) or []) + (["outputs.plots=false"] if getattr(args, "no_plots", False)
                                                     else [])


@contextmanager
def cache_setting(args):
    """With --no-cache: BIROD_CACHE=off while the command runs (worker processes it starts inherit
    it; colloc/cache.py reads it), the previous value restored after."""
    if not getattr(args, "no_cache", False):
        yield
        return
    old = os.environ.get("BIROD_CACHE")
    os.environ["BIROD_CACHE"] = "off"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("BIROD_CACHE", None)
        else:
            os.environ["BIROD_CACHE"] = old


def load_args_scenes(args):
    """The scenes of args.scene (the embedded default scene if None) with args.set applied
    (--no-plots is the command's: the scene.yaml written keeps the file's outputs.plots)."""
    from .scene import load_scene_text, load_scenes

    overrides = list(args.set)
    if args.scene is None:
        return load_scene_text(default_scene_text(), source="<default scene>", overrides=overrides)
    path = Path(args.scene)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: " + ("a directory, expected a scene YAML file" if path.is_dir()
                                               else "no such scene file"))
    return load_scenes(path, overrides=overrides)


# -- what a person sees: one Reporter per run ------------------------------------------------------
# notes that explain a library warning to the user, by the warning's first words (said once per run)
NOTES = {
    "stability not assessed: the configuration's ODEs depend on stress unknowns": (
        "the model's kinematic equations use the stress unknowns (its law is solved for the strains), so the "
        "energy test of stability (the second variation on the configuration) does not apply. The equilibrium "
        "is solved and checked as usual; only whether it is stable is unknown (result.json: stability.index "
        "null). Set solve.stability: off to skip the check."),
}


class Reporter(logging.Filter):
    """What one run shows a person: `say` (stdout, not with -q), `error` (stderr, always), `note`
    (stderr, each distinct text once). As a logging filter (cli.main attaches it to the run's
    handler) it lets each distinct warning through once and adds its NOTES explanation; later
    copies are counted in `repeats`; other libraries' warnings are shown with -v only. Made per
    run (cli.main), never module state."""

    def __init__(self, verbosity: int = 0, out=None, err=None):
        super().__init__()
        self.verbosity = int(verbosity or 0)
        self._out, self._err = out, err
        self.seen: set = set()
        self.repeats: Counter = Counter()

    @property
    def quiet(self) -> bool:
        return self.verbosity < 0

    def say(self, text: str = "") -> None:
        if not self.quiet:
            print(text, file=self._out or sys.stdout, flush=True)

    def error(self, text: str) -> None:
        print(text if text.startswith("birod:") else f"birod: {text}", file=self._err or sys.stderr, flush=True)

    def progress(self, total, what: str, unit: str = "step"):
        """A Progress (progress.py: a bar on a terminal, else a line every 10 s); silent with -q."""
        return _Silent() if self.quiet else Progress(total, what, unit=unit)

    def first_time(self, text: str) -> bool:
        """True the first time this run meets `text` (then remembered)."""
        if text in self.seen:
            self.repeats[text] += 1
            return False
        self.seen.add(text)
        return True

    def note(self, text: str) -> None:
        """A warning for the person, once per run, with its explanation (NOTES) if it has one."""
        if self.quiet or not self.first_time(text):
            return
        print(f"birod: {self._explained(text)}", file=self._err or sys.stderr, flush=True)

    @staticmethod
    def _explained(text: str) -> str:
        why = next((w for key, w in NOTES.items() if text.startswith(key)), None)
        return f"{text}\n  what it means: {why}" if why else text

    def filter(self, record: logging.LogRecord) -> bool:
        if not record.name.startswith("birod_ocp") and record.levelno < logging.ERROR and self.verbosity < 1:
            return False  # another library's warnings (matplotlib's layout notes, ...): with -v only
        if record.levelno < logging.WARNING:
            return True
        text = record.getMessage()
        if not self.first_time(text):
            return False
        record.msg, record.args = self._explained(text), None
        return True


class _Silent:
    """The progress of a -q run: nothing shown."""

    def update(self, text: str = "") -> None:
        pass

    def close(self) -> None:
        pass


def reporter_of(args) -> Reporter:
    """The run's Reporter (cli.main passes it as args.reporter), or a new one for a runner called
    without cli.main (tests, scripts), at args.verbosity."""
    rep = getattr(args, "reporter", None)
    return rep if rep is not None else Reporter(getattr(args, "verbosity", 0))


# -- the files written ---------------------------------------------------------------------------------
def written_summary(paths, root) -> str:
    """'result.json, scene.yaml, 4 .png; 39 .vtu + 1 .pvd in vtk/': the files of `root` by name
    (a kind of more than NAMED files counted by its suffix); below root, per top-level
    subdirectory, the files counted by suffix ('70 files in branches/ (10 directories)' style:
    '20 .npz + 20 .png + ... in branches/, 10 directories')."""
    root = Path(os.path.abspath(root))
    top: list = []
    below: dict = {}
    for p in paths:
        p = Path(os.path.abspath(p))  # a relative --out and the absolute paths of a store compare alike
        try:
            rel = p.relative_to(root).parts
        except ValueError:
            rel = (str(p.parent), p.name)
        if len(rel) == 1:
            top.append(p.name)
        else:
            below.setdefault(rel[0], []).append(rel)
    kinds = Counter(Path(n).suffix or n for n in top)
    named = sorted(n for n in top if kinds[Path(n).suffix or n] <= NAMED)
    parts = [", ".join(named + [f"{c} {k}" for k, c in sorted(kinds.items()) if c > NAMED])] if top else []
    for d in sorted(below):
        count = Counter(Path(r[-1]).suffix or r[-1] for r in below[d])
        subdirs = {r[1] for r in below[d] if len(r) > 2}
        text = " + ".join(f"{c} {k}" for k, c in sorted(count.items(), key=lambda kc: (-kc[1], kc[0])))
        parts.append(f"{text} in {d}/" + (f" ({plural(len(subdirs), 'directory', 'directories')})" if subdirs else ""))
    return "; ".join(parts)


NAMED = 3  # files of one kind in the output directory listed by name (more: counted)


def report_written(run, written, target=None, reporter: Reporter | None = None) -> None:
    """manifest.json of `target` (default the run's directory), the stale files of the run's
    kind removed (post/rundir.py, post/manifest.py), then one summary line (written_summary);
    manifest.json lists every file."""
    target = Path(target) if target is not None else run.path
    rep = reporter or Reporter()
    removed = run.finalize(written, target)
    if removed:
        rep.say(f"removed stale files of the last run in {target}/ ({plural(len(removed), 'file')}: "
                f"{written_summary(removed, target)})")
    files = sorted({Path(p) for p in written} | {target / "manifest.json"})
    rep.say(f"wrote {plural(len(files), 'file')} in {target}/: {written_summary(files, target)}. "
            f"Every file, with its size and sha256, is listed in {target / 'manifest.json'}")
