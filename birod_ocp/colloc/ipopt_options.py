"""`solve.ipopt` options checked against the installed CasADi/IPOPT before anything is built.

Why a probe, and why in a subprocess (issue 17): IPOPT validates option names only when a solver
is built (CasADi's "No such IPOPT option" RuntimeError, a traceback), option values only when it
runs (return status Invalid_Option, after a pointless homotopy), and a linear solver whose
library is absent or incompatible may crash the process while loading (linear_solver: ma97 ends
in a segmentation fault with CasADi 3.8's IPOPT). So the user's options are tried once on a
two-unknown equality-constrained NLP (it factorises a KKT matrix, so the linear solver is loaded
and used) in a child Python process; a crash there is reported as a refusal and never reaches
this process. The list of option names for "did you mean" is IPOPT's own documentation
(`print_options_documentation yes`, `print_advanced_options yes`), also read in a child.
Results are cached per process (one probe per distinct option set).
"""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
from functools import lru_cache

from ..errors import did_you_mean
from .ipopt_status import IpoptStatus

__all__ = ["probe_ipopt_options", "ipopt_option_names", "check_ipopt_options", "IpoptOptionProblem"]

PROBE_TIMEOUT_S = 120
# IPOPT options that write or read a file of the given name, anywhere (its option list: output_file,
# file_print_level and file_append write the log file; option_file_name reads an options file,
# which may itself set output_file). Refused rather than confined under --out: `birod validate`
# and the probe must write nothing, every solve of a sweep or atlas would rewrite the same log,
# and IPOPT lower-cases the name it is given. birod's own log is -v; result.json has the status.
FILE_OPTIONS = ("output_file", "file_print_level", "file_append", "option_file_name")
# options IPOPT accepts but does not document (suppress the banner)
UNDOCUMENTED = ("sb",)

_PROBE = r"""
import json, sys
import casadi as ca
opts = json.loads(sys.argv[1])
x = ca.SX.sym("x", 2)
nlp = {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 2, "g": x[0] + x[1]}
base = {"print_level": 5, "sb": "yes", "option_file_name": ""}  # IPOPT explains refusals on stdout (read by the parent)
try:
    s = ca.nlpsol("probe", "ipopt", nlp, {"ipopt": {**base, **opts}, "print_time": False,
                                          "error_on_fail": False})
except Exception as exc:
    print("\n@@" + json.dumps({"error": str(exc)}), file=sys.stderr)
    sys.exit(0)
s(x0=[0, 0], lbg=3, ubg=3)
print("\n@@" + json.dumps({"status": s.stats()["return_status"]}), file=sys.stderr)
"""

_DOC = r"""
import casadi as ca
x = ca.SX.sym("x")
s = ca.nlpsol("doc", "ipopt", {"x": x, "f": x ** 2},
              {"ipopt": {"print_options_documentation": "yes", "print_advanced_options": "yes",
                         "sb": "yes", "max_iter": 0, "option_file_name": ""},
               "print_time": False, "error_on_fail": False})
s(x0=0)
"""


class IpoptOptionProblem(Exception):
    """An option set the installed IPOPT refuses: `key` (option name or None), `expected`, `found`, `hint`."""

    def __init__(self, key, expected, found, hint=None):
        self.key, self.expected, self.found, self.hint = key, expected, found, hint
        super().__init__(f"{key}: expected {expected}, found {found}" + (f" ({hint})" if hint else ""))


def _run(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=PROBE_TIMEOUT_S)


@lru_cache(maxsize=1)
def ipopt_option_names() -> tuple:
    """Every option name the installed IPOPT documents (advanced ones included), sorted."""
    try:
        out = _run(_DOC).stdout
    except (OSError, subprocess.SubprocessError):
        return UNDOCUMENTED
    names = set(re.findall(r"^([a-z][a-z0-9_]*)\s{2,}\S", out, flags=re.M))
    return tuple(sorted(names | set(UNDOCUMENTED)))


@lru_cache(maxsize=64)
def _probe(items: tuple) -> dict:
    try:
        cp = _run(_PROBE, json.dumps(dict(items)))
    except subprocess.TimeoutExpired:
        return {"timeout": True}
    if cp.returncode < 0 or cp.returncode > 128:  # killed by a signal: the process crashed
        sig = -cp.returncode if cp.returncode < 0 else cp.returncode - 128
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        return {"crash": name}
    marker = cp.stderr.rfind("@@")
    if marker < 0:
        return {"error": (cp.stderr.strip().splitlines() or ["no output"])[-1], "log": cp.stdout}
    rec = json.loads(cp.stderr[marker + 2:].strip())
    rec["log"] = cp.stdout
    return rec


