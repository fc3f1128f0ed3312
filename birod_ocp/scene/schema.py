"""The scene format: every key, its meaning, default and check; and the top-level validator.

A scene is one YAML document; a file may hold several separated by ``---``.  Numbers may be
written as YAML numbers or numeric strings (``1e-3``); "expr(s0, t)" means a number or a
safe expression string (see :mod:`birod_ocp.expr`) in the rod's own initial arc length ``s0``
and the growth time ``t``; "> 0 on the rod" means checked at 257 points s0 in [0, L0] at
``t = growth.time``.  Unknown keys, nan/inf, duplicate keys and keys a model does not use are
errors.  Booleans are ``true``/``false`` only.

Top level
=========
==============  ========================  ==========  ===========================================
key             value                     default     meaning
==============  ========================  ==========  ===========================================
name            string                    'birod'     scene name (used for output files)
model           line | planar | spatial   required    which birod model (paper Secs. 4, 5, 6)
units           mapping                   m, N, K     ``length``, ``force``, ``temperature`` labels
rods            mapping                   required    exactly ``minus`` and ``plus``
attachment      mapping                   (see below) required for planar and spatial
growth          mapping                   no growth   growth time and stretches
loads           mapping                   no loads    distributed loads
boundary        mapping | closed          required    end conditions; ``closed``: a ring (planar)
solve           mapping                   defaults    discretisation and IPOPT settings
outputs         mapping                   defaults    samples and plots
sweep           mapping                   none        free-form, validated by the sweep driver
atlas           mapping                   none        free-form, validated by birod atlas
==============  ========================  ==========  ===========================================

rods.minus / rods.plus
======================
==================  ====================  =========  ==========================================
key                 value                 default    meaning
==================  ====================  =========  ==========================================
length              number > 0            required   initial reference length L0+-
inextensible        bool                  false      no stretch unknown for this rod
stiffness           mapping               --         either this, or section + material
section             mapping               --         cross-section; alone it only gives the
                                                     area A (section_area, e.g. for the
                                                     effective Young's modulus)
material            mapping               --         elastic moduli (needs a section)
tension_law         see below             linear     uniaxial law n3(alpha)
intrinsic           {u1, u2, u3}          0, 0, 0    intrinsic Darboux vector per unit reference
                                                     length, expr(s0, t); line: not used;
                                                     planar: u2 only
density             number > 0            --         mass per volume (needs a section): rho A and
                                                     rho [I1, I2, I1 + I2]; birod modes only
line_density        number > 0            --         mass per length rho A (or density)
rotary_inertia      number or [i1,i2,i3]  --         rotary inertia per length (wins if given)
==================  ====================  =========  ==========================================

``stiffness`` (each expr(s0, t), > 0 on the rod, all optional): ``stretch`` EA; ``bend`` (EI)
(planar: in-plane bending; spatial: (EI)1); ``bend_ratio`` b = (EI)2/(EI)1 (spatial, default 1)
or ``bend2`` (EI)2 (spatial); ``twist_ratio`` Gamma = muJ/(EI)1 or ``twist`` muJ (spatial);
``coupling`` C (planar; any sign, |C| < sqrt(stretch * bend)): n3 += C (u2 - uhat2), m2 += C (alpha - 1).
Needed: line: stretch for an extensible rod (or a tension law with mu); planar: stretch
(unless inextensible) and bend; spatial: stretch (unless inextensible), bend, twist.

``section``: ``{shape: rectangle, width: w, thickness: h}`` (A = wh; planar I = wh^3/12, the
thickness lying in the plane of bending along d1; spatial I1 = hw^3/12, I2 = wh^3/12,
J = ab^3 (1/3 - 0.21 (b/a)(1 - b^4/(12 a^4))) with a = max(w, h), b = min(w, h));
``{shape: circle, radius: R}`` (A = pi R^2, I = pi R^4/4, J = pi R^4/2);
``{shape: annulus, inner: Ri, outer: Ro}`` (0 <= Ri < Ro).
``material``: ``youngs_modulus`` E > 0 (required); ``poisson_ratio`` nu in (-1, 0.5]
(default 0.5) or ``shear_modulus`` G > 0; G = E/(2(1+nu)).
Derived: stretch = EA, bend = EI (planar) / EI1 (spatial), bend2 = EI2, twist = GJ.

``tension_law``: ``linear`` | ``neo_hookean`` | ``{neo_hookean: {mu}}`` (4.11) |
``{fung: {mu, nu}}`` (4.17).  ``mu`` expr(s0, t) > 0, default stretch/3 (so the small-strain
modulus equals EA); ``nu`` expr(s0, t) >= 0, required for fung.

attachment
==========
============  ===============================  ===================  ==========================
key           value                            default              meaning
============  ===============================  ===================  ==========================
distance      expr(t) > 0                      required (planar,    a, distance between the
                                               spatial); line: --   centrelines
gluing        proportional | expr(s0)          proportional         G0(s0-): G0(0) = 0,
                                                                    G0(L0-) = L0+, increasing;
                                                                    proportional: (L0+/L0-) s0
centreline    number in [0, 1] | diagonal      planar: diagonal;    beta locating the birod
                                               spatial: 0.5         centreline
polar_angle   {minus, plus} expr(s0, t)        0, 0                 phi0+- (spatial only;
                                                                    planar: pi/2, pi/2)
glue          free | rigid | {rigid: {theta}}  free                 (spatial only; planar is
              | {elastic: {stiffness: k>0}}                         rigid with theta = 0)
              | {elastic: {potential: expr(theta, s0, t)}}
============  ===============================  ===================  ==========================

growth
======
``time`` (number, default 0): growth time t.  ``minus`` / ``plus``: ``{stretch: gamma}``
(expr(s0, t) > 0 on that rod) or ``{thermal: c}`` (gamma = 1 + c t); default gamma = 1.

loads
=====
``force``: distributed force per unit reference length, expr(s0, t) components: line 1,
planar [fx, fy], spatial [fx, fy, fz].  ``moment``: planar one, spatial [3]; line: not used.
Absent ``loads`` means no load terms; a load whose components are all exactly 0 is dropped.

boundary
========
``start`` and ``end`` (both required), or ``closed`` (planar ring, paper App. C).  An end is
a string -- line: ``fixed`` | ``free``; planar/spatial: ``clamped`` (= ``fixed``) | ``pinned``
| ``free`` -- or a mapping of: ``position`` (line number; planar [x, y]; spatial [x, y, z];
null = the reference position), ``force`` (same shape, applied on the birod), ``angle``
(planar, tangent angle in radians; null = reference), ``moment`` (planar number; spatial
[3]).  position XOR force (line: exactly one); planar angle XOR moment; a missing pair
defaults to force 0 / moment 0.

solve
=====
``scheme`` legendre | radau (legendre); ``degree`` int 1..9 (4); ``intervals`` int >= 1
(40); ``mesh`` strictly increasing list from 0 to 1 (overrides intervals); ``tolerance``
> 0 (1e-9); ``max_iter`` int >= 1 (500); ``target_error`` > 0 (none); ``branches``
one | all (spatial only, one); ``method`` auto | newton | ipopt (auto: damped Newton for
square equilibrium systems, IPOPT if it fails; design problems always IPOPT); ``ipopt`` raw
IPOPT options, scalar values ({});
``homotopy`` auto | off | {mode: auto | off, max_steps: int >= 1 (24), min_step: number in
(0, 1) (1/64)} (auto): a failed cold solve is retried by continuation from an easier scene
(plus-rod moduli geometric from the minus rod's, then loads 0 -> 1; birod_ocp.strategy.homotopy).
``guess`` path of a guess.npz to start from, relative to the scene file (none;
birod_ocp.post.guessfile).
``stability`` on | off (on): the index of the equilibrium (number of unstable directions of the
second variation of the energy on the constraint manifold) and its lowest eigenvalues, in
result.json ``stability`` (birod_ocp.stability); an unstable equilibrium stays ``success`` and
says so in its message. ``descend`` bool (false): when the equilibrium is unstable, perturb
along its unstable mode, minimise the energy on the constraint manifold and re-solve, to a stable
neighbour (birod_ocp.stability.descend.descend_result; ``birod solve --descend``); result.json
``stability.descended`` gives the original and the new index.
``threads`` auto | int >= 1 (1): BLAS threads of MUMPS, SuperLU and ARPACK (birod_ocp.threads;
the environment variable ``BIROD_THREADS`` wins; auto: one thread below 10^6 unknowns).

outputs
=======
``samples`` int >= 2 (201); ``plots`` bool (true); ``figures`` list of strings ([]).

Normalized data (``Scene.data``)
================================
::

    {'name', 'model', 'units': {'length', 'force', 'temperature'},
     'rods': {'minus'|'plus': {'length': float, 'inextensible': bool,
              'stiffness': {'stretch', 'bend', 'bend2', 'twist'}: Expr | None,
              'tension_law': {'kind': 'linear'|'neo_hookean'|'fung', 'mu', 'nu': Expr | None},
              'intrinsic': {'u1', 'u2', 'u3'}: Expr, 'section_area': float | None}},
     'attachment': {'distance': Expr | None,
                    'gluing': {'kind': 'proportional'|'expression', 'map': Expr in s0},
                    'centreline': float | 'diagonal' | None,
                    'polar_angle': {'minus', 'plus'}: Expr,
                    'glue': {'kind': 'free'|'rigid'|'elastic', 'theta': Expr | None,
                             'stiffness': float | None, 'potential': Expr | None}},
     'growth': {'time': float, 'minus'|'plus': {'stretch': Expr,
                'form': 'default'|'stretch'|'thermal', 'coefficient': float | None}},
     'loads': {} or {'force': Expr | [Expr], 'moment': Expr | [Expr]},
     'boundary': {'closed': bool, 'start', 'end': {'kind': str, ...} | None},
     'solve': {'scheme', 'degree', 'intervals', 'mesh', 'tolerance', 'max_iter',
               'target_error', 'branches', 'method', 'ipopt',
               'homotopy': {'mode', 'max_steps', 'min_step'}, 'guess': str | None,
               'stability', 'descend', 'threads'},
     'outputs': {'samples', 'plots', 'figures'}, 'sweep': dict | None}

End dicts: line ``{kind, position}`` or ``{kind, force}``; planar one of position/force and
one of angle/moment; spatial one of position/force plus ``moment`` (``clamped`` has
``frame: None`` instead of a moment: the reference frame is held).
"""

