"""Sub-rod tension laws n3 = k(alpha) (paper (4.7), (4.11), (4.17)), shared by every model.

Each law is built from a rod's normalized scene entry and evaluated at that rod's own initial arc
length s0 and growth time t (CasADi or float). `stiffness` is dn3/dalpha at alpha = 1 (the small
strain stretching stiffness: EA for linear, 3 mu for neo-Hookean and Fung).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Linear", "NeoHookean", "Fung", "tension_law", "tension_energy", "LinearBending", "bending_law",
           "PlanarRodLaw", "planar_rod_law"]


@dataclass(frozen=True)
class Linear:
    EA: object

    def n3(self, alpha):  # (4.7)
        return self.EA * (alpha - 1)

    @property
    def stiffness(self):
        return self.EA


@dataclass(frozen=True)
class NeoHookean:
    mu: object

    def n3(self, alpha):  # (4.11)
        return self.mu * (alpha**2 - 1 / alpha)

    @property
    def stiffness(self):
        return 3 * self.mu


@dataclass(frozen=True)
class Fung:
    mu: object
    nu: object

    # exponent cap: exp(60) ~ 1e26 is far beyond any physical stretch but keeps IPOPT's trial
    # points (a poor guess, a long step) finite instead of overflowing to inf (issue 6)
    EXP_CAP = 60.0

    def n3(self, alpha):  # (4.17): neo-Hookean times exp(nu (alpha^2 + 2/alpha - 3))
        return self.mu * (alpha**2 - 1 / alpha) * ca.exp(ca.fmin(self.nu * (alpha**2 + 2 / alpha - 3), self.EXP_CAP))

    @property
    def stiffness(self):
        return 3 * self.mu


def tension_law(rod: dict, s0, env: dict):
    """The tension law of a normalized rod entry at s0; ``env``: the growth time 't' and the
    NLP parameters by name (numbers or CasADi symbols)."""
    law = rod["tension_law"]
    env = {**env, "s0": s0}
    kind = law["kind"]
    if kind == "linear":
        return Linear(rod["stiffness"]["stretch"].casadi(**env))
    if kind == "neo_hookean":
        return NeoHookean(law["mu"].casadi(**env))
    if kind == "fung":
        return Fung(law["mu"].casadi(**env), law["nu"].casadi(**env))
    raise ValueError(f"unknown tension law {kind!r}")


# --- energies (for summaries: energy comparisons of branches) ---------------------------------
_XG, _WG = np.polynomial.legendre.leggauss(12)


def tension_energy(law, alpha):
    """W(alpha) = int_1^alpha n3(a) da by 12-point Gauss quadrature (exact for the polynomial
    parts, ~1e-12 relative for Fung at the stretches of interest)."""
    mid, half = 0.5 * (alpha + 1), 0.5 * (alpha - 1)
    return half * sum(w * law.n3(mid + half * x) for x, w in zip(_XG, _WG))


@dataclass(frozen=True)
class LinearBending:
    """m2 = EI (u2 - uhat2) per unit of the rod's own reference length ((2.20), (5.32))."""

    EI: object
    uhat: object

    def m2(self, u):
        return self.EI * (u - self.uhat)

    def energy(self, u):
        return 0.5 * self.EI * (u - self.uhat) ** 2

    @property
    def stiffness(self):
        return self.EI


def bending_law(rod: dict, s0, env: dict, component: str = "u2", stiffness: str = "bend"):
    env = {**env, "s0": s0}
    return LinearBending(rod["stiffness"][stiffness].casadi(**env), rod["intrinsic"][component].casadi(**env))


@dataclass(frozen=True)
class PlanarRodLaw:
    """A sub-rod's planar law (5.4)-(5.5): n3 = k(alpha) + C (u - uhat), m2 = EI (u - uhat) + C (alpha - 1),
    from the energy W(alpha) + C (alpha - 1)(u - uhat) + EI (u - uhat)^2 / 2 per unit reference
    length. `tension` is None for an inextensible rod (alpha = 1, n3 a reaction)."""

    tension: object
    bending: LinearBending
    coupling: object = 0.0

    def n3(self, alpha, u):
        return self.tension.n3(alpha) + self.coupling * (u - self.bending.uhat)

    def m2(self, alpha, u):
        return self.bending.m2(u) + self.coupling * (alpha - 1)

    def energy(self, alpha, u):
        if self.tension is None:
            return self.bending.energy(u)
        return (tension_energy(self.tension, alpha) + self.coupling * (alpha - 1) * (u - self.bending.uhat)
                + self.bending.energy(u))

    @property
    def params(self):
        vals = [self.bending.EI, self.bending.uhat, self.coupling]
        return vals + (list(vars(self.tension).values()) if self.tension is not None else [])


def planar_rod_law(rod: dict, s0, env: dict, inextensible: bool) -> PlanarRodLaw:
    C = rod["stiffness"].get("coupling")
    return PlanarRodLaw(None if inextensible else tension_law(rod, s0, env), bending_law(rod, s0, env),
                        C.casadi(**{**env, "s0": s0}) if C is not None and not inextensible else 0.0)