def _typed(value):
    """YAML booleans become IPOPT's yes/no strings (IPOPT has no boolean options)."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    return value


def probe_ipopt_options(options: dict) -> None:
    """Raise IpoptOptionProblem if the installed IPOPT would refuse (or crash on) `options`."""
    if not options:
        return
    import casadi as ca

    if not ca.has_nlpsol("ipopt"):
        raise IpoptOptionProblem(None, "a CasADi with the IPOPT plugin for solve.ipopt options",
                                 f"CasADi {ca.__version__} without it")
    opts = {str(k): _typed(v) for k, v in options.items()}
    rec = _probe(tuple(sorted(opts.items(), key=lambda kv: kv[0])))
    lin = opts.get("linear_solver")
    if "crash" in rec:
        what = f"linear_solver {lin!r}" if lin is not None else "these options"
        raise IpoptOptionProblem("linear_solver" if lin is not None else None,
                                 "options the installed IPOPT can load and run",
                                 f"{what}: a 2-unknown test solve with them crashed its process ({rec['crash']})",
                                 "refused, never loaded here: the solver's library is missing or incompatible; "
                                 "use linear_solver: mumps (built in) or install the HSL/Pardiso library IPOPT loads")
    if "timeout" in rec:
        raise IpoptOptionProblem(None, "options with which a 2-unknown test NLP finishes",
                                 f"no answer within {PROBE_TIMEOUT_S} s")
    if "error" in rec:
        m = re.search(r"No such IPOPT option: (\S+)", rec["error"])
        if m:
            name = m.group(1)
            raise IpoptOptionProblem(name, "an IPOPT option name of the installed IPOPT", repr(name),
                                     did_you_mean(name, ipopt_option_names()) or
                                     "see IPOPT's options list (print_options_documentation: 'yes')")
        bad = _bad_setting(rec.get("log", ""))
        if bad:
            key, found, valid = bad
            raise IpoptOptionProblem(key, f"a valid setting of IPOPT's {key} ({valid})" if valid else
                                     f"a valid setting of IPOPT's {key}", repr(opts.get(key, found)))
        raise IpoptOptionProblem(None, "options IPOPT accepts", _last_line(rec["error"]))
    if rec.get("status") == IpoptStatus.INVALID_OPTION:  # the probe's own IPOPT run refused the options
        why = _invalid_reason(rec.get("log", ""))
        key = "linear_solver" if lin is not None and re.search(r"librar|HSL|MA\d\d|pardiso|linear solver",
                                                               why, re.I) else None
        raise IpoptOptionProblem(key, "options the installed IPOPT can run",
                                 f"linear_solver {lin!r}" if key else "these options",
                                 f"IPOPT: {why}" if why else "IPOPT returned Invalid_Option")


def _bad_setting(log: str):
    """(option, value, valid settings or range) from IPOPT's 'not a valid setting' explanation."""
    m = re.search(r'Setting: "(.*)" is not a valid setting for Option: (\w+)', log)
    if not m:
        return None
    after = log[m.end():].splitlines()
    valid = [ln.strip().split(" ")[0] for ln in after if ln.startswith("\t")]
    rng = next((ln.strip() for ln in after if re.match(r"^\S+ <=? \(", ln.strip())), "")
    return m.group(2), m.group(1), " | ".join(valid) if valid else rng


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else text


def _invalid_reason(log: str) -> str:
    """IPOPT's own explanation in the probe's output (e.g. 'Selected linear solver MA27 not available')."""
    lines = [ln.strip() for ln in log.splitlines() if ln.strip()]
    keep = [ln.replace("Exception message: ", "") for ln in lines
            if re.search(r"Exception message|not available|EXIT:", ln)]
    return " ".join(keep[:3])[:300]


def check_ipopt_options(ctx, options: dict, keypath: str) -> None:
    """Scene hook: a located error at `keypath`.<option> (or `keypath`) if IPOPT refuses `options`
    or an option writes or reads a file (FILE_OPTIONS, refused before anything runs)."""
    for key in options:
        if str(key) in FILE_OPTIONS:
            ctx.fail(f"{keypath}.{key}", "an IPOPT option that neither writes nor reads a file (birod writes only "
                     "under --out, and validate writes nothing)", found=f"{key}: {options[key]!r}",
                     hint="refused: IPOPT would write its log (or read options) at that path, anywhere; use -v "
                          "for progress, result.json for the outcome, print_level for IPOPT's output on stdout")
    try:
        probe_ipopt_options(options)
    except IpoptOptionProblem as exc:
        at = f"{keypath}.{exc.key}" if exc.key and exc.key in options else keypath
        ctx.fail(at, exc.expected, found=exc.found, hint=exc.hint)
