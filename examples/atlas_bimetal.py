"""A bimetal atlas (paper Sec. 3.1.3 ex. 1, Sec. 5.3): the reference curvature uhat2 of
Timoshenko's bimetallic strip over the temperature change dT and the thickness ratio r = h+/h-,
compared at every point with the linear-law reference state (5.16) and with Timoshenko's
small-deflection formula (5.37).

configs/atlas-bimetal.yaml: h- = 0.3 mm, h+ = 0.3 r, w = 10 mm, E- = 2e5, E+ = 1e5 N/mm^2,
c- = 1.2e-5, c+ = 1.9e-5 1/K, a = (h- + h+)/2; both keys NLP parameters (one NLP, chains along dT).

References, computed here from the strips' data only:
  energy     an independent derivation: the unloaded birod is uniform, both centrelines concentric
             arcs at distance a; per unit initial arc length s0 let x be the minus centreline's
             current length and w its turning angle, so the plus one has length x - a w; the
             sub-rods' reference lengths per s0 are gamma-+ = 1 + c-+ dT, their stretches
             x/gamma-, (x - a w)/gamma+, curvatures w/gamma-+ per unit reference length, and with
             linear laws (n = k (alpha - 1), m = K u) the energy per s0,
               sum over rods of gamma [k (alpha - 1)^2 / 2 + K u^2 / 2],
             is quadratic in (x, w): a 2 x 2 linear system. uhat2 is the curvature of the birod's
             centreline r- + beta a d1, of length x - beta a w per s0: uhat2 = w / (x - beta a w),
             with the diagonal beta = k+ / (g k- + k+) (K12 = 0 in (5.15)), g = gamma+/gamma-.
  (5.16)     the paper's 2 x 2 system for (g-, uhat2), built from (5.15) (tests/test_planar.py
             checks it against the model for other birods); it must equal `energy` (checked).
  (5.37)     Timoshenko's curvature, first order in the strain mismatch (c+ - c-) dT: the ratio
             |uhat2| / u_Timo is 1 + O(c dT), not 1 (errata E6 and E7 for (5.38)-(5.40)).
Run: python examples/atlas_bimetal.py [OUT_DIR]   (writes atlas_bimetal.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np

from birod_ocp import load_scenes
from birod_ocp.atlas import atlas

ROOT = Path(__file__).resolve().parents[1]
Q = "reference_curvature_uhat2.mean"
H_MINUS, W, E_MINUS, E_PLUS, C_MINUS, C_PLUS = 0.3, 10.0, 2.0e5, 1.0e5, 1.2e-5, 1.9e-5


def strips(r, dT):
    """(k-, k+, K-, K+, a, gamma-, gamma+) of the strips at thickness ratio r and dT."""
    hp = r * H_MINUS
    return (E_MINUS * W * H_MINUS, E_PLUS * W * hp, E_MINUS * W * H_MINUS**3 / 12, E_PLUS * W * hp**3 / 12,
            0.5 * (H_MINUS + hp), 1 + C_MINUS * dT, 1 + C_PLUS * dT)


def uhat2_energy(r, dT):
    """The independent route (docstring): minimise the quadratic energy per s0 over (x, w)."""
    km, kp, Km, Kp, a, gm, gp = strips(r, dT)
    H = np.array([[km / gm + kp / gp, -a * kp / gp], [-a * kp / gp, a * a * kp / gp + Km / gm + Kp / gp]])
    x, w = np.linalg.solve(H, [km + kp, -a * kp])
    beta = kp / ((gp / gm) * km + kp)
    return w / (x - beta * a * w), beta


def uhat2_516(r, dT):
    """(5.16): (v1, -K12; v2, -K22) (g-, uhat2) = (K11, K21) with K, v of (5.15), straight strips."""
    km, kp, Km, Kp, a, gm, gp = strips(r, dT)
    g = gp / gm
    beta = kp / (g * km + kp)
    Mp, Mm = np.array([[1, -a * (1 - beta)], [0, 1]]), np.array([[1, a * beta], [0, 1]])
    K = Mp.T @ np.diag([kp, Kp]) / g @ Mp + Mm.T @ np.diag([km, Km]) @ Mm
    v = Mp.T @ np.diag([kp, Kp]) @ np.array([1.0, 0.0]) + Mm.T @ np.diag([km, Km]) @ np.array([1.0, 0.0])
    g_minus, u = np.linalg.solve(np.array([[v[0], -K[0, 1]], [v[1], -K[1, 1]]]), [K[0, 0], K[1, 0]])
    return u, g_minus


def timoshenko(r, dT):
    """(5.37) with m = h-/h+ = 1/r, n = E-/E+, thickness h- + h+."""
    m, n, h = 1 / r, E_MINUS / E_PLUS, H_MINUS * (1 + r)
    return 6 * (C_PLUS - C_MINUS) * dT * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m**2 + 1 / (m * n))))


def main(out_dir=ROOT / "examples" / "out", grid=None):
    import matplotlib.pyplot as plt

    from birod_ocp.post.plots import save_figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "atlas-bimetal.yaml")[0]
    at = atlas(scene, out=out_dir / "atlas_bimetal", **({"grid": list(grid)} if grid else {}))
    res = at.run()
    rows = [r for r in res.rows if r["success"]]
    cmp = []
    for row in rows:
        r, dT = row["r"], row["growth.time"]
        ue, beta = uhat2_energy(r, dT)
        u516, gm516 = uhat2_516(r, dT)
        cmp.append({"r": r, "dT": dT, "uhat2": row[Q], "energy": ue, "516": u516, "g_minus_516": gm516,
                    "g_minus": row["g_minus.mean"], "beta": row["beta"], "beta_ref": beta,
                    "timoshenko": timoshenko(r, dT)})
    rel = lambda a, b: abs(a / b - 1)
    err_energy = max(rel(c["uhat2"], c["energy"]) for c in cmp)
    err_516 = max(rel(c["uhat2"], c["516"]) for c in cmp)
    routes = max(rel(c["516"], c["energy"]) for c in cmp)
    timo = np.array([abs(c["uhat2"]) / c["timoshenko"] - 1 for c in cmp])
    strain = np.array([(C_PLUS - C_MINUS) * c["dT"] for c in cmp])

    rs, dTs = at.spec.axes[0].values(), at.spec.axes[1].values()
    U = np.full((len(rs), len(dTs)), np.nan)
    T = np.full_like(U, np.nan)
    for c in cmp:
        i, j = rs.index(c["r"]), dTs.index(c["dT"])
        U[i, j], T[i, j] = -c["uhat2"], (abs(c["uhat2"]) / c["timoshenko"] - 1) / ((C_PLUS - C_MINUS) * c["dT"])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11.5, 4.4))
    X, Y = np.meshgrid(dTs, rs)
    m = a1.pcolormesh(X, Y, U, shading="nearest", cmap="viridis")
    fig.colorbar(m, ax=a1, label=r"$-\hat u_2$ [1/mm]")
    cs = a1.contour(X, Y, [[timoshenko(r, dT) for dT in dTs] for r in rs], levels=6, colors="w", linewidths=0.8)
    a1.clabel(cs, fontsize=6)
    a1.set_yscale("log")
    a1.set_xlabel(r"$\Delta T$ [K]")
    a1.set_ylabel(r"thickness ratio $h^+/h^-$")
    a1.set_title(f"atlas: {len(res.rows)} points, {res.stats['nlps_built']} NLP; white: (5.37)", fontsize=9)
    for i in range(0, len(rs), max(1, len(rs) // 6)):
        a2.plot(dTs, T[i], "o-", ms=3, label=f"h+/h- = {rs[i]:.3g}")
    a2.set_xlabel(r"$\Delta T$ [K]")
    a2.set_ylabel(r"$(|\hat u_2| / \hat u_{Timo} - 1) / ((c^+ - c^-)\Delta T)$")
    a2.set_title("departure from Timoshenko's (5.37): first order in the strain mismatch", fontsize=9)
    a2.legend(fontsize=7)
    fig.suptitle(f"Bimetal atlas: |uhat2 / (5.16) - 1| <= {err_516:.1e} at every point")
    path = save_figure(fig, out_dir / "atlas_bimetal.png")
    print(f"wrote {path}; {len(res.rows)} points ({res.stats['failed']} failed), {res.stats['nlps_built']} NLP built")
    print(f"max relative difference: atlas vs (5.16) {err_516:.1e}, atlas vs energy route {err_energy:.1e}, "
          f"(5.16) vs energy route {routes:.1e}")
    print(f"Timoshenko (5.37): |uhat2|/u_Timo - 1 between {timo.min():.2e} and {timo.max():.2e}; "
          f"divided by (c+ - c-) dT between {(timo / strain).min():.3f} and {(timo / strain).max():.3f}")
    return {"path": path, "result": res, "compare": cmp, "err_516": err_516, "err_energy": err_energy,
            "routes": routes, "timoshenko": timo, "strain": strain}


if __name__ == "__main__":
    main(*sys.argv[1:])
