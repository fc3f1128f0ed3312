"""The sweep driver (`Sweep`, made by api.sweep): continuation of any Problem over one parameter,
independent of the physics.

`over` is an NLP parameter (the Problem is built once: natural or arclength) or any numeric scene
value (the Problem is rebuilt per step with `scene.with_overrides` and warm-started: natural
continuation only). Branch points are detected when the equilibrium system is square; with
switch_branches both new branches of every (or of the first N) branch point(s) of branch 0 are
followed (by arclength) after branch 0 ends. Every accepted step is persisted (checkpoint.py)
before it is reported, and drawn into the frames directory if one is asked for (frames.py).
"""
from __future__ import annotations

import logging
import time

import numpy as np

from ..colloc.transcription import Transcription
from ..continuation import registry as steppers
from ..continuation.control import Accepted, BranchStart, Cursor, StepControl
from ..continuation.crossings import stability_of
from ..continuation.path import ParameterPath, ScenePath
from ..continuation.pseudo import switch_branch
from ..continuation.stepper import Walk
from ..errors import describe, did_you_mean, top_section
from ..post.safewrite import writing
from ..problem import Problem
from ..scene.parameters import SETTINGS, TIME, canonical, get_value, is_nlp_parameter
from .checkpoint import Store
from .frames import frames_dir, shaped_models, write_frame
from .plot import plot_bifurcation
from .records import Step, SweepResult, columns, flatten
from .spec import digest

__all__ = ["Sweep", "DOMAIN_EDGE"]
log = logging.getLogger(__name__)
# a quantity that must stay positive (a growth stretch, a stiffness, the distance) fallen to this
# fraction of its value at the sweep's start: the path has reached the edge of the scene's domain
# (e.g. gamma = (1 - t)^2 near t = 1), where the equations lose their meaning; the sweep stops
DOMAIN_EDGE = 1e-6


