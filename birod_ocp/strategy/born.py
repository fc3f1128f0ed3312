"""The branches born on a trivial branch, switched onto and walked to lam = 1 (issue 22, a
frustrated birod without loads: strategy/frustration_path.py search_unloaded's first route).

On the frustration path (strategy/frustration.py) a homogeneous birod's planar state is one
branch x0(lam) for every lam (the model's guess solves it: 0 Newton iterations); its index rises
from 0 at small lam to that of the scene's planar state at lam = 1, and each eigenvalue crossing
zero is a pitchfork where a pair is born (the helices, the k-oscillating states: Sec. 7.3).
  1. The trivial branch is solved on the path's grid downwards from lam = 1 until its index is
     0 (warm solves; its unstable modes by the eigen-solve of stability/index.py), and a grid step
     holding more than one crossing is bisected until each holds one (_refine). The mode unstable
     at the top of a step but not at its bottom (the least overlap with those that were) crossed in it.
  2. Each is switched onto by Newton on the bordered system (Keller; the amplitude a along the
     mode fixed, lam free)

         g(V, lam) = 0,     c^T (V - x0(lam_k)) = a,     c = the mode with the trivial branch's
                                                          secant removed (so x0 is no solution)

     which converges onto the born branch near the birth lam* (lam - lam* ~ a^2 at a pitchfork)
     from x0(lam_k) + a phi, without locating lam* first or guessing the sqrt's factor. A switch
     that lands outside its step (another crossing's pair: it met the one whose eigenvalue was
     near zero at lam_k) is tried again from the half of the step that holds the crossing (_halve).
  3. The born branch is walked to lam = 1 by pseudo-arclength continuation in (V, lam) (the RMS
     norm over the scaled unknowns, and |lam|), secant predictor, chord corrector (one sparse LU
     of g_V per step, the border by block elimination), its end solved at lam = 1 by the NLP's
     own Newton.
Along each walk the sign of det g_V (from that LU) is watched: where it changes, an eigenvalue of
the born branch crossed zero (a secondary birth, or a fold), and a switch along its softest mode
is tried there (a pair born there is walked on like the others; Fig. 15's 1-oscillating states
have such a crossing near lam_u = 0.9 with no pair: the switch meets nothing). Of a mirror pair
only one is walked (the mode odd under the reflection: the caller solves its image at lam = 1).
The caller (_born_route) judges the route complete or runs the full frustration path instead.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from ..continuation.linalg import Factor, bordered, superlu
from ..stability import formulation
from ..stability.formulation import NotVariational
from ..stability.index import second_variation
from .deflation import SAME_BRANCH, normalised_modes

__all__ = ["Arc", "BornBranch", "born_branches", "SWITCH_FAILED", "LANDED_ON_KNOWN"]
log = logging.getLogger(__name__)

SWITCH_FAILED = "switch not converged"   # a BornBranch's why: no branch met there
LANDED_ON_KNOWN = "landed on a known root at lam = 1"
SWITCH_AMPLITUDE = 0.05  # a along the mode (max 1 over the states): the born pair ~ c sqrt(lam - lam*) from x0
SWITCH_ITER = 15         # Newton iterations of the switch
SWITCH_STALL = 3         # ... given up after this many without halving max |residual|
CHORD_ITER = 10          # corrector iterations of one arclength step (chord: the predictor's LU)
STEP_FIRST, STEP_MAX, STEP_MIN = 0.5, 1.0, 1e-4  # arclength steps (RMS of the scaled unknowns and lam)
MAX_STEPS = 300          # arclength steps of one walk (a strongly frustrated birod's: up to 199 measured)
SECONDARY_DEPTH = 1      # switches where an eigenvalue of a born branch crossed (not of theirs)
REFINE = 5               # bisections of a grid step holding more than one crossing (to 1/32 of it)
BRACKET_TRIES = 3        # halvings of a crossing's bracket while its switch lands outside it
SWITCH_SLACK = 0.25      # ... below its bottom by this much of it (a subcritical pair: lam* - lam ~ a^2) is in
JUMP = 0.5               # a step is refused where its corrector moved the predictor by more than JUMP ds
FD_LAM = 1e-6            # the finite difference of g in lam (g is smooth in lam: O(1e-6) relative error)


class Arc:
    """g(V, lam) = 0: an NLP with one parameter lam free (the problem's Newton system: its residual
    Function and Jacobian)."""

    def __init__(self, problem, held: dict, lam_name: str):
        self.problem = problem
        self.newton = problem.solver.newton
        self.base = np.atleast_1d(np.asarray(problem.parameters({**held, lam_name: 1.0}), float))
        self.i = list(problem.bvp.p_names).index(lam_name)
        self.tol = problem.solver.tolerance
        self.tr = problem.solver.tr
        self.n = self.tr.nv

    def p(self, lam: float) -> np.ndarray:
        q = self.base.copy()
        q[self.i] = lam
        return q

    def residual(self, V, lam: float) -> np.ndarray:
        return self.newton.residual(V, self.p(lam))

    def g_lam(self, V, lam: float, g) -> np.ndarray:
        """dg/dlam at (V, lam) (g: the residual there), by a forward difference."""
        eps = FD_LAM * max(1.0, abs(lam))
        return (self.residual(V, lam + eps) - g) / eps

    def bordered(self, V, lam: float, row: np.ndarray, corner: float):
        """(B, g): B = [[g_V, g_lam], [row^T, corner]] (sparse) at (V, lam)."""
        A, g = self.newton.jacobian(V, self.p(lam))
        return bordered(A, self.g_lam(V, lam, g), row, corner), g

    def solve_at(self, V0, lam: float):
        """(V, converged): the NLP's own Newton at lam from V0 (its tolerance)."""
        s = self.problem.solver
        V, st = self.newton.solve(np.clip(V0, self.tr.lbx, self.tr.ubx), self.p(lam), ftol=0.1 * s.tolerance,
                                  max_iter=min(s.max_iter, 30), floor_tol=s.tolerance)
        return V, st.success

    def converged(self, g) -> bool:
        return bool(np.all(np.isfinite(g)) and np.max(np.abs(g)) <= self.tol)

    def _variation(self, V, lam: float, stable: int):
        """(stability block with its 'modes', the index + `stable` lowest modes normalised as
        normalised_modes) of V at lam (stability/index.py's second variation), or (None, [])."""
        try:
            st = second_variation(formulation(self.tr), V, self.p(lam), stable, 0.0, modes=True)
        except (NotVariational, ArithmeticError, RuntimeError) as exc:
            log.debug("no index at lam = %.4g: %s", lam, exc)
            return None, []
        st["modes"] = st.pop("_modes")
        return st, normalised_modes(self.problem, st, stable)

    def softest_mode(self, V, lam: float):
        """The mode of V's eigenvalue nearest zero (normalised as normalised_modes), or None."""
        st, modes = self._variation(V, lam, 2)
        if not modes:
            return None
        vals = np.asarray(st["lowest_eigenvalues"][: len(modes)], float)
        return modes[int(np.argmin(np.abs(vals)))]

    def unstable_modes(self, V, lam: float) -> tuple[int | None, list]:
        """(index, its unstable modes as perturbations of V normalised to max 1 over the states)."""
        st, modes = self._variation(V, lam, 1)
        return (None, []) if st is None else (st["index"], modes[: st["index"]])


