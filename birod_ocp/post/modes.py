"""The files of `birod modes` (issue 25): the K lowest vibration modes of one equilibrium
(birod_ocp.stability.modes.ModesReport), written under the output directory only, atomically.

modes.json   omega^2, omega (rad/time), frequency (cycles/time), rigid, the kinetic energy's
             shares (sub-rod translation / section rotation), effective mass fractions along x,
             y (, z), modal mass and strain energy at unit amplitude, per mode; units from the
             scene's `units:` (time in the unit that makes mass = force time^2 / length: s with N
             and m, density in kg/m^3; s with N and mm, density in t/mm^3).
modes.npz    the same numbers as arrays, sigma (m,), the equilibrium's sub-rod centrelines
             r_minus, r_plus (3, m), each mode's sub-rod displacements dr_minus, dr_plus (K, 3, m)
             at unit amplitude, and the modes in the configuration unknowns (vectors (n, K),
             unknown_names, unknown_sigma: EnergyFormulation.names / sigma).
modes.png    omega_k against k (rigid modes marked), and the first modes' displacements.
mode-KK.pvd  with the vtk format (in --out itself): a ParaView time series of one period per mode
             (FRAMES frames, time in the scene's time unit; a rigid or unstable mode: time = the
             phase / 2 pi), frames vtk/mode-KK-NN.vtu of the equilibrium displaced by
             AMPLITUDE L0- sin(phase) x the mode, with point data `displacement` (vectors at unit
             amplitude: Warp By Vector scales them freely).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..models import registry
from ..models.base import sample_outputs
from ..result import jsonable
from ..stability.modes import sub_rod_displacements
from .safewrite import atomic_write
from .writers.base import scene_beta
from .writers.vtk import write_pvd, write_vtu

__all__ = ["modes_block", "write_modes", "FRAMES", "AMPLITUDE"]
FRAMES = 24        # frames per period in a mode's VTK series
AMPLITUDE = 0.05   # the largest displacement drawn in the VTK frames, as a fraction of L0-


def modes_block(problem, result, rep) -> dict:
    """modes.json's content (module doc)."""
    u = problem.scene.data["units"]
    L, F = u["length"], u["force"]
    mass = f"{F} s^2/{L}"
    modes = []
    for k in range(rep.count):
        w2, w = float(rep.omega2[k]), float(rep.omega[k])
        modes.append({
            "mode": k + 1, "omega2": w2, "omega": None if not np.isfinite(w) else w,
            "frequency": None if not np.isfinite(w) else w / (2 * np.pi), "rigid": bool(rep.rigid[k]),
            "unstable": bool(w2 < 0 and not rep.rigid[k]),
            "kinetic_share": {n: float(v[k]) for n, v in rep.kinetic.items()},
            "mass_participation": {n: float(v[k]) for n, v in rep.participation.items()},
            "modal_mass": float(rep.modal_mass[k]), "strain_energy": float(rep.strain_energy[k])})
    st = result.stability or {}
    return jsonable({
        "scene": problem.scene.name, "model": problem.scene.model, "count": rep.count,
        "units": {"omega": "rad/s", "omega2": "1/s^2", "frequency": "Hz", "mass": mass, "modal_mass": mass,
                  "strain_energy": f"{F} {L}", "note": f"time in s when mass is in {mass} (force time^2/length)"},
        "total_mass": rep.mass, "omega_ref": rep.omega_ref,
        "rigid_tolerance": "|omega^2| <= 1e-6 omega_ref^2, omega_ref^2 = energy_scale / (mass L0^2)",
        "rigid_modes": int(np.count_nonzero(rep.rigid)), "released_gauges": list(rep.released),
        "amplitude": "modal_mass and strain_energy at a largest sub-rod displacement of 1 " + L,
        "modes": modes,
        "cumulative_mass_participation": {n: float(np.sum(v)) for n, v in rep.participation.items()},
        "stability_index": st.get("index"),
        "check": {"rayleigh_residual": rep.rayleigh_residual,
                  "what": "max |phi^T K phi - omega^2| / max |omega^2| over the modes (phi M-normalised)"},
        "mesh": {"intervals": int(problem.solver.tr.N), "degree": int(problem.solver.tr.scheme.degree),
                 "unknowns": rep.unknowns, "constraints": rep.constraints},
        "time_s": rep.time_s,
    })


