"""A toy continuation stepper: constant steps, the last accepted point as the predictor, no events.

It is what a contributor writes to add a stepper (continuation/stepper.py's interface); the test
registers it as continuation/registry.py's PLUGINS line would (tests/test_steppers.py)."""
from birod_ocp.continuation.control import Accepted, Cursor, Outcome
from birod_ocp.result import warm_guess


class FixedStepper:
    name = "fixed"
    needs_parameter = False
    needs_square = False

    def begin(self, walk, res):
        return Cursor(0, self.name, walk.start, res.raw, walk.control.first)

    def step(self, walk, cur):
        target = walk.targets[cur.target]
        lam = cur.lam + walk.direction * cur.h
        landed = walk.direction * (lam - target) >= -1e-12 * walk.control.span
        lam = target if landed else lam
        res, prob = walk.path.solve(lam, warm_guess(cur.raw))
        if not res.success:
            return Outcome(cur, failure=f"the fixed step to {lam:g} failed ({res.status})")
        new = Cursor(cur.branch, self.name, lam, res.raw, cur.h, cur.lam, cur.raw["x"],
                     target=cur.target + int(landed), done=landed and cur.target + 1 == len(walk.targets))
        return Outcome(new, [Accepted(lam, res, prob, milestone=landed)])


STEPPER = FixedStepper()
