"""Twisting a straight birod held at both ends (issue 14; configs/twist-clamped.yaml).

Clamped at S = 0; at S = L a clamp on a slide along the tangent (held across it, pulled by a
tension T) is turned by phi about the tangent. phi = boundary.end.twist is an NLP parameter, so
the whole sweep is one NLP. At small phi the end moment is the linear torsional response
K_t phi / L with K_t = muJ- + muJ+ + k a^2 (the sub-rods' twist plus the glue sheared by the
plus rod's tilt theta = -a tau, derived in tests/test_spatial_ends.py); the sweep follows the
twisted birod until it buckles (the first branch point or fold it finds: a branch point, where
det G_V changes sign) and a little beyond, on the now unstable straight branch. Left: end
moment vs phi with the linear law and the events; right: the birod at the last step.
Run: python examples/twist_clamped.py [OUT_DIR]   (writes twist_clamped.png and OUT_DIR/twist-clamped/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import load_scenes  # noqa: E402
from birod_ocp.expr import nominal  # noqa: E402
from birod_ocp.post.plots import draw_shape3d, save_figure  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402


def torsional_stiffness(data) -> float:
    """K_t = muJ- + muJ+ + k a^2 of the scene (constant stiffnesses, elastic glue k or free glue 0)."""
    tw = sum(nominal(data["rods"][r]["stiffness"]["twist"]) for r in ("minus", "plus"))
    glue = data["attachment"]["glue"]
    k = nominal(glue["stiffness"]) if glue["kind"] == "elastic" else 0.0
    return tw + k * nominal(data["attachment"]["distance"]) ** 2


def main(out_dir=ROOT / "examples" / "out", overrides=()):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "twist-clamped.yaml", overrides=list(overrides))[0]
    res = run_sweep(scene, checkpoint=out_dir / "twist-clamped")
    if not res.success:
        raise RuntimeError(f"sweep failed: {res.message}")
    Kt, L = torsional_stiffness(scene.data), float(scene.data["rods"]["minus"]["length"])
    phi, M = res.column("parameter"), res.column("end_moment.2")
    events = [e for e in res.events if e["type"] in ("branch_point", "fold")]

    fig = plt.figure(figsize=(11.5, 4.6))
    a1 = fig.add_subplot(1, 2, 1)
    a1.plot(phi, M, ".-", ms=3, lw=1, label="end moment $A_3(L)$ (sweep)")
    pp = np.linspace(0, phi.max(), 50)
    a1.plot(pp, Kt * pp / L, "k--", lw=0.8, label=rf"linear $K_t\phi/L$, $K_t$ = {Kt:.3g}")
    for e in events:
        a1.axvline(e["parameter"], color="r" if e["type"] == "branch_point" else "m", lw=0.8, ls=":",
                   label=f"{e['type']} at phi = {e['parameter']:.4f}")
    a1.set_xlabel(r"end twist $\phi$ [rad]")
    a1.set_ylabel(r"end moment about the tangent [N m]")
    a1.legend(fontsize=7)
    first = events[0] if events else None
    a1.set_title(f"first instability: {first['type']} at phi = {first['parameter']:.4f}" if first
                 else "no instability in the range", fontsize=9)
    last = res.steps[-1]
    with np.load(out_dir / "twist-clamped" / "steps.npz") as z:
        data = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith(f"{last.index}/")}
    a2 = fig.add_subplot(1, 2, 2, projection="3d")
    draw_shape3d(a2, data, scene.data["units"]["length"])
    a2.set_title(f"phi = {last.parameter:.3f}", fontsize=9)
    path = save_figure(fig, out_dir / "twist_clamped.png", dpi=110)
    print(f"wrote {path}; K_t = {Kt:.6g}; events: " + ", ".join(f"{e['type']}@{e['parameter']:.6f}" for e in events))
    return path, res, Kt, events


if __name__ == "__main__":
    main(*sys.argv[1:])
