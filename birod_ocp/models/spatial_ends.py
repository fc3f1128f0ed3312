"""End conditions of the 3D birod (spatial.py): held frames as quaternions, and which rigid
motions a pair of ends leaves free.

An end of the spatial model holds or loads two things (the scene's normalized end, scene/sections.py):
  translation   'position' held (3 rows r^- = p) or 'force' applied (3 rows N = +-F);
  rotation      'frame' held (the minus rod's frame E^- = (e1, e2, e3) = (d1, d3 x d1, d3) prescribed)
                or 'moment' applied (3 rows A = +-M, A the total moment about r^-, (I.10)).
A held frame is E^- = R(rotation) R(e3, twist) (rotation vector, or R = [chord, tangent x chord,
tangent] from two vectors; default the reference frame, the identity), so the twist turns the clamp
about its own tangent. The quaternion of E^- is a unit quaternion only up to sign, and its norm is
conserved by q' = q (x) (0, u)/2, so a held frame is 3 rows, not 4:
    vec(conj(q_t) (x) q) = 0          (zero for q = +q_t and q = -q_t, the same frame)
except at the start, where the 4 rows q(0) = q_t also fix the norm (the norm's own row otherwise).
A hinge (`hinge: n`, in the frame's own coordinates) leaves the rotation q = q_t (x) (cos phi/2,
sin phi/2 n) free: vec(conj(q_t) (x) q) is parallel to n, so 2 rows (its components along t1, t2
orthogonal to n), plus the norm's row at the start, and the end is moment-free about the axis
R(q_t) n (1 row A . R(q_t) n = sign M_n with M_n = 0): the same count as a held frame.

The glue angle theta (unless the glue is rigid) takes one row per end: theta and its conjugate
moment Q = (m^+ - m^-) . d1 (6.30) form a pair like a position and its force. By default an end
leaves the plus rod free to turn about the chord: Q = 0, the paper's natural condition of a free
end (Q1(0) = Q1(L) = 0, Sec. 6.4; the paper states none for a held end, docs/errata.md), also at a
held frame, which holds the minus rod's frame E^- only. `glue: held` at a held frame grips both
sub-rods' sections: theta = 0, Q the reaction (a clamp of both strips; issue 25: the Euler-Bernoulli
limit of a clamped cantilever about the chord).

Rigid motions. The 6 rigid motions of an unloaded birod are fixed by a held position (translations)
and a held frame (rotations). Without a held frame, two held positions leave the rotation about the
line through them free, and one held position with a force F at the other end the rotation about F
through it; without distributed loads, the moment balance about that axis n is then one redundant
row (A(L) - A(0) = -(r(L) - r(0)) x N and N = const), so `rotation_gauge` replaces the row of the end
moment along n by the gauge n . vec(q(0)) = 0 (the start frame's rotation has no component about n:
transversal to the family wherever q(0) . q_ref != 0, i.e. away from half turns of the start frame).
The end moments must then balance about n (checked with the scene).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..expr import nominal

__all__ = ["holds_position", "holds_frame", "holds_glue", "frame_quaternion", "qmul", "qconj", "frame_residual",
           "rotation_gauge", "frame_rotation", "slerp_guess", "hinge_axes", "hinge_axis_in_space"]


def holds_position(bc) -> bool:
    """Clamped, pinned or a 'position' (null: the reference position; at the start the origin)."""
    return bc["kind"] in ("clamped", "fixed", "pinned") or "position" in bc


def holds_frame(bc) -> bool:
    return "frame" in bc


def holds_glue(bc) -> bool:
    """`glue: held` at a held frame: theta = 0 there, its conjugate moment Q the reaction (module doc)."""
    return bc.get("glue") == "held"


def qmul(a, b):
    """Quaternion product a (x) b, (w, x, y, z) order; CasADi or numpy (4,)."""
    sym = (ca.SX, ca.MX, ca.DM)
    lib = ca if isinstance(a, sym) or isinstance(b, sym) else np
    cross = ca.cross if lib is ca else np.cross
    cat = ca.vertcat if lib is ca else (lambda *v: np.concatenate([np.atleast_1d(x) for x in v]))
    aw, av, bw, bv = a[0], a[1:4], b[0], b[1:4]
    return cat(aw * bw - (ca.dot(av, bv) if lib is ca else av @ bv), aw * bv + bw * av + cross(av, bv))


def qconj(q):
    if isinstance(q, (ca.SX, ca.MX, ca.DM)):
        return ca.vertcat(q[0], -q[1:4])
    return np.array([q[0], *(-np.asarray(q[1:4]))])


def _quat_of_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, w >= 0)."""
    t = np.trace(R)
    cands = [1 + t, 1 + 2 * R[0, 0] - t, 1 + 2 * R[1, 1] - t, 1 + 2 * R[2, 2] - t]
    k = int(np.argmax(cands))
    s = 2 * np.sqrt(cands[k])
    if k == 0:
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        q = [(R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s]
    else:
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4]
    q = np.array(q)
    return q if q[0] >= 0 else -q