class Sweep:
    def __init__(self, scene, problem, spec, fail, *, callback, checkpoint, resume, detect, samples, max_steps,
                 control):
        self.scene, self.spec, self.fail = scene, spec, fail
        self.callback, self.checkpoint, self.resume, self.max_steps = callback, checkpoint, resume, max_steps
        self._built0 = Transcription.built
        over = spec.over
        name = canonical(over)
        if top_section(name) in SETTINGS:
            fail("over", "a value of the physics: an NLP parameter (growth.time, a parameters: symbol, a "
                 "stiffness, a load...) or a numeric scene value such as rods.minus.length",
                 f"{over!r}: a setting of the solve, not physics (to compare meshes or tolerances use "
                 "birod accuracy, or an atlas, which rebuilds per value)")
        as_parameter = is_nlp_parameter(scene, name)
        if problem is None:  # built at the sweep's start value: its guess and scales are the start's
            base = scene.with_values({name: spec.start}) if as_parameter else scene
            problem = Problem(base, parameters=[name] if as_parameter and name != TIME else ())
        elif as_parameter and name != TIME and name not in problem.parameter_names:
            ps = problem.problem_spec
            problem = Problem(problem.scene, mesh=ps.mesh, parameters=ps.parameters + (name,), local=dict(ps.local))
        stepper = steppers.stepper(spec.method)
        if name in problem.parameter_names:
            for lam in (spec.start, spec.stop):
                problem.check_values({name: lam})  # raises a located SceneError if invalid
            self.path = ParameterPath(problem, name, over)
        else:
            if stepper.needs_parameter:
                fail("method", f"natural ({spec.method} needs an NLP parameter such as growth.time; "
                     f"'{over}' is a scene value, rebuilt per step)", repr(spec.method))
            v = get_value(scene.raw, over)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float, str))):
                fail("over", "a numeric scene value or an NLP parameter "
                     f"({', '.join(problem.parameter_names) or 'none'})", f"{over} = {describe(v)}")
            for lam in (spec.start, spec.stop):
                scene.with_values({over: lam})  # raises a located SceneError if invalid
            self.path = ScenePath(scene, over, Problem)
            problem = self.path.problem_at(spec.start)
        square = problem.solver.tr.is_square
        if stepper.needs_square and not square:
            fail("method", f"natural ({spec.method} needs a square equilibrium system)", repr(spec.method))
        self.detect = bool(detect) and square
        self.tangent_ok = square and not self.path.rebuilds
        self.samples = int(samples or scene.data["outputs"]["samples"])
        span = spec.span
        ctl = StepControl(first=spec.first_step(), max_step=spec.max_step or max(spec.first_step(), span / 10),
                          min_step=min(spec.min_step or 1e-6 * span, 0.5 * spec.first_step()), span=span, **control)
        self.walk = Walk(self.path, ctl, tuple(spec.targets()), spec.direction, self.detect, self.tangent_ok,
                         spec.start, (min(spec.start, spec.stop), max(spec.start, spec.stop)))
        self.digest = digest(scene, spec, self.samples)
        self.frames = None
        if spec.frames is not None:
            if scene.model not in shaped_models():
                fail("frames", f"a {' or '.join(shaped_models())} scene (a shape to draw)", f"model {scene.model!r}")
            self.frames = frames_dir(spec.frames, checkpoint)
        self.frame_paths = []  # the frames this run drew
        self._fresh = False  # a checkpoint directory's old files are cleared at the first write
        self._margins0 = None  # the domain margins at the start (_domain_note)
        self.status, self.message, self.steps, self.events = "not_run", "", [], []
        self.wall_s = 0.0

    # -- pieces -----------------------------------------------------------------------------------
    @property
    def result(self) -> SweepResult:
        return SweepResult(self.status, self.message, self.steps, self.events, self.spec, self.checkpoint,
                           self.wall_s, self.nlps_built, self.scene)

    @property
    def nlps_built(self) -> int:
        """NLP transcriptions built since this sweep was set up (its Problem(s) included)."""
        return Transcription.built - self._built0

    def _state(self):
        meta, arrays = self.cursor.to_state("cursor.")
        queue = []
        for j, bs in enumerate(self.queue):
            m, a = bs.to_state(f"queue{j}.")
            queue.append(m)
            arrays.update(a)
        weighted = self.walk.has_system
        return {"next_index": len(self.steps), "next_branch": self.next_branch, "cursor": meta, "queue": queue,
                "weighted": weighted}, {**arrays, **({"arc_weight": self.walk.system.wv} if weighted else {})}

    def _restore(self, state, arrays):
        self.cursor = Cursor.from_state(state["cursor"], arrays, "cursor.")
        self.queue = [BranchStart.from_state(q, arrays, f"queue{j}.") for j, q in enumerate(state["queue"])]
        self.next_branch = state["next_branch"]
        if state.get("weighted"):
            self.walk.system.restore_weights(arrays["arc_weight"])

    def _emit(self, accepted, events):
        """Number, persist (one atomic chunk), report and yield the accepted points of one step."""
        new = []
        for a in accepted:
            res = a.res
            norm = float(np.sqrt(np.mean(res.raw["x"] ** 2)))
            new.append(Step(len(self.steps) + len(new), self.cursor.branch, float(a.lam), a.milestone, res.status,
                            res.success, res.iterations, float(res.max_residual), norm, res.summary, [],
                            res, a.problem))
        target = new[-1] if new else (self.steps[-1] if self.steps else None)
        for ev in events:
            ev["step"] = target.index if target else 0
            if target is not None:
                target.events.append(ev)
            self.events.append(ev)
        for st in new:
            log.info("step %d (branch %d): %s = %.8g, %d solver iterations%s", st.index, st.branch, self.spec.over,
                     st.parameter, st.iterations, "".join(f", {e['type']}" for e in st.events))
        self.steps += new
        yield from self._record(new)

    def _record(self, new: list):
        """The accepted steps `new` (already in self.steps) checkpointed as one chunk with the
        table rewritten, their frames drawn and the callback called; each yielded."""
        if self.store is not None and new:
            if self._fresh:
                self.store.clear()
                self._fresh = False
            state, arrays = self._state()
            recs = [(st.meta(), st.problem.samples(st.result, self.samples)) for st in new]
            self.store.write_chunk(recs, state, arrays)
            self._samples.update({m["step"]: smp for m, smp in recs})
            rows = [s.row() for s in self.steps]
            self.store.write_table(rows, columns(rows))
        for st in new:
            if self.frames is not None:
                data = self._samples.get(st.index) or st.problem.samples(st.result, self.samples)
                self.frame_paths.append(write_frame(st, data, self.spec.over, self.frames))
            if self.callback is not None:
                self.callback(st)
            yield st

    def _queue_branch_points(self, out):
        done = sum(1 for e in self.events if e["type"] == "branch_point" and e["branch"] == 0)
        room = self.spec.switch_limit() - done  # events of earlier steps only: this step's come later
        if not (room > 0 and self.cursor.branch == 0 and out.branch_points):
            return
        if self.path.rebuilds:
            log.warning("branch switching needs an NLP parameter; %s is rebuilt per step", self.spec.over)
            return
        sys = self.walk.system
        for bp in out.branch_points[:room]:
            tau = bp.get("tau_old")
            if tau is None:
                (l0, x0), (l1, x1) = bp["secant"]
                tau = sys.z(x1, l1) - sys.z(x0, l0)
                tau = tau / sys.norm(tau)
            for sign in (1, -1):
                self.queue.append(BranchStart(self.next_branch, sign, bp["lam"], bp["raw"], tau))
                self.next_branch += 1

    # -- the run ----------------------------------------------------------------------------------
    def __iter__(self):
        return self._run()

    def _open(self, t0):
        """Open the checkpoint store (if any) and replay what it holds: 'done' (a finished sweep of
        this digest, replayed, nothing to compute), 'resumed' (its state restored) or 'fresh'."""
        self.store = Store(self.checkpoint, self.digest) if self.checkpoint is not None else None
        self._samples = {}  # step -> samples computed in this run (steps.npz without re-reading)
        loaded = None
        if self.store is not None:
            marker = self.store.marker()
            loaded = self.store.load() if self.resume or marker is not None else None
            if marker is not None and loaded is not None and len(loaded[0]) == marker.get("steps") \
                    and not self.store.failed:
                yield from self._replay(loaded[0])
                self._finished_state(loaded[1], loaded[2])
                self.status = "success"
                self.message = f"already complete in {self.checkpoint} (same scene and settings): nothing recomputed"
                if not self.store.outputs_intact(self.scene.data["outputs"]["plots"]):
                    self._finish(t0)  # the table and the assembled files again, from the verified chunks
                return "done"
            if not self.resume:
                loaded = None
            self._fresh = loaded is None  # old files are cleared at the first write, not before
        if loaded is None:
            return "fresh"
        yield from self._replay(loaded[0])
        self._restore(loaded[1], loaded[2])
        return "resumed"

    def _run(self):
        t0 = time.perf_counter()
        opened = yield from self._open(t0)
        if opened == "done":
            return
        if opened == "fresh":
            first = yield from self._start()
            if not first:
                self._finish(t0)
                return
        while True:
            if len(self.steps) >= self.max_steps:
                self.status, self.message = "max_steps", (f"stopped after max_steps = {self.max_steps} steps at "
                                                          f"{self.spec.over} = {self.cursor.lam:.8g}; raise max_steps "
                                                          "or a larger max_step")
                break
            if self.cursor.done:
                if not self.queue:
                    self.status, self.message = "success", f"reached {self.spec.over} = {self.spec.stop:g}"
                    break
                start = self.queue.pop(0)
                out = switch_branch(self.walk.system, start, self.walk.arc_control, self.walk.ends)
                if out is None:
                    self.events.append({"type": "branch_switch_failed", "parameter": start.lam, "branch": start.branch})
                    continue
                self.cursor = out.cursor
            else:
                out = self._step()
                if out.failure:
                    self.status, self.message = "step_failed", out.failure + self._domain_note(self.cursor.lam)
                    break
                self.cursor = out.cursor
                self._queue_branch_points(out)
            yield from self._emit(out.accepted, out.events)
            edge = self._domain_note(self.cursor.lam)
            if edge:
                self.status, self.message = "domain_edge", edge.strip()
                break
        self._finish(t0)

    def _margins(self, lam) -> dict:
        if self.path.rebuilds:
            return {}
        try:
            return self.path.problem.check_values({self.path.name: float(lam)})
        except Exception:  # an invalid value is the step's own failure, reported there
            return {}

    def _domain_note(self, lam) -> str:
        """'' or where the path reaches the edge of the scene's domain (DOMAIN_EDGE)."""
        if self._margins0 is None:
            self._margins0 = self._margins(self.spec.start)
        now = self._margins(lam)
        for key, m0 in self._margins0.items():
            m = now.get(key)
            if m is not None and m0 > 0 and m <= DOMAIN_EDGE * m0:
                return (f" At {self.spec.over} = {lam:.8g} the scene reaches the edge of its domain: {key} has "
                        f"fallen to {m:.3g} on the rod ({m / m0:.1e} of its value at the start) and must stay "
                        "positive; the sweep stops there (the path beyond is not a valid scene).")
        return ""

    def _step(self):
        return steppers.stepper(self.cursor.method).step(self.walk, self.cursor)

    def _start(self):
        """Step 0: a cold solve at `from`; False if it failed."""
        spec = self.spec
        res, prob = self.path.solve(spec.start, None)
        self.queue, self.next_branch = [], 1
        if not res.success:
            self.status = "start_failed"
            self.message = (f"the first point {spec.over} = {spec.start:g} did not solve ({res.status}): "
                            f"{res.message}")
            return False
        q = spec.quantity
        if q not in (None, "solution_norm") and q not in flatten(res.summary):
            keys = sorted(flatten(res.summary)) + ["solution_norm"]
            self.fail("quantity", "a summary key (" + ", ".join(keys) + ")", repr(q), did_you_mean(q, keys))
        self.cursor = steppers.stepper(spec.method).begin(self.walk, res)
        if spec.switch_branches and self.tangent_ok and not self.walk.has_system:
            self.walk.system.balance(res.raw["x"], spec.start)  # the weights branch switching steps with
        if self.detect:  # the index at the start: crossings are counted from it (continuation/crossings.py)
            self.cursor.index, self.cursor.eigs = stability_of(res)
        yield from self._emit([Accepted(spec.start, res, prob)], [])
        return True

    def _replay(self, records):
        for m, _, _ in records:
            st = Step.from_meta(m)
            self.steps.append(st)
            self.events += st.events
            yield st

    def _finish(self, t0):
        self.wall_s = time.perf_counter() - t0
        if self.status != "success":
            log.warning("sweep: %s: %s", self.status, self.message)
        if self.store is None:
            return
        if self._fresh:
            self.store.clear()
        rows = [s.row() for s in self.steps]
        if rows:
            self.store.write_table(rows, columns(rows))
            self.store.write_steps_npz(self._samples)
            if self.scene.data["outputs"]["plots"]:
                with writing(self.store.dir):
                    self._draw(self.store.dir / "bifurcation.png")
                self.store.written.add(self.store.dir / "bifurcation.png")
        report = {"status": self.status, "success": self.status == "success", "message": self.message,
                  "scene": self.scene.name, "over": self.spec.over, "spec": self.spec.fingerprint(),
                  "quantity": self.spec.quantity or "solution_norm", "steps": len(self.steps),
                  "events": [{k: v for k, v in e.items() if k != "summary"} for e in self.events],
                  "digest": self.digest, "wall_s": self.wall_s, "nlps_built": self.nlps_built,
                  "path": "rebuilt per step" if self.path.rebuilds else "one NLP, parameter " + self.path.name,
                  **self._report()}
        self.store.write_report(report, done=self.status == "success")

    def _finished_state(self, state, arrays):
        """What the report of a finished sweep, replayed, needs from its last state (nothing here)."""

    def _draw(self, path):
        plot_bifurcation(self.steps, self.events, self.spec, path, self.scene)

    def _report(self) -> dict:
        """What a driver adds to sweep.json (deflated.py: the branches and the searches)."""
        return {}