@dataclass
class BornBranch:
    """A branch born on the trivial one: its point at lam = 1 (None: lost), where it was switched
    onto, and what its walk saw."""

    x: np.ndarray | None
    mode: int              # the mode's rank among the unstable ones at lam_k
    lam_k: float           # the grid value where the mode was first unstable
    lam_born: float | None  # the switch's lam (the birth lam* to O(a^2)); None where it did not converge
    steps: int             # arclength steps walked
    crossed: int           # the changes of sign det g_V on the walk: an eigenvalue of its own crossed zero
    odd: bool              # its mode is odd under the reflection (its mirror image is the pair's other)
    why: str = ""
    depth: int = 0         # 0: born on the trivial branch; 1: where an eigenvalue of a born one crossed

    def row(self) -> dict:
        return {"mode": self.mode, "first_unstable_at": self.lam_k, "born_at": self.lam_born,
                "arclength_steps": self.steps, "crossings": self.crossed, "mirrored": self.odd,
                "secondary": self.depth > 0,
                "outcome": "reached lam = 1" if self.x is not None else self.why}


def _wdot(a, b, n: int) -> float:
    return float(a[:n] @ b[:n] / n + a[n] * b[n])


def _switch(arc: Arc, x0, lam0: float, phi, secant, a: float):
    """(V, lam, tangent) on the branch born where phi became unstable, at amplitude a, or None."""
    n = arc.n
    c = phi.copy()
    if secant is not None and secant @ secant > 0:
        c -= (c @ secant) / (secant @ secant) * secant  # the trivial branch's motion is no solution
    if abs(c @ phi) <= 1e-12 * (phi @ phi):  # the mode is the trivial branch's own motion: no switch
        return None
    c /= c @ phi
    V, lam = x0 + a * phi, lam0
    best, since = np.inf, 0
    for it in range(SWITCH_ITER):
        B, g = arc.bordered(V, lam, c, 0.0)
        r = np.append(g, c @ (V - x0) - a)
        now = float(np.max(np.abs(r)))
        best, since = (now, 0) if now < 0.5 * best else (best, since + 1)
        if since >= SWITCH_STALL:  # no pair there (a crossing of a born branch's own with none born)
            log.debug("switch at lam = %.4g stalled after %d iterations (max |r| %.2g)", lam0, it, now)
            return None
        if arc.converged(g) and abs(r[-1]) <= 1e-10:
            try:
                lu = superlu(B)
            except RuntimeError:
                return None
            t = lu.solve(np.append(np.zeros(n), 1.0))  # d(V, lam)/da
            return V, lam, t / np.sqrt(_wdot(t, t, n))
        try:
            d = -superlu(B).solve(r)
        except RuntimeError:
            return None
        if not np.all(np.isfinite(d)):
            return None
        rms = np.sqrt(np.mean(d[:n] ** 2))
        s = min(1.0, 1.0 / rms) if rms > 0 else 1.0
        V, lam = np.clip(V + s * d[:n], arc.tr.lbx, arc.tr.ubx), lam + s * d[n]
    return None


