"""`birod sweep SCENE ...`: the CLI face of the sweep driver (what a person sees is decided here).

Flags become overrides of the scene's `sweep:` block (so a flag and a YAML key are validated the
same way, and a bad flag is reported like a bad `--set`). Exit codes: 0 the sweep reached its
end; 1 a step failed below the minimum step (where and what to try are printed; every accepted
step so far is in DIR and `--resume` continues); 2 bad input (nothing written), a DIR locked by
another run, or a non-empty DIR that holds no sweep (`--force` to write anyway); 3 the results
could not be written (post/safewrite.py).
"""
from __future__ import annotations

import sys
from pathlib import Path

from ..cli_common import report_written, reporter_of, scene_overrides
from ..models.registry import ModelNotAvailable
from ..post.outdir import check_out_dir
from ..post.writers import registry as writers
from ..post.rundir import RunDir
from ..post.safewrite import plain_name, writing
from ..words import at_accuracy, plural
from . import modes as sweep_modes
from .checkpoint import Store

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
    if getattr(args, "deflation", None) is not None:
        out.append(f"sweep.deflation={args.deflation}")
    return out  # --frames is a path, passed as a keyword (never parsed as YAML: '#', ': ' are names)


FLAGS = {"over": "--over", "from": "--from", "to": "--to", "steps": "--steps", "milestones": "--milestones",
         "method": "--method", "quantity": "--quantity", "max_step": "--max-step", "min_step": "--min-step",
         "switch_branches": "--switch-branches", "frames": "--frames", "deflation": "--deflation"}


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

    if exc.source == "<sweep() arguments>" and exc.keypath == "frames" and getattr(args, "frames", None):
        return SceneError("argument --frames", "sweep.frames", exc.expected, exc.found, hint=exc.hint)
    key = exc.keypath.split(".", 1)[1].split("[")[0] if exc.keypath.startswith("sweep.") else None
    given = {f"sweep.{k}" for k in FLAGS} & {o.split("=", 1)[0] for o in flag_overrides(args)}
    if key in FLAGS and exc.source == "<--set>" and f"sweep.{key}" in given:
        return SceneError(f"argument {FLAGS[key]}", exc.keypath, exc.expected, exc.found, hint=exc.hint)
    return exc


def _frames(s, args, out: Path, scene):
    """The frames directory, checked as a path before any work: --frames anywhere the user can
    write (relative to the working directory); the scene's sweep.frames only inside --out (a
    relative name, no '..', no link: a scene file cannot make the sweep write elsewhere).
    Returns its path relative to --out if inside (for the link check), else None."""
    if s.frames is None:
        return None
    if getattr(args, "frames", None):
        check_out_dir(s.frames, "--frames")
        try:
            return Path(s.frames).absolute().relative_to(out.absolute()).as_posix()
        except ValueError:
            return None
    try:
        rel = Path(s.frames).absolute().relative_to(out.absolute()).as_posix()
    except ValueError:
        rel = None
    if rel is None or plain_name(out, rel) is None:
        raise scene.error("sweep.frames", "a relative directory inside --out (no absolute path, no '..', no "
                          "'~', no symbolic link; --frames DIR writes anywhere)", repr(s.spec.frames))
    check_out_dir(s.frames, "sweep.frames")
    return rel


