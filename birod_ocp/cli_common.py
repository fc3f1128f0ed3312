"""What every `birod` subcommand shares (cli.py and the subcommands' modules, so that they do
not import each other): loading the scenes of the command line, and reporting the files written."""
from __future__ import annotations

import os
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

__all__ = ["default_scene_text", "load_args_scenes", "report_written", "EXIT_OK", "EXIT_SOLVE_FAILED",
           "EXIT_BAD_INPUT", "EXIT_WRITE_FAILED",
           "add_cache_option", "cache_setting"]

# the exit codes of every command: 0 success, 1 a solve failed (message and advice printed), 2 bad
# input (nothing written), 3 the results could not be written (the files already in place are kept)
EXIT_OK, EXIT_SOLVE_FAILED, EXIT_BAD_INPUT, EXIT_WRITE_FAILED = 0, 1, 2, 3


def default_scene_text() -> str:
    return resources.files("birod_ocp").joinpath("data/default.yaml").read_text()


def add_cache_option(parser) -> None:
    """--no-cache on a subcommand that builds NLPs (solve, sweep, design, atlas)."""
    parser.add_argument("--no-cache", dest="no_cache", action="store_true",
                        help="build every NLP from scratch, neither reading nor writing the structure cache "
                        "(as BIROD_CACHE=off)")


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
    """The scenes of args.scene (the embedded default scene if None) with args.set applied."""
    from .scene import load_scene_text, load_scenes

    if args.scene is None:
        return load_scene_text(default_scene_text(), source="<default scene>", overrides=args.set)
    path = Path(args.scene)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: " + ("a directory, expected a scene YAML file" if path.is_dir()
                                               else "no such scene file"))
    return load_scenes(path, overrides=args.set)


def report_written(run, written, target=None) -> None:
    """manifest.json of `target` (default the run's directory), the stale files of the run's
    kind removed (post/rundir.py, post/manifest.py), every file listed."""
    target = Path(target) if target is not None else run.path
    removed = run.finalize(written, target)
    for p in removed:
        print(f"removed stale {p}")
    groups: dict = {}
    for p in list(written) + [Path(target) / "manifest.json"]:
        groups.setdefault(str(Path(p).parent), []).append(Path(p).name)
    print(f"wrote {len(written) + 1} files:")
    for d in sorted(groups):
        print(f"  {d}/: {', '.join(sorted(groups[d]))}")