def _walk(arc: Arc, V, lam: float, tau, target: float = 1.0):
    """(V at target or None, steps, crossings, why): pseudo-arclength from (V, lam) along tau;
    crossings: the points (V, lam, tau) just past each change of sign det g_V (read at each
    step's predictor, from its LU: module doc). The sign is first compared at the third accepted
    step: next to the switch the born branch's own critical eigenvalue is O(a^2) and the predictor
    lies off the branch by O(ds^2) (measured, Fig. 15 at 20 intervals: the 1-oscillating state's
    walk changed sign between its first two steps only, and again past lam_u = 0.9, where its
    index rises: a crossing of its own)."""
    n = arc.n
    z = np.append(V, lam)
    ds, last, crossings, accepted = STEP_FIRST, None, [], 0
    for step in range(MAX_STEPS):
        zp = z + ds * tau
        try:  # the bordered system by block elimination on g_V's own LU (its sign: det g_V's)
            A, g = arc.newton.jacobian(zp[:n], arc.p(zp[n]))
            g_lam = arc.g_lam(zp[:n], zp[n], g)
            fac = Factor(A, natural=True)
            w = fac.solve(g_lam)
            if not np.all(np.isfinite(w)):
                raise RuntimeError("singular")
        except RuntimeError:
            ds *= 0.5
            if ds < STEP_MIN:
                return None, step, crossings, "singular Jacobian"
            continue
        row_V, row_lam = tau[:n] / n, tau[n]
        schur = row_lam - row_V @ w  # [[g_V, g_lam], [row_V^T, row_lam]]: its Schur complement
        if not abs(schur) > 1e-12 * (abs(row_lam) + np.abs(row_V) @ np.abs(w)):  # the border singular there
            ds *= 0.5
            if ds < STEP_MIN:
                return None, step, crossings, "singular bordered system"
            continue
        zc, ok = zp.copy(), False
        for _ in range(CHORD_ITER):
            g = arc.residual(zc[:n], zc[n])
            if not np.all(np.isfinite(g)):
                break
            if arc.converged(g):
                ok = True
                break
            u = fac.solve(g)
            dl = (_wdot(tau, zc - zp, n) - row_V @ u) / schur
            zc = zc - np.append(u - dl * w, dl)
        moved = np.sqrt(_wdot(zc - zp, zc - zp, n)) if ok else np.inf
        if not ok or moved > JUMP * ds:
            ds *= 0.5
            if ds < STEP_MIN:
                return None, step, crossings, "the arclength step fell below its minimum"
            continue
        accepted += 1
        sign = fac.sign
        if accepted > 2 and sign != last and zc[n] <= target:  # (past the target: no state of the scene)
            crossings.append((zc[:n].copy(), float(zc[n]), tau.copy()))
        last = sign
        if zc[n] >= target:  # passed lam = 1: the NLP's own Newton there, from the secant's point
            f = (target - z[n]) / (zc[n] - z[n]) if zc[n] != z[n] else 1.0
            Vt, good = arc.solve_at(z[:n] + f * (zc[:n] - z[:n]), target)
            return (Vt if good else None), step + 1, crossings, "" if good else "not converged at lam = 1"
        if zc[n] < 0.0:
            return None, step + 1, crossings, "walked back below lam = 0"
        sec = zc - z
        tau = sec / np.sqrt(_wdot(sec, sec, n))
        z = zc
        ds = min(STEP_MAX, 2.0 * ds)
    return None, MAX_STEPS, crossings, f"lam = 1 not reached in {MAX_STEPS} arclength steps"