def _shapes(problem, result, rep, sigma):
    """(dr_minus, dr_plus (K, 3, m)) at unit amplitude (the largest sub-rod displacement 1)."""
    dm, dp = sub_rod_displacements(problem, rep.form, result, rep.vectors, sigma)
    amp = np.maximum(np.linalg.norm(dm, axis=1).max(axis=1), np.linalg.norm(dp, axis=1).max(axis=1))
    amp = np.where(amp > 0, amp, 1.0)[:, None, None]
    return dm / amp, dp / amp


def write_modes(problem, result, rep, out: Path, samples: int = 201, plots: bool = True,
                vtk: bool = True, npz: bool = True) -> list[Path]:
    """Write the files of the module doc into `out`; the paths written."""
    out = Path(out)
    sigma = np.linspace(0.0, 1.0, samples)
    model = problem.scene.model
    eq = sample_outputs(problem.model, result, sigma)
    names = registry.spec(model).centrelines
    rm = _curve(eq, names["minus"])
    rp = _curve(eq, names["plus"])
    dm, dp = _shapes(problem, result, rep, sigma)
    block = modes_block(problem, result, rep)
    written = [atomic_write(out / "modes.json", lambda fh: fh.write(json.dumps(block, indent=2).encode()))]
    if npz:
        arrays = {"omega2": rep.omega2, "omega": rep.omega, "rigid": rep.rigid, "modal_mass": rep.modal_mass,
                  "strain_energy": rep.strain_energy, "sigma": sigma, "r_minus": rm, "r_plus": rp,
                  "dr_minus": dm, "dr_plus": dp, "vectors": rep.vectors,
                  "unknown_names": np.asarray(rep.form.names, str), "unknown_sigma": rep.form.sigma,
                  **{f"kinetic_{n}": v for n, v in rep.kinetic.items()},
                  **{f"participation_{n}": v for n, v in rep.participation.items()}}
        written.append(atomic_write(out / "modes.npz", lambda fh: np.savez(fh, **arrays)))
    if plots:
        from .modes_plot import plot_modes  # matplotlib only when figures are drawn

        written.append(plot_modes(problem, rep, sigma, dm, dp, out / "modes.png"))
    if vtk:
        written += _write_series(problem, rep, eq, sigma, dm, dp, out)
    return written


def _curve(data: dict, names) -> np.ndarray:
    m = len(np.asarray(data[names[0]]))
    return np.array([np.asarray(data[n], float) for n in names] + [np.zeros(m)] * (3 - len(names)))


def beta_c(eq: dict, model: str, beta: float):
    """The centreline's beta per sample (the model's beta output where it has one, Kinetics; else
    the drawn beta)."""
    out = registry.spec(model).kinetics.beta_output
    return beta if out is None else np.asarray(eq[out], float)


def _write_series(problem, rep, eq, sigma, dm, dp, out: Path) -> list[Path]:
    """vtk/mode-KK-NN.vtu and mode-KK.pvd per mode (module doc)."""
    d = out / "vtk"
    d.mkdir(exist_ok=True)
    model, beta = problem.scene.model, scene_beta(problem.scene)
    names, out_beta = registry.spec(model).centrelines, registry.spec(model).kinetics.beta_output
    A = AMPLITUDE * problem.model.L0m
    written = []
    for k in range(rep.count):
        w = float(rep.omega[k])
        period = 2 * np.pi / w if np.isfinite(w) and w > 0 else 2 * np.pi  # rigid / unstable: time = phase
        entries = []
        for j in range(FRAMES):
            phase = 2 * np.pi * j / FRAMES
            s = A * np.sin(phase)
            data = {"sigma": sigma}
            for rod, shape in (("minus", dm[k]), ("plus", dp[k])):
                for i, n in enumerate(names[rod]):
                    data[n] = np.asarray(eq[n], float) + s * shape[i]
            if out_beta is not None:  # planar: the centreline r = r^- + beta (r^+ - r^-), beta of the samples
                b = np.asarray(eq[out_beta], float)
                for i, n in enumerate(names["birod"]):
                    data[n] = data[names["minus"][i]] + b * (data[names["plus"][i]] - data[names["minus"][i]])
            # per point of the three curves (minus, plus, centreline: vtu_mesh's order)
            disp = np.hstack([dm[k], dp[k], dm[k] + beta_c(eq, model, beta) * (dp[k] - dm[k])]).T
            name = f"mode-{k + 1:02d}-{j:02d}.vtu"
            written.append(write_vtu(d / name, model, data, beta, point_data={"displacement": disp}))
            entries.append((period * j / FRAMES, f"vtk/{name}"))
        written.append(write_pvd(out / f"mode-{k + 1:02d}.pvd", entries))
    return written
