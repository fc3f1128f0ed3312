"""Guess files: a solved trajectory saved so that a scene can be re-solved from it (`solve.guess`).

    guess.npz   sigma (m,); x/<state>, z/<algebraic unknown> (m,) each; w/<unknown constant>
                (scalar); model (string)

A branch of `solve.branches: all` is one of several equilibria of the same scene: a cold solve
finds one of them, so each branch directory holds its guess.npz and a scene.yaml with
`solve.guess: guess.npz` (relative to the scene file), and re-solving that scene converges to
that branch (Newton from a point within the discretisation error of the solution).

Reading interpolates linearly in sigma (m = GUESS_SAMPLES points: the interpolation error,
O(h^2) with h = 1/(m-1) ~ 5e-4 relative to the curvature scale, is far inside Newton's
convergence region); names the problem has and the file lacks keep the model's own guess.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..colloc.bvp import Guess

__all__ = ["GUESS_SAMPLES", "write_guess", "read_guess", "resolve_guess_path"]
GUESS_SAMPLES = 2001


def write_guess(path, problem, result, m: int = GUESS_SAMPLES) -> Path:
    tr = result.trajectory
    sigma = np.linspace(0.0, 1.0, m)
    data = {"sigma": sigma, "model": np.array(problem.scene.model)}
    X = tr.x(sigma)
    data.update({f"x/{n}": X[i] for i, n in enumerate(tr.x_names)})
    if tr.z_names:
        Z = tr.z(sigma)
        data.update({f"z/{n}": Z[i] for i, n in enumerate(tr.z_names)})
    data.update({f"w/{n}": np.asarray(float(tr.w[i])) for i, n in enumerate(tr.w_names)})
    np.savez(path, **data)
    return Path(path)


def resolve_guess_path(scene, text: str | None = None) -> Path | None:
    """solve.guess (or the path `text`, e.g. a solve.deflation start), relative to the scene
    file's directory (None if not set)."""
    g = scene.data["solve"]["guess"] if text is None else text
    if g is None:
        return None
    p = Path(g).expanduser()
    if not p.is_absolute():
        src = Path(str(scene.source))
        p = (src.parent if src.is_file() else Path.cwd()) / p
    return p


def check_arrays(scene, path, z: dict, keypath: str = "solve.guess") -> None:
    """(issue 32) The arrays' shapes and dtypes, each named on failure: sigma strictly increasing,
    finite, at least 2 samples; x/<state> and z/<unknown> real, finite, one value per sigma;
    w/<constant> a real finite scalar."""
    def bad(name, expected, a):
        raise scene.error(keypath, f"a guess.npz written by birod ({name}: {expected})",
                          f"{str(path)!r}: {name} of shape {a.shape} and dtype {a.dtype}")

    def real(name, a):
        if a.dtype.kind not in "iuf" or not np.all(np.isfinite(a)):
            bad(name, "finite real numbers", a)

    sig = z["sigma"]
    if sig.ndim != 1 or sig.size < 2:
        bad("sigma", "a 1-D array of at least 2 samples", sig)
    real("sigma", sig)
    if not np.all(np.diff(sig) > 0):
        bad("sigma", "strictly increasing values", sig)
    for name, a in z.items():
        if name.startswith(("x/", "z/")):
            if a.shape != sig.shape:
                bad(name, f"one value per sigma sample, shape {sig.shape}", a)
            real(name, a)
        elif name.startswith("w/"):
            if a.shape != ():
                bad(name, "a scalar", a)
            real(name, a)


def read_guess(scene, problem, text: str | None = None, keypath: str = "solve.guess") -> Guess | None:
    """The Guess of `solve.guess` (or of the file `text` given at `keypath`) for `problem` (None
    if unset); a missing file, another model or no matching state is a located SceneError there."""
    path = resolve_guess_path(scene, text)
    if path is None:
        return None
    if not path.is_file():
        raise scene.error(keypath, "a guess.npz file (relative to the scene file)",
                          f"{str(path)!r}: no such file")
    try:
        with np.load(path) as f:
            z = {k: np.array(f[k]) for k in f.files}
    except Exception as exc:  # not an npz
        raise scene.error(keypath, "a guess.npz written by birod", f"{str(path)!r} ({exc})") from None
    if str(z.get("model")) != scene.model or "sigma" not in z:
        raise scene.error(keypath, f"a guess of a {scene.model} scene", f"{str(path)!r} (model {z.get('model')})")
    check_arrays(scene, path, z, keypath)
    bvp, base = problem.bvp, problem.model.guess()
    sig = z["sigma"]
    if not any(f"x/{n}" in z for n in bvp.x_names):
        raise scene.error(keypath, f"a guess with the states {', '.join(bvp.x_names)}",
                          f"{str(path)!r} with {', '.join(k for k in z if k.startswith('x/')) or 'none'}")

    def table(prefix, names, fallback, n):
        def f(s):
            s = np.atleast_1d(np.asarray(s, float))
            out = Guess.sample(fallback, s, n) if n else np.zeros((0, s.size))
            for i, name in enumerate(names):
                if f"{prefix}/{name}" in z:
                    out[i] = np.interp(s, sig, z[f"{prefix}/{name}"])
            return out
        return f

    nz = len(bvp.z_names)
    w = Guess.sample(base.w, np.zeros(1), len(bvp.w_names)).ravel() if bvp.w_names else np.zeros(0)
    for i, name in enumerate(bvp.w_names):
        if f"w/{name}" in z:
            w[i] = float(z[f"w/{name}"])
    return Guess(x=table("x", bvp.x_names, base.x, len(bvp.x_names)),
                 z=table("z", bvp.z_names, base.z, nz) if nz else 0.0, w=w)