def _new_modes(modes: list, before: list, count: int) -> list[int]:
    """The `count` modes of `modes` least in the span of `before` (their ranks)."""
    if count <= 0:
        return []
    if not before:
        return list(range(min(count, len(modes))))
    Q = np.linalg.qr(np.array([m / np.linalg.norm(m) for m in before]).T)[0]
    overlap = [float(np.linalg.norm(Q.T @ (m / np.linalg.norm(m)))) for m in modes]
    return sorted(np.argsort(overlap)[:count].tolist())


def _refine(arc: Arc, pts: list, width: float) -> None:
    """Grid points inserted (bisection, in place) between neighbours whose index rose by more than
    one, down to `width`: each crossing in its own bracket, so that a switch from its upper end
    meets the one pair born in it (from a bracket of two crossings the switch along the second
    mode converged to the first's pair: measured, Fig. 15 at lam_u in (0.625, 0.75])."""
    k = 1
    while k < len(pts):
        lam_lo, _, i_lo, _ = pts[k - 1]
        lam_hi, x_hi, i_hi, _ = pts[k]
        if i_hi - i_lo <= 1 or lam_hi - lam_lo <= width * 1.0001:
            k += 1
            continue
        lam = 0.5 * (lam_lo + lam_hi)
        x, good = arc.solve_at(x_hi, lam)
        idx, modes = arc.unstable_modes(x, lam) if good else (None, [])
        if idx is None or not i_lo <= idx <= i_hi:
            k += 1
            continue
        pts.insert(k, (lam, x, idx, modes))


def _halve(arc: Arc, top, below):
    """(x0, lam, the crossing's mode, secant, the point below) of the half of the bracket (below,
    top] that holds its crossing (top = (x0, lam, mode); below = (lam, x0, index, modes)): the
    trivial branch solved at the midpoint, its index says which half; (None, ..) where it fails."""
    x_k, lam_k, phi = top
    lam_lo, x_lo, i_lo, m_lo = below
    lam = 0.5 * (lam_lo + lam_k)
    x, good = arc.solve_at(x_k, lam)
    idx, modes = arc.unstable_modes(x, lam) if good else (None, [])
    if idx is None:
        return None, lam_k, phi, None, below
    if idx > i_lo:  # crossed in (lam_lo, lam]: its mode is the one of those not unstable at lam_lo
        js = _new_modes(modes, m_lo, idx - i_lo)
        if not js:
            return None, lam_k, phi, None, below
        overlap = [abs(float(modes[i] @ phi)) / (np.linalg.norm(modes[i]) * np.linalg.norm(phi)) for i in js]
        return x, lam, modes[js[int(np.argmax(overlap))]], x - x_lo, below
    return x_k, lam_k, phi, x_k - x, (lam, x, idx, modes)  # in (lam, lam_k]: the same top, nearer below


