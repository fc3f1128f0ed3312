"""Figures for solved scenes (headless: the Agg backend)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_result"]


def plot_result(problem, result, data: dict, out_dir: Path) -> list[str]:
    fn = PLOTTERS.get(problem.scene.model)
    return fn(problem, result, data, Path(out_dir)) if fn else []


def _line(problem, result, data, out_dir):
    u = problem.scene.data["units"]
    Lu, Fu = u["length"], u["force"]
    s0 = data["s0"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(s0, data["N3"], "k-", label="birod $N_3$")
    a1.plot(s0, data["n3_minus"], "b--", label="minus rod $n_3^-$")
    a1.plot(s0, data["n3_plus"], "r-.", label="plus rod $n_3^+$")
    a1.set_xlabel(f"initial arc length $S_0^-$ [{Lu}]")
    a1.set_ylabel(f"tension [{Fu}]")
    a1.legend()
    a1.set_title("Tensions (4.4)")
    a2.plot(s0, data["alpha"], "k-", label=r"birod $\alpha$")
    a2.plot(s0, data["alpha_minus"], "b--", label=r"$\alpha^-$")
    a2.plot(s0, data["alpha_plus"], "r-.", label=r"$\alpha^+$")
    a2.set_xlabel(f"initial arc length $S_0^-$ [{Lu}]")
    a2.set_ylabel("elastic stretch [-]")
    a2.legend()
    a2.set_title("Stretches (4.2)")
    fig.suptitle(f"{problem.scene.name}: line birod, status {result.status}")
    fig.tight_layout()
    fig.savefig(out_dir / "line.png", dpi=120)
    plt.close(fig)
    return ["line.png"]


PLOTTERS = {"line": _line}