def _cmd_sweep(args) -> int:
    from ..errors import SceneError
    from ..scene import load_scenes
    from .api import sweep

    try:
        formats = writers.parse_formats(",".join(args.format)) if args.format else None
    except ValueError as exc:  # before any work (exit 2)
        print(f"birod: argument --format: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    path = Path(args.scene)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: " + ("a directory, expected a scene YAML file" if path.is_dir()
                                               else "no such scene file"))
    scenes = load_scenes(path, overrides=scene_overrides(args) + flag_overrides(args))  # --no-plots: outputs.plots
    if len(scenes) > 1:
        raise SceneError(str(path), "", "one scene document for a sweep", f"{len(scenes)} documents")
    scene = scenes[0]
    out = check_out_dir(args.out)  # before any work (issue 17)
    why = None if getattr(args, "modes", None) is None else sweep_modes.refusal(scene, args.modes)
    if why:  # --modes K (sweep/modes.py): before any work
        print(f"birod: {why}", file=sys.stderr)
        return EXIT_BAD_INPUT
    keys = {"frames": str(Path(args.frames).absolute())} if getattr(args, "frames", None) else {}
    try:
        s = sweep(scene, checkpoint=out, resume=args.resume, **keys)
    except ModelNotAvailable as exc:
        print(f"birod: {scene.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if getattr(args, "modes", None) is not None:  # what birod modes checks too, on the sweep's problem
        why = sweep_modes.refusal(scene, args.modes, s.path.problem_at(s.spec.start))
        if why:
            print(f"birod: {why}", file=sys.stderr)
            return EXIT_BAD_INPUT
    frames_rel = _frames(s, args, out, scene)
    subdirs = ["steps", "vtk", "csv"] + ([frames_rel] if frames_rel else [])
    with RunDir(out, "sweep", exclusive=True, force=getattr(args, "force", False), own=Store.recognizes,
                subdirs=subdirs, protect=[path]) as run:
        return _run(s, scene, out, args, run, formats)


def _run(s, scene, out, args, run, formats) -> int:
    from .checkpoint import CheckpointMismatch

    spec, rep = s.spec, reporter_of(args)
    bar = rep.progress(None, "sweep", unit="step")  # the step count is not known in advance (steps adapt)
    modes = []  # --modes K: a row per step (sweep/modes.py)
    try:
        for step in s:
            if getattr(args, "modes", None):
                modes.append(sweep_modes.step_modes(step, args.modes))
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
    if s.store.failed or s.store.discarded:
        print(f"birod: {plural(s.store.failed, 'checkpoint record')} in {out / 'steps'} failed their checksum and were "
              f"recomputed" + (f" (with the {s.store.discarded} after them)" if s.store.discarded else ""),
              file=sys.stderr)
    accuracy = located_accuracy(s)
    for ev in res.events:
        rep.say(event_line(ev, spec.over, accuracy))
    rep.say(f"{scene.name}: {res.status}: {res.message} ({plural(len(res.steps), 'step')}, {res.wall_s:.1f} s)")
    if not res.success:
        print(f"birod: {scene.name}: sweep stopped: {res.message}", file=sys.stderr)
        if res.steps:
            print(f"birod: the {len(res.steps)} accepted steps are in {out}; after changing the settings "
                  "rerun without --resume (or with --resume if nothing changed)", file=sys.stderr)
    files = sorted(s.store.written) + s.frame_paths
    if getattr(args, "modes", None):
        with writing(out):
            plots = scene.data["outputs"]["plots"] and not getattr(args, "no_plots", False)
            files += sweep_modes.write_sweep_modes(out, modes, spec.over, plots=plots)
    with writing(out):
        _exports(out, scene, res, formats, getattr(args, "animate", False), files, run, rep)
    return EXIT_OK if res.success else EXIT_FAILED


def located_accuracy(s) -> float | None:
    """The accuracy of a located event's parameter value: the event solver's bracket,
    locate_tol x the sweep's span (continuation/natural.py, pseudo.py: both locate to
    StepControl.locate_tol in units of the span)."""
    ctl = getattr(getattr(s, "walk", None), "control", None)
    span = abs(float(s.spec.stop) - float(s.spec.start))
    return None if ctl is None or not span else ctl.locate_tol * span


def event_line(ev: dict, over: str, accuracy: float | None) -> str:
    """'branch_point at growth.time = 3.2569690 (located to 6e-07; branch 0, step 7)': the value to
    the digits its location holds (cli_common.at_accuracy); an event that was not located (a
    failed branch switch) to 6 digits."""
    mult = f" of multiplicity {ev['multiplicity']}" if ev.get("multiplicity", 1) > 1 else ""
    located = ev["type"] in ("branch_point", "fold") and accuracy is not None
    value = at_accuracy(ev["parameter"], accuracy if located else None)
    where = f"located to {accuracy:.0e}; " if located else ""
    step = f", step {ev['step']}" if ev.get("step") is not None else ""
    return f"{ev['type']}{mult} at {over} = {value} ({where}branch {ev['branch']}{step})"


def _exports(out: Path, scene, res, formats, animate: bool, files: list, run, rep) -> None:
    """VTK (vtk/step-NNNNN.vtu + sweep.pvd) / CSV per accepted step (post/writers/), the manifest
    and the list of every file written (default formats npz,vtk: steps.npz is always written)."""
    from ..post.output import write_sweep_exports

    formats = formats or ("npz", "vtk")
    files = files + write_sweep_exports(out, scene, res.steps, formats)
    if animate:
        from ..post.animate import animate_sweep, animated

        gif = animate_sweep(out, scene, res.steps, label=res.spec.over) if animated(scene) else None
        files += [gif] if gif is not None else []
        if animated(scene) and gif is None:
            rep.error(f"{scene.name}: no step of branch 0 to animate")
        elif not animated(scene):
            rep.error(f"--animate: a {scene.model} birod has no shape to draw (planar or spatial only)")
    frames = getattr(res.spec, "frames", None)
    inside = [f for f in files if _inside(f, out)]
    report_written(run, sorted({Path(f) for f in inside}), reporter=rep)
    outside = [f for f in files if not _inside(f, out)]
    if outside:  # --frames DIR outside --out: not in the manifest (it lists --out only)
        rep.say(f"wrote {plural(len(outside), 'frame')} in {frames}/")
    elif frames:
        rep.say(f"frames: {frames}")


def _inside(path, out: Path) -> bool:
    try:
        Path(path).absolute().relative_to(out.absolute())
        return True
    except ValueError:
        return False