def born_branches(hprob, held: dict, lam_name: str, x1, steps: int, signs=None, defl=None) -> tuple[list, list]:
    """(born branches, grid points [(lam, index)]) of the trivial branch through x1 (the NLP
    `hprob`'s root at lam = 1), module doc. signs: the reflection's sign vector (None: none); a
    mode odd under it is switched onto with one sign only. defl: a Deflation of the roots known
    at lam = 1 (a born branch landing on one is dropped)."""
    arc = Arc(hprob, held, lam_name)
    grid = [float(v) for v in np.linspace(0.0, 1.0, steps + 1)[1:]]
    pts = []  # (lam, x0, index, modes), from lam = 1 down
    x = np.asarray(x1, float)
    for lam in reversed(grid):
        if pts:
            x, good = arc.solve_at(x, lam)
            if not good:
                log.debug("the trivial branch lost at lam = %.4g", lam)
                break
        idx, modes = arc.unstable_modes(x, lam)
        if idx is None:
            break
        pts.append((lam, x, idx, modes))
        if idx == 0:
            break
    pts.reverse()
    _refine(arc, pts, (grid[1] - grid[0]) * 2.0 ** -REFINE if len(grid) > 1 else 2.0 ** -REFINE)
    todo = []  # switches: (x, lam, phi, the branch's secant there, odd, mode, lam_k, depth, bracket)
    for k in range(1, len(pts)):
        lam_lo, x_lo, i_lo, m_lo = pts[k - 1]
        lam_k, x_k, i_k, m_k = pts[k]
        symmetric = signs is not None and np.allclose(signs * x_k, x_k, atol=1e-9)
        for j in _new_modes(m_k, m_lo, i_k - i_lo):
            phi = m_k[j]
            odd = symmetric and np.allclose(signs * phi, -phi, atol=1e-6)
            todo.append((x_k, lam_k, phi, x_k - x_lo, odd, j, lam_k, 0, pts[k - 1]))
    out = []
    while todo:
        x_k, lam_k, phi, secant, odd, j, lam_first, depth, below = todo.pop(0)
        for sign in ((1.0,) if odd else (1.0, -1.0)):
            sw = _switch(arc, x_k, lam_k, sign * phi, secant, SWITCH_AMPLITUDE)
            for _ in range(BRACKET_TRIES if below is not None else 0):
                if sw is not None and below[0] - SWITCH_SLACK * (lam_k - below[0]) <= sw[1] <= lam_k:
                    break
                # the switch met another crossing's pair (outside its bracket): from the top of the half
                # that holds the crossing, nearer it (measured, Fig. 17 at 60 intervals: from lam_u = 0.71875
                # the crossing of (0.6875, 0.71875] switched to the pair born at 0.7203, a third eigenvalue
                # 0.035 there; from 0.703 to its own)
                x_k, lam_k, phi, secant, below = _halve(arc, (x_k, lam_k, phi), below)
                if x_k is None:
                    sw = None
                    break
                sw = _switch(arc, x_k, lam_k, sign * phi, secant, SWITCH_AMPLITUDE)
            if sw is None:
                out.append(BornBranch(None, j, lam_first, None, 0, 0, odd, SWITCH_FAILED, depth))
                continue
            V, lam_b, tau = sw
            Vt, nsteps, crossings, why = _walk(arc, V, lam_b, tau)
            if Vt is not None and defl is not None and defl.nearest(Vt)[1] <= SAME_BRANCH:
                why, Vt = LANDED_ON_KNOWN, None
            out.append(BornBranch(Vt, j, lam_first, lam_b, nsteps, len(crossings), odd, why, depth))
            if depth < SECONDARY_DEPTH:
                for Vc, lam_c, tau_c in crossings:  # where an eigenvalue of its own crossed: its softest mode
                    phi_c = arc.softest_mode(Vc, lam_c)
                    if phi_c is not None:
                        todo.append((Vc, lam_c, phi_c, tau_c[: arc.n], False, -1, lam_c, depth + 1, None))
    return out, [(p[0], p[2]) for p in pts]