from __future__ import annotations

from ..errors import join_keypath
from ..models import registry
from . import rules
from .attachment import check_attachment, check_growth, growth_time
from .fields import (REQUIRED, Ctx, Field, Spec, check_mapping, choice, plain, require_mapping,
                     string)
from .parameters import check_parameters_block
from .rods import check_rods
from .sections import UNITS, check_boundary, check_loads, check_outputs, check_solve

TOP = Spec({
    "name": Field(string, "birod"),
    "model": Field(lambda c, v, k: choice(*registry.names())(c, v, k), REQUIRED,
                   "a registered model (models/registry.py): line | planar | spatial"),
    "units": Field(lambda c, v, k: check_mapping(c, v, k, UNITS)),
    "rods": Field(lambda c, v, k: v),          # required: checked in order by check_rods
    "attachment": Field(lambda c, v, k: v),
    "growth": Field(lambda c, v, k: v),
    "loads": Field(lambda c, v, k: v),
    "boundary": Field(lambda c, v, k: v),      # required: checked in order by check_boundary
    "solve": Field(lambda c, v, k: v),
    "outputs": Field(lambda c, v, k: v),
    "sweep": Field(lambda c, v, k: plain(c, require_mapping(c, v, k), k)),
    "parameters": Field(lambda c, v, k: v),    # checked first by check_parameters_block
    "design": Field(lambda c, v, k: plain(c, require_mapping(c, v, k), k)),  # validated by birod design
    "atlas": Field(lambda c, v, k: plain(c, require_mapping(c, v, k), k)),   # validated by birod atlas
}, what="a scene mapping")


