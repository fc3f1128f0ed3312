"""`birod atlas SCENE ...`: the CLI face of atlases (what a person sees is decided here).

    birod atlas SCENE --grid key=start:stop:n[:log] [--grid ...] | --sample lhs:N key=lo:hi[:log] ...
                [--seed S] [--quantities a,b] [--no-chain] [--workers N | --dask ADDRESS|local]
                [--force-workers] [--dask-timeout S] [--max-points N]
                [--start-method spawn|forkserver] [--time-limit S] [--branches one|all]
                [--set key.path=value ...] [--out DIR] [--resume [--retry-failed]] [--force]

Flags override the scene's `atlas:` block and are validated the same way; an error names the
flag (or atlas.<key> in the file) and the key path. Exit codes: 0 every point succeeded; 1 the
atlas is complete but some points failed (their rows say why); 2 bad input (nothing computed),
a locked DIR or a non-empty DIR that holds no atlas (`--force`); 3 the results could not be written.
"""
from __future__ import annotations

import sys
from pathlib import Path

from ..cli_common import report_written, reporter_of
from ..models.registry import ModelNotAvailable
from ..post.outdir import check_out_dir
from ..post.rundir import RunDir
from ..post.safewrite import writing
from ..words import plural
from .checkpoint import AtlasStore
from .engines import registry as engines

__all__ = ["cmd_atlas"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
FLAGS = {"grid": "--grid", "sample": "--sample", "seed": "--seed", "quantities": "--quantities",
         "chain": "--no-chain", "time_limit": "--time-limit", "workers": "--workers", "dask": "--dask",
         "start_method": "--start-method", "branches": "--branches", "stability": "--stability",
         "max_points": "--max-points", "force_workers": "--force-workers", "dask_timeout": "--dask-timeout"}
# the flags themselves: cli_commands.atlas_arguments (declared without importing this package)


class _Bar:
    """Progress by completed points: birod_ocp.progress.Progress when the package has it (a tqdm
    bar on a terminal, else a log line every 10 s: batch jobs), else a tqdm bar on a terminal."""

    def __init__(self, rep=None):
        self.p, self.rep = None, rep

    def __call__(self, done, total, row=None):
        if self.p is None:  # the first call: points still to compute
            self.p = self.rep.progress(total - done, "atlas", unit="point") if self.rep is not None else \
                _TqdmOnly(total - done, "atlas", unit="point")
            return
        self.p.update(str(row.get("status")) if row else "")

    def close(self):
        if self.p is not None:
            self.p.close()


class _TqdmOnly:
    def __init__(self, total, what, unit):
        self.bar = None
        if sys.stderr.isatty():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, file=sys.stderr, unit=unit, desc=what, dynamic_ncols=True)
            except ImportError:
                pass

    def update(self, text=""):
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(text)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def cmd_atlas(args) -> int:
    from ..errors import SceneError
    from ..scene import load_scenes
    from .api import resolve

    path = Path(args.scene)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such scene file")
    scenes = load_scenes(path, overrides=args.set)
    if len(scenes) > 1:
        raise SceneError(str(path), "", "one scene document for an atlas", f"{len(scenes)} documents")
    scene = scenes[0]
    named = {k: getattr(args, k) for k in FLAGS}
    if named["quantities"] is not None:
        named["quantities"] = [q for q in named["quantities"].split(",") if q]
    spec, params, rebuild = resolve(scene, named, source="<command line>", names=FLAGS)
    if args.retry_failed and not args.resume:
        raise SceneError("<command line>", "--retry-failed", "--resume with it (it redoes the failed points "
                         "of an existing atlas)", "no --resume")
    out = check_out_dir(args.out or spec.out or "birod-atlas", "--out")  # before any work, as solve/sweep
    with RunDir(out, "atlas", exclusive=True, force=getattr(args, "force", False), own=AtlasStore.recognizes,
                subdirs=("chains",), protect=[path]) as run:
        return _run(args, scene, spec, params, rebuild, out, run)


def _run(args, scene, spec, params, rebuild, out, run) -> int:
    from .checkpoint import CheckpointMismatch
    from .driver import Atlas
    from .engines import SchedulerUnavailable

    rep = reporter_of(args)
    bar = _Bar(rep)
    try:
        at = Atlas(scene, spec, params, rebuild, out=out, resume=args.resume, retry_failed=args.retry_failed,
                   progress=bar, engine=engines.name_for(spec))  # --workers / --dask: the engine's name
        res = at.run()
    except ModelNotAvailable as exc:
        print(f"birod: {scene.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CheckpointMismatch as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SchedulerUnavailable as exc:  # nothing computed, nothing written (issue 32)
        print(f"birod: --dask: {exc}; check the address (raise --dask-timeout for a slow network)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ImportError as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"\nbirod: interrupted; every finished point is in {out / 'points.jsonl'}: continue with --resume",
              file=sys.stderr)
        return EXIT_FAILED
    finally:
        bar.close()
    st = res.stats
    figure = None
    if scene.data["outputs"]["plots"] and not args.no_plots:
        from .plot import plot_atlas

        with writing(out):
            figure = plot_atlas(res.rows, spec, out / "atlas.png", scene=scene)
    how = "one NLP per worker, re-solved" if not rebuild else f"one per worker and value of {', '.join(rebuild)}"
    rep.say(f"{scene.name}: {plural(st['points'], 'point')} ({st['computed']} computed, {st['skipped']} from {out}), "
            f"{st['failed']} failed ({st['time_limit']} over the time limit); {plural(st['nlps_built'], 'NLP')} built "
            f"({how}); {st['engine']}, {st['wall_s']:.1f} s")
    if not st.get("parquet"):
        rep.say("no atlas.parquet: pip install \".[parquet]\" (atlas.csv holds the same table)")
    if st.get("records_failed"):
        rep.error(f"{plural(st['records_failed'], 'checkpoint record')} in {out} failed their checksum and were "
                  "recomputed")
    with writing(out):
        report_written(run, sorted(at.store.written) + ([Path(figure)] if figure else []), reporter=rep)
    return EXIT_OK if st["failed"] == 0 else EXIT_FAILED
