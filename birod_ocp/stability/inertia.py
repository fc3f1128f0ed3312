"""The birod's kinetic energy and its consistent mass matrix on the collocation mesh (issue 25),
for the vibration modes (birod_ocp.stability.modes).

Mass lives on the sub-rods: rods.<r>.inertia = {line_density rho A, rotary [i1, i2, i3]} per unit
length of the sub-rod's stress-free (grown) reference state, i.e. growth adds material at the
stated density (for a mass-conserving growth such as thermal expansion give rho A / gamma). Per
unit sigma (s0 = L0- sigma, dS+-/ds0 from the growth maps, growth.py) the kinetic energy density is

    T = L0- sum_{r = -, +} dS^r/ds0 (1/2 rho A^r |v^r|^2 + 1/2 w^r . diag(i^r) w^r)            (1)

with v^r the velocity of sub-rod r's centreline and w^r its director frame's angular velocity in
its own director components (d1, d2, d3). Both follow from the configuration states' rates xd:
  planar   r^- = r - a beta d1, r^+ = r + a (1 - beta) d1 (3.16), d1' = -theta' d3 in time as in
           sigma: v^- = rd + a beta thd d3, v^+ = rd - a (1 - beta) thd d3; w^+- = thd about d2
           (= e_z; the planar model's bending moment of area is I2: planar reads i2);
  spatial  r = r^-, E^- from the quaternion q: Omega = 2 vec(conj(q) qd) / |q|^2 (body, E^-),
           w^- = D^- components of Omega, w^+ = D^+ components of Omega + thd e1 (E^+ = R(e1, theta)
           E^-), v^- = rd, v^+ = rd + a R(q) (Omega x e1) (r^+ = r^- + a e1).
(1) is a quadratic form T = 1/2 xd^T W(x) xd; W (nx, nx) is its Hessian in xd, a CasADi Function
of the states and a few pointwise data (dS-/ds0, dS+/ds0, a, beta, phi-, phi+).

Consistent mass matrix: the configuration states of interval i are the Lagrange polynomials of
its nodes, so int_0^1 T dsigma = 1/2 qd^T M qd with
    M[(k, a), (j, b)] = h_i sum_g w_g/2 l_k(tau_g) l_j(tau_g) W_ab(x(sigma_g))              (2)
on the d + 1 Gauss-Legendre points of each interval (exact for constant W: degree 2d), in the
scaled unknowns of q (EnergyFormulation.index: node-major, state-minor) as the stability metric
(formulation.py) is: the strains, X_N and the non-kinematic states carry no mass.

The CasADi Functions of (1) for one transcription (its model's rates, the density, the pointwise
data and their maps over a given number of points) are one InertiaKernel, built on the first
request and held by KERNELS weakly in the transcription, as stability/cache.py holds the
formulation: a sweep's steps reuse them, and they go with their Problem.
"""
from __future__ import annotations

import threading
import weakref

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..colloc.scheme import lagrange_basis
from ..growth import growth_maps
from ..models import registry
from ..models.base import sample_outputs

__all__ = ["NoInertia", "rod_inertia", "kinetics", "InertiaKernel", "KERNELS", "mass_matrix", "mass_matrices",
           "total_mass", "pointwise_data", "AUX"]

AUX = ("dS_minus", "dS_plus", "a", "beta", "phi_minus", "phi_plus")  # W's pointwise data, in order


class NoInertia(ValueError):
    """The scene gives a sub-rod no mass: .keypath names the key to add."""

    def __init__(self, keypath: str):
        super().__init__(f"{keypath}: a mass per volume (with a section) or 'line_density' (mass per length)")
        self.keypath = keypath


def rod_inertia(data: dict) -> dict:
    """{rod: (rho A, [i1, i2, i3])} of the scene's normalised data, or NoInertia."""
    out = {}
    for k in ("minus", "plus"):
        inert = data["rods"][k].get("inertia")
        if inert is None:
            raise NoInertia(f"rods.{k}.density")
        out[k] = (float(inert["line_density"]), np.asarray(inert["rotary"], float))
    return out


def kinetics(model_name: str, x_names: tuple):
    """The model's Kinetics capability (models/spec.py), or ValueError saying why there are no
    vibration modes (no capability, or a state its rates need is not a state of this scene)."""
    kin = registry.spec(model_name).kinetics
    if kin is None:
        raise ValueError(f"vibration modes need a planar or spatial birod, found model {model_name!r}")
    for state, why in kin.requires.items():
        if state not in x_names:
            raise ValueError(why)
    return kin


def _rates_function(model_name: str, x_names: tuple) -> ca.Function:
    """(x (nx,), xd (nx,), aux (len(AUX),)) -> (v-, v+, w-, w+) (3 each): the sub-rods' velocities
    and director-frame angular velocities for the states' rates xd (physical units; the model's
    Kinetics.rates)."""
    kin = kinetics(model_name, x_names)
    nx = len(x_names)
    x, xd, aux = ca.SX.sym("x", nx), ca.SX.sym("xd", nx), ca.SX.sym("aux", len(AUX))
    outs = kin.rates(x, xd, list(x_names), aux)
    return ca.Function("birod_rates", [x, xd, aux], list(outs), ["x", "xd", "aux"], ["v_minus", "v_plus",
                                                                                  "w_minus", "w_plus"])