def validate(raw, ctx: Ctx, reuse: dict | None = None, sections=()) -> dict:
    """Validate one scene document ``raw`` and return the normalized data (see above).

    Sections are checked in dependency order: model, unused keys, growth time, rods,
    keys the model needs, attachment, growth, loads, boundary, solve, outputs, and then the
    model's own scene checks (its ModelSpec.checks).  The first error is raised; a missing
    required section is reported when its turn comes.

    ``reuse``: the data of a valid scene of which ``raw`` differs only in values read by
    ``sections`` (Scene.check_values): the other sections are taken from it and the checks of
    the keys' structure (unused, needed, promoted keys present) are skipped; the parameters
    block, the growth time and the model's checks always run.
    """
    again = lambda sec: reuse is None or sec in sections
    top = check_mapping(ctx, raw, "", TOP)
    symbols, keys = check_parameters_block(ctx, top["parameters"])
    ctx.params, ctx.declared = symbols, keys
    ctx.promote = tuple(dict.fromkeys(keys + tuple(ctx.promote)))  # the block's first, then drivers'

    model = ctx.model = top["model"]
    spec = registry.spec(model)
    ctx.rules = spec.schema
    if reuse is None:
        rules.check_unused(ctx, raw, model, registry.schema_rules())
    ctx.time = growth_time(ctx, top["growth"])
    rods = check_rods(ctx, top["rods"]) if again("rods") else reuse["rods"]
    if reuse is None:
        rules.check_needed(ctx, raw, model)
    checks = {
        "units": lambda: top["units"] or check_mapping(ctx, {}, "units", UNITS),
        "attachment": lambda: check_attachment(ctx, top["attachment"], rods),
        "growth": lambda: check_growth(ctx, top["growth"], rods),
        "loads": lambda: check_loads(ctx, top["loads"], rods),
        "boundary": lambda: check_boundary(ctx, top["boundary"]),
        "solve": lambda: check_solve(ctx, top["solve"]),
        "outputs": lambda: check_outputs(ctx, top["outputs"]),
    }
    data = {"name": top["name"], "model": model, "rods": rods}
    for sec, check in checks.items():  # in this order (the first error is the one reported)
        data[sec] = check() if again(sec) else reuse[sec]
    data = {k: data[k] for k in ("name", "model", "units", "rods", "attachment", "growth", "loads",
                                 "boundary", "solve", "outputs")}
    data.update(sweep=top["sweep"], design=top["design"], atlas=top["atlas"])
    missing = [k for k in ctx.promote if k not in ctx.promoted] if reuse is None else []
    if missing:
        ctx.fail(join_keypath("parameters", missing[0]) if missing[0] in keys else missing[0],
                 "a numeric value given in the scene at this key path (to make it an NLP parameter)",
                 found=f"no number at {missing[0]!r} (absent, or written as a string form such as 'free')")
    data["parameters"] = {"symbols": dict(symbols), "keys": tuple(ctx.promote), "catalog": dict(ctx.catalog)}
    fail = lambda keypath, expected, found, hint=None: ctx.fail(keypath, expected, found=found, hint=hint)
    for check in spec.checks:
        check(data, fail)
    return data


__all__ = ["validate", "TOP"]
