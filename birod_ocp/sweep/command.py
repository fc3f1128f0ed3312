"""`birod sweep SCENE ...`: the CLI face of the sweep driver (what a person sees is decided here).

Flags become overrides of the scene's `sweep:` block (so a flag and a YAML key are validated the
same way, and a bad flag is reported like a bad `--set`). Exit codes: 0 the sweep reached its
end; 1 a step failed below the minimum step (where and what to try are printed; every accepted
step so far is in DIR and `--resume` continues); 2 bad input (nothing written).
"""
from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["cmd_sweep", "flag_overrides"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def flag_overrides(args) -> list:
    """--over/--from/--to/--steps/--milestones/... -> ['sweep.over=growth.time', ...]."""
    out = []
    for flag, key in (("over", "over"), ("start", "from"), ("stop", "to"), ("method", "method"),
                      ("quantity", "quantity"), ("max_step", "max_step"), ("min_step", "min_step")):
        v = getattr(args, flag, None)
        if v is not None:
            out.append(f"sweep.{key}={v}")
    if args.steps is not None:
        out += [f"sweep.steps={args.steps}", "sweep.milestones=null"]
    if args.milestones is not None:
        out += [f"sweep.milestones=[{args.milestones}]", "sweep.steps=null"]
    if args.switch_branches is not None:
        out.append(f"sweep.switch_branches={args.switch_branches}")
    if getattr(args, "frames", None):
        out.append(f"sweep.frames={Path(args.frames).resolve()}")  # relative to the working directory
    return out


def _progress(total, what: str = "sweep"):
    """A tqdm bar on stderr when it is a terminal, else a log line every 10 s (progress.py)."""
    from ..progress import Progress

    return Progress(total, what, unit="step")


FLAGS = {"over": "--over", "from": "--from", "to": "--to", "steps": "--steps", "milestones": "--milestones",
         "method": "--method", "quantity": "--quantity", "max_step": "--max-step", "min_step": "--min-step",
         "switch_branches": "--switch-branches", "frames": "--frames"}


def cmd_sweep(args) -> int:
    """The sweep command; an error in a value that came from a flag names the flag (exit 2)."""
    from ..errors import SceneError

    try:
        return _cmd_sweep(args)
    except SceneError as exc:
        raise flag_error(exc, args) from None


def flag_error(exc, args):
    """A SceneError at sweep.<key> whose value came from a flag, relabelled with that flag."""
    from ..errors import SceneError

    key = exc.keypath.split(".", 1)[1].split("[")[0] if exc.keypath.startswith("sweep.") else None
    given = {f"sweep.{k}" for k in FLAGS} & {o.split("=", 1)[0] for o in flag_overrides(args)}
    if key in FLAGS and exc.source == "<--set>" and f"sweep.{key}" in given:
        return SceneError(f"argument {FLAGS[key]}", exc.keypath, exc.expected, exc.found, hint=exc.hint)
    return exc


def _cmd_sweep(args) -> int:
    from ..errors import SceneError
    from ..problem import ModelNotAvailable
    from ..scene import load_scenes
    from .checkpoint import CheckpointMismatch
    from .api import sweep
    from ..post.outdir import check_out_dir

    path = Path(args.scene)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: " + ("a directory, expected a scene YAML file" if path.is_dir()
                                               else "no such scene file"))
    scenes = load_scenes(path, overrides=list(args.set) + flag_overrides(args))
    if len(scenes) > 1:
        raise SceneError(str(path), "", "one scene document for a sweep", f"{len(scenes)} documents")
    scene = scenes[0]
    out = check_out_dir(args.out)  # before any work (issue 17)
    if getattr(args, "frames", None):
        check_out_dir(args.frames, "--frames")
    try:
        s = sweep(scene, checkpoint=out, resume=args.resume)
    except ModelNotAvailable as exc:
        print(f"birod: {scene.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    spec = s.spec
    bar = _progress(None)  # the step count is not known in advance (steps adapt)
    try:
        for step in s:
            if bar is not None:
                bar.update(f"{spec.over}={step.parameter:.6g} branch {step.branch} it {step.iterations}")
    except CheckpointMismatch as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"\nbirod: interrupted after {len(s.steps)} steps; every accepted step is in {out}: "
              "continue with --resume", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if bar is not None:
            bar.close()
    res = s.result
    for ev in res.events:
        mult = f" of multiplicity {ev['multiplicity']}" if ev.get("multiplicity", 1) > 1 else ""
        print(f"{ev['type']}{mult} at {spec.over} = {ev['parameter']:.10g} (branch {ev['branch']}, step {ev.get('step')})")
    print(f"{scene.name}: {res.status}: {res.message} ({len(res.steps)} steps, {res.wall_s:.1f} s)")
    if not res.success:
        print(f"birod: {scene.name}: sweep stopped: {res.message}", file=sys.stderr)
        if res.steps:
            print(f"birod: the {len(res.steps)} accepted steps are in {out}; after changing the settings "
                  "rerun without --resume (or with --resume if nothing changed)", file=sys.stderr)
    _exports(out, scene, res, getattr(args, "format", None), getattr(args, "animate", False))
    return EXIT_OK if res.success else EXIT_FAILED


def _exports(out: Path, scene, res, formats, animate: bool = False) -> None:
    """VTK (vtk/step-NNNNN.vtu + sweep.pvd) / CSV per accepted step (post/export.py), the manifest
    and the list of every file written (default formats npz,vtk: steps.npz is always written)."""
    from ..cli_common import report_written as _report_written
    from ..post.export import write_sweep_exports

    formats = formats or ("npz", "vtk")
    write_sweep_exports(out, scene, res.steps, formats)
    if animate:
        from ..post.animate import animate_sweep, animated

        if animated(scene) and animate_sweep(out, scene, res.steps, label=res.spec.over) is None:
            print(f"birod: {scene.name}: no step of branch 0 to animate", file=sys.stderr)
        elif not animated(scene):
            print(f"birod: --animate: a {scene.model} birod has no shape to draw (planar or spatial only)",
                  file=sys.stderr)
    files = [p for p in out.glob("*") if p.is_file() and p.name != "manifest.json" and not p.name.startswith(".")]
    for sub in ("steps", "vtk", "csv"):
        files += sorted((out / sub).glob("*")) if (out / sub).is_dir() else []
    frames = getattr(res.spec, "frames", None)
    _report_written(out, sorted(files), kind="sweep")
    if frames:
        print(f"frames: {frames}")