def _density_function(rates: ca.Function, x_names: tuple, config: tuple) -> ca.Function:
    """(x, aux, inertia (8,) = [rho A-, i-, rho A+, i+]) -> (2 c, c): the Hessian in the rates of
    the configuration states `config` (c of them; the others carry no mass) of (1) divided by L0-
    (per unit s0), stacked over that of its rho A terms alone: the mass matrix's only data, in as
    few numbers as a mapped call returns (its conversion to numpy costs per entry)."""
    nx = len(x_names)
    x, xd, aux, c = ca.SX.sym("x", nx), ca.SX.sym("xd", nx), ca.SX.sym("aux", len(AUX)), ca.SX.sym("inertia", 8)
    vm, vp, wm, wp = rates(x, xd, aux)
    Tt = aux[0] * 0.5 * c[0] * ca.dot(vm, vm) + aux[1] * 0.5 * c[4] * ca.dot(vp, vp)
    Tr = aux[0] * 0.5 * ca.dot(wm, c[1:4] * wm) + aux[1] * 0.5 * ca.dot(wp, c[5:8] * wp)
    qd = ca.vertcat(*[xd[x_names.index(n)] for n in config])
    Wt = ca.hessian(Tt, qd)[0]
    return ca.Function("kinetic_density", [x, aux, c], [ca.densify(ca.vertcat(Wt + ca.hessian(Tr, qd)[0], Wt))])


def _aux_function(model) -> ca.Function:
    """(sigma, p) -> the pointwise data AUX but beta (growth maps, attachment distance and the
    sections' polar angles as the model builds them)."""
    s, P = ca.SX.sym("sigma"), model.bvp_cached.p
    s0 = model.L0m * s
    gm = growth_maps(model.data, s0, model.env)
    att = model.data["attachment"]
    a = att["distance"].casadi(**model.env)
    pol = att.get("polar_angle") or {}
    phi = [pol[k].casadi(s0=at, **model.env) if pol.get(k) is not None else 0.0
           for k, at in (("minus", s0), ("plus", gm.s0_plus))]
    return ca.Function("inertia_aux", [s, P], [ca.vertcat(gm.dS_minus, gm.dS_plus, a, 0.0, *phi)])


class InertiaKernel:
    """The Functions of (1) for one transcription: `rates` (_rates_function), `density`
    (_density_function over its configuration states), `aux` (the pointwise data), and
    map(name, size): one of them mapped over `size` points, built once per size (creating a map
    costs as much as evaluating it on a small mesh; a sweep asks for the same sizes at every step).
    Holds no reference to the model or the transcription (KERNELS keys on the transcription)."""

    def __init__(self, model, x_names: tuple, config: tuple):
        self.rates = _rates_function(model.name, tuple(x_names))
        self.density = _density_function(self.rates, tuple(x_names), tuple(config))
        self.aux = _aux_function(model)
        self._maps: dict = {}
        self._lock = threading.Lock()

    def map(self, name: str, size: int) -> ca.Function:
        with self._lock:
            fn = self._maps.get((name, size))
            if fn is None:
                fn = self._maps[(name, size)] = getattr(self, name).map(int(size))
            return fn


class KernelCache:
    """Transcription -> InertiaKernel, built on the first request (kinetics' ValueError then, if the
    model has no Kinetics capability); weak in the transcription (stability/cache.py's pattern)."""

    def __init__(self):
        self._kernels: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._lock = threading.Lock()

    def get(self, problem) -> InertiaKernel:
        tr, bvp = problem.solver.tr, problem.bvp
        with self._lock:
            kernel = self._kernels.get(tr)
            if kernel is None:
                config = tuple(n for n in bvp.x_names if n in bvp.config_names)
                kernel = self._kernels[tr] = InertiaKernel(problem.model, tuple(bvp.x_names), config)
            return kernel

    def __len__(self) -> int:
        return len(self._kernels)


KERNELS = KernelCache()  # the process's kernels (one per live transcription)


def gauss_points(mesh, degree: int):
    """(sigma (N (d+1),), weights (N (d+1),) of int_0^1, tau (d+1,)): d + 1 Gauss-Legendre points
    per interval, interval-major."""
    xg, wg = np.polynomial.legendre.leggauss(degree + 1)
    tau, h = 0.5 * (xg + 1), np.diff(mesh)
    return (mesh[:-1, None] + h[:, None] * tau[None, :]).ravel(), (h[:, None] * 0.5 * wg[None, :]).ravel(), tau