def _quat_of_rotvec(w) -> np.ndarray:
    w = np.asarray(w, float)
    ang = np.linalg.norm(w)
    if ang < 1e-300:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[np.cos(ang / 2)], np.sin(ang / 2) * w / ang])


def frame_rotation(frame) -> np.ndarray:
    """Unit quaternion (4,) of the held frame without its twist (numbers: rotation and vectors stay
    numbers, scene/parameters.py). frame None: the reference frame (identity)."""
    if frame is None or (frame.get("rotation") is None and frame.get("tangent") is None):
        return np.array([1.0, 0.0, 0.0, 0.0])
    if frame.get("rotation") is not None:
        return _quat_of_rotvec(nominal(frame["rotation"]))
    t = np.asarray(nominal(frame["tangent"]), float)
    c = np.asarray(nominal(frame["chord"]), float)
    t, c = t / np.linalg.norm(t), c / np.linalg.norm(c)
    c = c - (c @ t) * t  # orthogonal to 1e-9 (validated): remove the rounding
    c /= np.linalg.norm(c)
    return _quat_of_matrix(np.column_stack([c, np.cross(t, c), t]))


def frame_quaternion(frame, twist):
    """q_t = q_R (x) (cos(twist/2), 0, 0, sin(twist/2)): the held frame turned by `twist` (number or
    CasADi symbol) about its own tangent e3."""
    qz = ca.vertcat(ca.cos(twist / 2), 0, 0, ca.sin(twist / 2))
    return qmul(ca.DM(frame_rotation(frame)), qz)


def frame_residual(q, q_target):
    """The 3 rows of a held frame: vec(conj(q_t) (x) q), zero exactly for q = +-q_t."""
    return qmul(qconj(q_target), q)[1:4]


def hinge_axes(n):
    """(n, t1, t2): the unit hinge axis and two unit vectors completing it (numbers)."""
    n = np.asarray(nominal(n), float)
    n = n / np.linalg.norm(n)
    t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    return n, t1, np.cross(n, t1)


def hinge_axis_in_space(frame, twist=0.0) -> np.ndarray:
    """R(q_t) n: the hinge axis in space, for a numeric twist."""
    q = np.array(frame_quaternion(frame, float(twist)), float).ravel()
    n = hinge_axes(frame["hinge"])[0]
    w, v = q[0], q[1:]
    return n + 2 * w * np.cross(v, n) + 2 * np.cross(v, np.cross(v, n))


def rotation_gauge(ends, has_loads: bool):
    """The axis n (3,) about which the ends leave the birod free to turn (module docstring), or None
    when a frame is held, there are distributed loads (they choose the rotation) or the ends are
    free (the free-free gauge of spatial.py). Nominal values (a scene check rejects n = 0)."""
    if has_loads or any(holds_frame(ends[e]) for e in ("start", "end")):
        return None
    held = {e: holds_position(ends[e]) for e in ("start", "end")}
    if all(held.values()):
        p0 = np.asarray(nominal(ends["start"].get("position")) or np.zeros(3), float)
        pL = np.asarray(nominal(ends["end"]["position"]), float)
        return pL - p0
    if any(held.values()):
        loaded = "end" if held["start"] else "start"
        return np.asarray(nominal(ends[loaded]["force"]), float)
    return None


def slerp_guess(q0: np.ndarray, q1: np.ndarray, tw0: float, tw1: float, s: np.ndarray) -> np.ndarray:
    """Quaternions (4, m) from the frame q0 (x) qz(tw0) at s = 0 to q1 (x) qz(tw1) at s = 1: the
    rotations interpolated along the shorter arc and the twists linearly (a uniform twist for
    equal rotations, whatever the number of turns)."""
    d = float(np.clip(q0 @ q1, -1.0, 1.0))
    if d < 0:
        q1, d = -q1, -d
    om = np.arccos(d)
    if om < 1e-12:
        Q = np.outer(q0, np.ones_like(s))
    else:
        Q = (np.outer(q0, np.sin((1 - s) * om)) + np.outer(q1, np.sin(s * om))) / np.sin(om)
    tw = tw0 + (tw1 - tw0) * s
    qz = np.vstack([np.cos(tw / 2), 0 * s, 0 * s, np.sin(tw / 2)])
    return np.column_stack([qmul(Q[:, i], qz[:, i]) for i in range(s.size)])
