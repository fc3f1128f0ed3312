"""`birod` command line: the parser of every subcommand (cli_commands.COMMANDS) and the one
place that turns errors into exit codes; each subcommand runs from its own module
(commands/solve.py, commands/accuracy.py, commands/validate.py, sweep/, atlas/, design/).

Exit codes: 0 success, 1 solver failure (message and advice printed), 2 bad input (nothing written),
3 the results could not be written (disk full, I/O error: the files already in place are kept).
The shared options (--set, --out, --no-plots, --format, -q/-v) are declared once, in cli_common;
docs/guide/cli.md describes the grammar.
"""
from __future__ import annotations

import argparse
import logging
import sys
from contextlib import contextmanager
from importlib import metadata

from . import __version__, threads
from .cli_commands import COMMANDS, command
from .cli_common import (EXIT_BAD_INPUT, EXIT_WRITE_FAILED, Reporter, add_verbosity_options, cache_setting,
                         default_scene_text)
from .errors import SceneError
from .post.outdir import OutDirError
from .post.safewrite import WriteFailed

__all__ = ["main", "default_scene_text"]


def build_parser() -> argparse.ArgumentParser:
    """Every subcommand of cli_commands.COMMANDS, declared without importing its module."""
    ap = argparse.ArgumentParser(prog="birod", description="Growing birods as collocation NLPs (IPOPT).")
    add_verbosity_options(ap, default=0)  # also on every subcommand: `birod -v solve` = `birod solve -v`
    ap.add_argument("--version", action="version", version=_version(), help="print the version and exit")
    sub = ap.add_subparsers(dest="command", required=True)
    for c in COMMANDS:
        c.add_arguments(sub.add_parser(c.name, help=c.help))
    return ap


def _version() -> str:
    """From the installed packages' metadata: printing the version imports no CasADi."""
    try:
        casadi = metadata.version("casadi")
    except metadata.PackageNotFoundError:
        return f"birod {__version__}"
    return f"birod {__version__} (casadi {casadi}, Python {sys.version.split()[0]})"


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse printed the option's error (exit 2) or --help/--version (0)
        return int(exc.code or 0)
    reporter = Reporter(args.verbosity)  # this run's: each warning once, -q silences all but errors
    args = argparse.Namespace(**vars(args), reporter=reporter)
    with _logging(reporter):
        return _run(args)


@contextmanager
def _logging(reporter: Reporter):
    """The run's log handler on stderr (INFO with -v, ERROR with -q, else WARNING), filtered by
    the run's Reporter; removed (and the root level restored) when the run ends."""
    root = logging.getLogger()
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler.addFilter(reporter)
    level = {1: logging.INFO, -1: logging.ERROR}.get(reporter.verbosity, logging.WARNING)
    old = root.level
    root.addHandler(handler)
    root.setLevel(level)
    try:
        yield
    finally:
        root.removeHandler(handler)
        root.setLevel(old)


def _run(args) -> int:
    try:
        threads.check_env()  # a malformed BIROD_THREADS fails here, before anything is written
    except threads.ThreadsError as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        with cache_setting(args):  # --no-cache: BIROD_CACHE=off while the command runs
            return command(args.command).runner()(args)  # the chosen command's module, imported now
    except (SceneError, OutDirError) as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except WriteFailed as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except (FileNotFoundError, IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