def pointwise_data(problem, result, sigma) -> np.ndarray:
    """AUX (len(AUX), m) at sigma: growth, distance and polar angles (InertiaKernel.aux); beta the
    planar model's output (an unknown constant for a diagonal beta, one constant along the rod
    (3.10): read at mid-rod), 0 in 3D (r = r^-)."""
    model, bvp = problem.model, problem.bvp
    fn = KERNELS.get(problem).map("aux", sigma.size)
    aux = np.asarray(fn(sigma[None, :], bvp.p_at(result.p, sigma)), float)
    beta = registry.spec(model.name).kinetics.beta_output
    if beta is not None:
        aux[3] = float(np.asarray(sample_outputs(model, result, np.array([0.5]), (beta,))[beta]).ravel()[0])
    return aux


def mass_matrix(problem, form, result, part: str | None = None) -> sp.csc_matrix:
    """M (n, n) of (2) in the scaled configuration unknowns q of `form` (EnergyFormulation of the
    problem's transcription), at the equilibrium `result`; NoInertia if a sub-rod has no mass.
    part: None (all of (1)), 'translation' (its rho A terms) or 'rotation' (the rotary ones)."""
    M, Mt, _ = mass_matrices(problem, form, result)
    return {None: M, "translation": Mt, "rotation": (M - Mt).tocsc()}[part]


def mass_matrices(problem, form, result) -> tuple:
    """(M, M_translation, the birod's mass) of (2), from one evaluation of the kinetic density at
    the Gauss points and one assembly of both matrices (the mass: int rho A dS over both sub-rods
    on the same quadrature)."""
    inertia = rod_inertia(problem.model.data)
    c = np.concatenate([[inertia["minus"][0]], inertia["minus"][1], [inertia["plus"][0]], inertia["plus"][1]])
    tr = problem.solver.tr
    sig, wq, tau = gauss_points(tr.mesh, tr.scheme.degree)
    X = result.trajectory.x(sig)  # (nx, N (d+1)) physical
    aux = pointwise_data(problem, result, sig)
    fn = KERNELS.get(problem).map("density", sig.size)
    W = fn(X, aux, np.tile(c[:, None], (1, sig.size))).full()  # (2 c, c G)
    mass = float(problem.model.L0m * np.sum(wq * (c[0] * aux[0] + c[4] * aux[1])))
    return _assemble(problem, form, W, wq, tau) + (mass,)


def _assemble(problem, form, W, wq, tau) -> tuple:
    """(M, M_translation) of (2) from W (2 c, c G) at the G Gauss points (InertiaKernel.density, mapped)."""
    tr, bvp = problem.solver.tr, problem.bvp
    sc, N = tr.scheme, tr.N
    d = sc.degree
    cx = np.array([n in bvp.config_names for n in bvp.x_names], bool)
    ncx, ncz = int(cx.sum()), sum(n in bvp.config_names for n in bvp.z_names)
    W = W.reshape(ncx, 2, ncx, wq.size, order="F").transpose(1, 3, 0, 2)  # [part, g, a, b]
    W = 0.5 * (W + W.transpose(0, 1, 3, 2))  # exactly symmetric blocks: M = M^T with no sparse sum
    D = bvp.x_scale[cx]
    W = W * (problem.model.L0m * D[None, None, :, None] * D[None, None, None, :] * wq[None, :, None, None])
    Lg, _ = lagrange_basis(sc.nodes, tau)  # (d+1, d+1): l_k(tau_g)
    W = W.reshape(2, N, d + 1, ncx, ncx)
    blocks = np.einsum("kg,jg,pigab->pikajb", Lg, Lg, W)  # (2, N, d+1, ncx, d+1, ncx)
    per = (d + 1) * ncx + d * ncz
    loc = np.arange((d + 1) * ncx)
    n = N * per + ncx
    if n != form.n:
        raise AssertionError(f"mass matrix of {n} unknowns against the formulation's {form.n}")
    # the blocks are disjoint and each interval's rows contiguous: CSC straight from the blocks
    # (column j of interval i holds rows i per + loc), no COO sort
    nb = loc.size
    indices = np.broadcast_to(np.arange(N)[:, None, None] * per + loc[None, None, :], (N, nb, nb)).ravel()
    indptr = np.zeros(n + 1, np.int64)
    cols = (np.arange(N)[:, None] * per + loc[None, :]).ravel()
    indptr[cols + 1] = nb
    indptr = np.cumsum(indptr)
    out = []
    for part in blocks.reshape(2, N, nb, nb):
        data = part.transpose(0, 2, 1).ravel()  # column-major within each block (symmetric anyway)
        out.append(sp.csc_matrix((data, indices, indptr), shape=(n, n)))
    return tuple(out)


def total_mass(problem, result) -> float:
    """int rho A dS over both sub-rods (mass units), on the same quadrature as M."""
    inertia = rod_inertia(problem.model.data)
    sig, wq, _ = gauss_points(problem.solver.tr.mesh, problem.solver.tr.scheme.degree)
    aux = pointwise_data(problem, result, sig)
    return float(problem.model.L0m * np.sum(wq * (inertia["minus"][0] * aux[0] + inertia["plus"][0] * aux[1])))
