"""Fuzzing the public API and the CLI with random, hostile and edge-case input.

The contract under test (README, "Errors"): every public call either returns
a finite, validated result or raises one of the documented exceptions --

* ``ValueError`` for bad input, naming the parameter (one line);
* ``NoSteadyStateError`` at theta >= theta_2 for the Jop and consistent
  rheologies (the layer accelerates), and only there;
* ``ConvergenceError`` when a solver cannot meet its tolerance, carrying its
  diagnostics and a ``suggestion``.

No call may return NaN, a negative height, a static state claiming flow, or
let any other exception escape; ``main(argv)`` returns 0 or 2, and on 2 writes
exactly one line to stderr.

Inputs mix valid values, edge cases (theta exactly at theta_1 and theta_2, H
exactly at H_stop, R = 1, z_top = 0, near-onset thicknesses) and hostile ones
(NaN, +-inf, negatives, zero, huge and tiny magnitudes, strings, None, bools,
containers).  Each argument carries a tag: drawn from its valid range (True),
certainly invalid (False: NaN, inf, str, None, ...), or unknown (None: a
random number).  A call whose arguments are all valid must not raise
ValueError; a call with a certainly-invalid argument must raise it.

Budget: the hypothesis profile (tests/conftest.py) -- ``ci`` by default,
``HYPOTHESIS_PROFILE=deep`` for thousands of inputs.  The number of inputs
tried per target and their outcomes are printed in the terminal summary.
``NGF_FUZZ_CENSUS=1`` records contract violations and unexpected exceptions
instead of failing (to survey what breaks).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import shutil
import signal
import tempfile
import threading
from collections import Counter, defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ngf_spectral import (
    GLASS_BEADS,
    ConvergenceError,
    FluidityProblem,
    FroudeCurve,
    InclineFlow,
    Material,
    NgfError,
    NoSteadyStateError,
    Rheology,
    RobinBC,
    hstop_empirical,
    make_rheology,
    parse_bc,
    scaled_problem,
)
from ngf_spectral.analysis import froude as froude_mod
from ngf_spectral.analysis import incline as inc
from ngf_spectral.analysis.calibrate import CalibrationResult, calibrate, hstop_data, read_hstop_csv
from ngf_spectral.cli.main import main
from ngf_spectral.io.export import to_csv, to_json
from ngf_spectral.io.sweep import SerialExecutor, incline_point, sweep
from ngf_spectral.solvers.bvp import SteadyState, solve_steady
from ngf_spectral.solvers.eigen import Spectrum, growth_rate, hstop_general, spectrum
from ngf_spectral.spectral.collocation import Mesh

CENSUS = os.environ.get("NGF_FUZZ_CENSUS", "") not in ("", "0")
DOCUMENTED = (ValueError, NgfError)
STATS: defaultdict[str, Counter[str]] = defaultdict(Counter)
VIOLATIONS: Counter[str] = Counter()

#: scale factor of the profile's budget per target (cheap targets get more inputs);
#: NGF_FUZZ_BASE overrides the profile's max_examples
BASE = int(os.environ.get("NGF_FUZZ_BASE", "0")) or settings().max_examples


def budget(factor: float) -> settings:
    return settings(max_examples=max(1, int(round(BASE * factor))))


@pytest.fixture(scope="module", autouse=True)
def _publish_stats(request: pytest.FixtureRequest):
    # (made again at every setup: with --dist worksteal a worker may run this module's tests in
    # two runs with other modules between them, and the teardown of the first removed it)
    os.makedirs(_TMP, exist_ok=True)
    yield
    stats = {k: dict(v) for k, v in STATS.items()}
    if VIOLATIONS:
        stats["(census violations)"] = dict(VIOLATIONS)
    request.config.ngf_fuzz_stats = stats  # type: ignore[attr-defined]
    path = os.environ.get("NGF_FUZZ_STATS")
    if path:
        Path(path).write_text(json.dumps(stats, indent=1, sort_keys=True))
    shutil.rmtree(_TMP, ignore_errors=True)


def violation(target: str, message: str) -> None:
    """A broken contract: fail (normal mode) or record it (census mode)."""
    if CENSUS:
        VIOLATIONS[f"{target}: {message[:110]}"] += 1
        return
    raise AssertionError(f"{target}: {message}")


class _Slow(BaseException):
    """Raised by the watchdog: a call took longer than ``CALL_LIMIT`` seconds."""


#: seconds one call may take before the watchdog calls it a hang (0: no watchdog)
CALL_LIMIT = float(os.environ.get("NGF_FUZZ_CALL_LIMIT", "60"))


@contextlib.contextmanager
def watchdog(target: str):
    """SIGALRM after ``CALL_LIMIT`` s (POSIX main thread only): a hang is a failure too."""
    use = CALL_LIMIT > 0 and hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not use:
        yield
        return

    def fire(signum, frame):  # noqa: ARG001
        raise _Slow(f"{target}: call took more than {CALL_LIMIT:g} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, CALL_LIMIT)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def attempt(target: str, tags: list[bool | None], fn: Callable[..., Any], *args: Any, **kwargs: Any):
    """Call ``fn``; record the outcome; return ``(result, exception)``.

    Checks the exception half of the contract; the caller checks the result.
    """
    try:
        with watchdog(target):
            out = fn(*args, **kwargs)
    except _Slow as exc:
        STATS[target]["SLOW"] += 1
        violation(target, f"{exc} (args {args!r} {kwargs!r})")
        return None, exc
    except DOCUMENTED as exc:
        STATS[target][type(exc).__name__] += 1
        msg = str(exc)
        if not msg or "\n" in msg.strip():
            violation(target, f"{type(exc).__name__} without a one-line message: {msg!r}")
        if isinstance(exc, ConvergenceError) and "suggestion" not in exc.diagnostics:
            violation(target, f"ConvergenceError without a suggestion: {msg}")
        if type(exc) is ValueError or (isinstance(exc, ValueError) and not isinstance(exc, NgfError)):
            if all(t is True for t in tags):
                violation(target, f"ValueError for valid input {args!r} {kwargs!r}: {msg}")
        elif any(t is False for t in tags):
            violation(target, f"{type(exc).__name__} instead of ValueError for invalid input "
                              f"{args!r} {kwargs!r}: {msg}")
        return None, exc
    except Exception as exc:  # an undocumented exception escaped
        if not CENSUS:
            raise
        STATS[target][f"UNEXPECTED {type(exc).__name__}"] += 1
        VIOLATIONS[f"{target}: {type(exc).__name__}: {str(exc)[:90]}"] += 1
        return None, exc
    STATS[target]["ok"] += 1
    if any(t is False for t in tags):
        violation(target, f"accepted invalid input {args!r} {kwargs!r} -> {str(out)[:80]}")
    return out, None


# -- strategies ---------------------------------------------------------------
NAN, INF = math.nan, math.inf
#: values that are invalid wherever a real number is expected
ALWAYS_BAD: list[Any] = [NAN, INF, -INF, np.float64(NAN), "24", "abc", "", None, True, False, 1j,
                         b"1", {}, object()]
#: numbers that are valid for some parameters and not for others
EXTREME: list[Any] = [0.0, -0.0, -1.0, -1e300, 5e-324, 1e-300, 1e-12, 1e12, 1e300,
                      1.7976931348623157e308, 90.0, 180.0, -24.0, 2**63]


def hostile(bad: list[Any] | None = None, extreme: list[Any] | None = None
            ) -> st.SearchStrategy[tuple[Any, bool | None]]:
    """``(value, tag)``: certainly invalid (tag False) or a number of unknown validity (None)."""
    bad = ALWAYS_BAD if bad is None else bad
    extreme = EXTREME if extreme is None else extreme
    return st.one_of(
        st.sampled_from(bad).map(lambda v: (v, False)),
        st.one_of(st.sampled_from(extreme), st.floats(allow_nan=False, allow_infinity=False),
                  st.integers(-10**6, 10**6)).map(lambda v: (v, None)),
    )


def tagged(valid: st.SearchStrategy[Any], *, bad: list[Any] | None = None,
           extreme: list[Any] | None = None, p_valid: int = 2) -> st.SearchStrategy[tuple[Any, bool | None]]:
    """``(value, tag)``: from ``valid`` (tag True) with weight ``p_valid`` : 2, else :func:`hostile`."""
    return st.one_of(*([valid.map(lambda v: (v, True))] * p_valid), hostile(bad, extreme))


def spoil(draw: st.DrawFn, args: dict[str, Any], hostiles: dict[str, st.SearchStrategy[Any]],
          p: float = 0.4) -> tuple[dict[str, Any], list[bool | None]]:
    """With probability ``p``, replace one of ``hostiles``' arguments by a hostile value.

    Returns the arguments and the tags (all True when nothing was spoiled).
    """
    if not hostiles or draw(st.integers(0, 99)) < round(100 * (1 - p)):  # shrinks towards "valid"
        return args, [True]
    name = draw(st.sampled_from(sorted(hostiles)))
    value, tag = draw(hostiles[name])
    return {**args, name: value}, [tag]


@st.composite
def materials(draw: st.DrawFn) -> Material:
    mu_s = draw(st.floats(0.2, 0.7))
    return Material(mu_s=mu_s, mu2=mu_s + draw(st.floats(0.05, 0.5)), b=draw(st.floats(0.3, 2.0)),
                    A=draw(st.floats(0.2, 1.5)), phi=draw(st.floats(0.4, 0.7)))


MATERIALS = st.one_of(st.just(GLASS_BEADS), materials())
RHEOLOGIES = st.sampled_from(["jop", "linear", "consistent"])
BCS = st.sampled_from(["neumann", "dirichlet", "robin:0.5", "robin:3", "robin:0"])


def angle_strategy(m: Material) -> st.SearchStrategy[float]:
    """Edge angles of ``m`` (theta_1, theta_2 exactly and a hair either side) and random ones."""
    t1, t2 = m.theta1_deg, m.theta2_deg
    edges = [t1, t2, t1 * (1 + 1e-12), t1 * (1 - 1e-12), t2 * (1 - 1e-12), t2 * (1 + 1e-12),
             0.5 * (t1 + t2), min(89.9, t2 + 5.0), max(0.1, t1 - 5.0)]
    return st.one_of(st.sampled_from(edges), st.floats(t1, t2), st.floats(0.01, 89.99))


def check_flow(target: str, flow: Any, theta: float, H: float, rheology: str) -> None:
    """A returned InclineFlow is finite, consistent and physical."""
    if not isinstance(flow, InclineFlow):
        violation(target, f"returned {type(flow).__name__}, not InclineFlow")
        return
    arrays = {n: np.asarray(getattr(flow, n)) for n in ("z", "g", "shear_rate", "velocity")}
    for n, a in arrays.items():
        if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)):
            violation(target, f"{n} not a finite profile (theta={theta!r}, H={H!r}, {rheology})")
            return
    z, g = arrays["z"], arrays["g"]
    if not (abs(z[0]) <= 1e-12 * max(H, 1.0) and abs(z[-1] - H) <= 1e-9 * H and np.all(np.diff(z) >= 0)):
        violation(target, f"z does not run from 0 to H = {H!r}: {z[0]!r} .. {z[-1]!r}")
    for n in ("Fr", "surface_velocity", "error_estimate", "static_growth_rate"):
        v = getattr(flow, n)
        if not (isinstance(v, float) and math.isfinite(v)):
            violation(target, f"{n} = {v!r} is not a finite float (theta={theta!r}, H={H!r})")
            return
    if not (isinstance(flow.N, int | np.integer) and flow.N > 0):
        violation(target, f"N = {flow.N!r}")
    if flow.Fr < 0 or flow.surface_velocity < 0 or flow.error_estimate < 0:
        violation(target, f"negative Fr/velocity/error: {flow.Fr!r}, {flow.surface_velocity!r}")
    hs = flow.hstop_over_d
    if not (isinstance(hs, float) and hs >= 0 and not math.isnan(hs)):
        violation(target, f"hstop_over_d = {hs!r}")
    if flow.flowing:
        if not (flow.Fr > 0 and np.max(g) > 0 and H > hs):
            violation(target, f"flowing but Fr = {flow.Fr!r}, max g = {np.max(g)!r}, H = {H!r} <= H_stop = {hs!r}")
        if np.min(g[1:-1]) < -1e-8 * np.max(g):
            violation(target, f"flowing state changes sign: min g = {np.min(g)!r}")
    elif flow.Fr != 0.0 or np.any(g != 0.0):
        violation(target, "static state with nonzero g or Fr")
    if not flow.flowing and math.isfinite(hs) and H > hs * (1 + 1e-8) and flow.static_growth_rate > 0:
        violation(target, f"static reported above H_stop with a growing static mode (H = {H!r}, hs = {hs!r})")


def _finite_or(value: Any, allowed: tuple[float, ...] = ()) -> bool:
    a = np.asarray(value, dtype=float)
    return bool(np.all(np.isfinite(a) | np.isin(a, allowed)))


# -- materials and rheologies --------------------------------------------------
POSITIVE_BAD = hostile()


@budget(4)
@given(data=st.data())
def test_material(data) -> None:
    mu_s = data.draw(st.floats(0.05, 1.0))
    valid = dict(mu_s=mu_s, mu2=mu_s + data.draw(st.floats(1e-3, 1.0)), b=data.draw(st.floats(1e-3, 1e3)),
                 A=data.draw(st.floats(1e-3, 1e3)), phi=data.draw(st.floats(1e-3, 1.0)),
                 rho_s=data.draw(st.floats(1.0, 1e4)), d=data.draw(st.floats(1e-6, 1e-1)))
    args, tags = spoil(data.draw, valid, {k: POSITIVE_BAD for k in valid}, p=0.7)
    m, _ = attempt("Material", tags, Material, **args)
    if m is not None:
        vals = [m.mu_s, m.mu2, m.b, m.A, m.phi, m.rho_s, m.d]
        if not (all(isinstance(v, float) and math.isfinite(v) for v in vals)
                and 0 < m.mu_s < m.mu2 and m.b > 0 and m.A > 0 and 0 < m.phi <= 1):
            violation("Material", f"accepted {args!r}")


@budget(6)
@given(m=MATERIALS, name=RHEOLOGIES, method=st.sampled_from(["I_loc", "k", "source", "xi", "B"]),
       data=st.data())
def test_rheology_of_mu(m, name, method, data) -> None:
    spoilt, tags = spoil(data.draw, {"name": name}, {"name": st.sampled_from(
        ["Jop", "", None, 3, "jop ", "local"]).map(lambda v: (v, False))}, p=0.15)
    rh, _ = attempt("make_rheology", tags, make_rheology, spoilt["name"], m)
    if rh is None or (method == "B" and rh.name != "consistent"):
        return
    valid = st.floats(rh.mu_min, min(rh.mu_max, 10.0), exclude_min=True, exclude_max=True)
    edges = [m.mu_s, m.mu2, 0.5 * (m.mu_s + m.mu2), 2 * m.mu2, 0.0, -1.0]
    x, tag = data.draw(tagged(valid, extreme=edges + EXTREME))
    out, exc = attempt(f"Rheology.{method}", [tag], getattr(rh, method), x)
    if exc is None:
        allowed = (math.inf,) if method == "xi" else ()
        if not _finite_or(out, allowed) or (method != "source" and np.any(np.asarray(out, dtype=float) < 0)):
            violation(f"Rheology.{method}", f"{rh.name}.{method}({x!r}) = {out!r}")


@budget(6)
@given(m=MATERIALS, name=RHEOLOGIES, data=st.data())
def test_rheology_of_theta(m, name, data) -> None:
    rh = make_rheology(name, m)
    valid = st.one_of(angle_strategy(m), st.lists(st.floats(0.01, 89.99), min_size=1, max_size=4))
    theta, tag = data.draw(tagged(valid, bad=ALWAYS_BAD + [[NAN], [24.0, "x"]], p_valid=3))
    out, exc = attempt("Rheology.hstop", [tag], rh.hstop, theta)
    if exc is None and (not _finite_or(out, (math.inf,)) or np.any(np.asarray(out) < 0)):
        violation("Rheology.hstop", f"{name}.hstop({theta!r}) = {out!r}")
    out, exc = attempt("hstop_empirical", [tag], hstop_empirical, theta, m)
    if exc is None and (not _finite_or(out, (math.inf,)) or np.any(np.asarray(out) < 0)):
        violation("hstop_empirical", f"hstop_empirical({theta!r}) = {out!r}")
    if tag is True and not isinstance(theta, list):
        out, exc = attempt("Rheology.steady_coefficients", [None], rh.steady_coefficients, theta)
        if exc is None and not (_finite_or(out) and out[1] > 0):
            violation("Rheology.steady_coefficients", f"{name} at {theta!r}: {out!r}")


# -- problems and boundary conditions ------------------------------------------
BC_TEXT = st.one_of(BCS, st.sampled_from(["robin:", "robin:-1", "robin:nan", "robin:inf", "robin:1e999",
                                           "ROBIN: 2", "neuman", "robin:0x10", "robin:1:2"]),
                    st.text(max_size=8))
ELL_BAD = [NAN, -INF, "1", None, True, 1j, -1.0, -1e-300]


@budget(4)
@given(text=BC_TEXT, ell=st.one_of(st.floats(0, 1e300).map(lambda v: (v, True)),
                                   st.just((INF, True)), st.sampled_from(ELL_BAD).map(lambda v: (v, False))))
def test_bcs(text, ell) -> None:
    out, exc = attempt("parse_bc", [None], parse_bc, text)
    if exc is None and not (isinstance(out, RobinBC) and out.ell >= 0 and not math.isnan(out.ell)):
        violation("parse_bc", f"parse_bc({text!r}) = {out!r}")
    attempt("RobinBC", [ell[1]], RobinBC, ell[0])


@budget(4)
@given(data=st.data())
def test_problems(data) -> None:
    valid = dict(a=data.draw(st.floats(-1e3, 1e3)), b=data.draw(st.floats(0, 1e3)),
                 H=data.draw(st.floats(1e-2, 1e3)), z_top=data.draw(st.sampled_from([0.0, 0.5, 2.0])))
    args, tags = spoil(data.draw, valid, {k: hostile() for k in valid})
    attempt("FluidityProblem", tags, FluidityProblem, **args)
    valid = dict(R=data.draw(st.floats(1e-3, 1e4)), beta=data.draw(st.floats(0.01, 1.0)))
    args, tags = spoil(data.draw, valid, {k: hostile() for k in valid})
    attempt("scaled_problem", tags, scaled_problem, **args)


# -- the incline solvers ------------------------------------------------------
@st.composite
def incline_inputs(draw: st.DrawFn) -> dict[str, Any]:
    m = draw(MATERIALS)
    rheology = draw(RHEOLOGIES)
    rh = make_rheology(rheology, m)
    theta = draw(angle_strategy(m))
    surface, base = draw(BCS), draw(BCS)
    hs = math.nan
    try:
        hs = inc.incline_hstop(inc.incline_problem(rh, theta, 1.0, surface=surface, base=base))
    except NoSteadyStateError:
        pass
    H = draw(st.floats(0.05, 40.0))
    if math.isfinite(hs) and 0 < hs < 1e3:
        H = draw(st.one_of(st.just(H), st.sampled_from([hs, hs * (1 - 1e-9), hs * (1 + 1e-5), 1.05 * hs]),
                           st.floats(1.0, 30.0).map(lambda r: r * hs)))
    valid = dict(theta_deg=theta, H_over_d=H, z_top=draw(st.sampled_from([0.5, 0.0, 1.0])),
                 tol=draw(st.sampled_from([1e-10, 1e-8, 1e-12, 1e-6])), surface=surface, base=base,
                 rheology=rheology)
    hostiles = {"theta_deg": hostile(), "H_over_d": hostile(), "z_top": hostile(extreme=EXTREME[1:]),
                "tol": hostile(extreme=[1e-16, 1e-15, 0.1, 1.0, 0.0, -1e-10]),
                "surface": hostile(bad=[None, 3, "robin:-1", "robin:x", "Neumann!"]),
                "rheology": hostile(bad=[3, "JOP", ""])}  # None is legal: the default "jop"
    args, tags = spoil(draw, valid, hostiles)
    if args["surface"] == base == "neumann":  # H_stop = 0: documented as unsupported (ValueError)
        tags = [None]
    if not 1e-6 <= H <= 1e9:  # near theta_2, multiples of a tiny H_stop leave the documented range
        tags = [None]
    if math.isfinite(hs) and 0 < hs and H / hs > 1e5:  # beyond the documented H/H_stop <= 1e5
        tags = [None]
    return dict(m=m, args=args, tags=tags, hs=hs)


def _expect_no_steady(target: str, exc: BaseException | None, args: dict[str, Any], m: Material) -> None:
    theta, rheology = args["theta_deg"], args["rheology"]
    if not (isinstance(theta, float) and rheology in ("jop", "linear", "consistent")):
        return
    if isinstance(exc, NoSteadyStateError):
        t2 = m.theta2_deg
        if rheology == "linear" or not theta >= t2 * (1 - 1e-9):
            violation(target, f"NoSteadyStateError at theta = {theta!r} < theta_2 = {t2!r} ({rheology})")
    elif exc is None and rheology != "linear" and theta > m.theta2_deg * (1 + 1e-9):
        violation(target, f"a steady state at theta = {theta!r} > theta_2 ({rheology})")


@budget(5)
@given(inp=incline_inputs())
def test_solve_incline(inp) -> None:
    a = inp["args"]
    flow, exc = attempt("solve_incline", inp["tags"], inc.solve_incline, inp["m"], **a)
    _expect_no_steady("solve_incline", exc, a, inp["m"])
    if flow is not None:
        check_flow("solve_incline", flow, a["theta_deg"], float(a["H_over_d"]), a["rheology"])


@budget(2)
@given(inp=incline_inputs(), extra=st.lists(st.floats(0.1, 30.0), max_size=3), dup=st.booleans())
def test_incline_curve(inp, extra, dup) -> None:
    a = dict(inp["args"])
    H = a.pop("H_over_d")
    Hs = [H, *extra] + ([H] if dup else [])
    hs = inp["hs"]
    tags = [None] if math.isfinite(hs) and 0 < hs and max(extra, default=0.0) / hs > 1e5 else inp["tags"]
    flows, exc = attempt("incline_curve", tags, inc.incline_curve, inp["m"], H_over_d=Hs, **a)
    _expect_no_steady("incline_curve", exc, inp["args"], inp["m"])
    if flows is not None:
        if len(flows) != len(Hs):
            violation("incline_curve", "result not aligned with the input")
        for h, f in zip(Hs, flows, strict=False):
            check_flow("incline_curve", f, a["theta_deg"], float(h), a["rheology"])


R_VALID = st.one_of(st.sampled_from([1.0, 1.0 + 1e-6, 1.01, 2.0]), st.floats(1.0, 60.0))


@budget(2)
@given(data=st.data())
def test_froude_curve(data) -> None:
    valid = dict(R=data.draw(st.lists(R_VALID, min_size=1, max_size=4)), beta=data.draw(st.floats(0.05, 0.5)),
                 tol=1e-10)
    hostiles = {"R": hostile(bad=ALWAYS_BAD + [[], [NAN], [0.5], [2.0, INF]]), "beta": hostile(),
                "tol": hostile(extreme=[1e-16, 0.1, 0.0])}
    args, tags = spoil(data.draw, valid, hostiles)
    out, _ = attempt("froude_curve", tags, froude_mod.froude_curve, **args)
    if out is None:
        return
    if not isinstance(out, FroudeCurve):
        violation("froude_curve", f"returned {type(out).__name__}")
        return
    for n in ("R", "Fr", "g_surface", "error_estimate"):
        if not _finite_or(getattr(out, n)):
            violation("froude_curve", f"{n} not finite for R = {args['R']!r}")
    if np.any(out.Fr < 0) or np.any((out.R == 1.0) & (out.Fr != 0.0)) or np.any((out.R > 1) & (out.Fr <= 0)):
        violation("froude_curve", f"Fr = {out.Fr!r} at R = {out.R!r}")


# -- linear stability and the BVP on raw problems ------------------------------
@st.composite
def raw_problems(draw: st.DrawFn) -> FluidityProblem:
    return FluidityProblem(a=draw(st.floats(-50.0, 50.0)), b=draw(st.floats(0.0, 50.0)),
                           H=draw(st.floats(0.05, 20.0)), z_top=draw(st.sampled_from([0.0, 0.5])),
                           surface=parse_bc(draw(BCS)), base=parse_bc(draw(BCS)))


@budget(3)
@given(p=raw_problems(), which=st.sampled_from(["spectrum", "growth_rate", "hstop_general"]), data=st.data())
def test_stability(p, which, data) -> None:
    valid = dict(modes=data.draw(st.integers(1, 6)), kx=data.draw(st.floats(0, 10.0)), tol=1e-10)
    hostiles = {"modes": hostile(extreme=[0, -1, 10**6, 2.5, 1e300]), "kx": hostile(),
                "tol": hostile(extreme=[1e-16, 0.1, 0.0])}
    if which == "growth_rate":
        del valid["modes"], hostiles["modes"]
    args, tags = spoil(data.draw, valid, hostiles)
    if which == "spectrum":
        out, _ = attempt("spectrum", tags, spectrum, p, **args)
        if out is not None and not (isinstance(out, Spectrum) and _finite_or(out.growth_rates)
                                    and _finite_or(out.eigenfunctions) and out.N > 0):
            violation("spectrum", f"non-finite spectrum for {p!r}")
    elif which == "growth_rate":
        out, _ = attempt("growth_rate", tags, growth_rate, p, **args)
        if out is not None and not (isinstance(out, float) and math.isfinite(out)):
            violation("growth_rate", f"growth_rate({p!r}) = {out!r}")
    else:
        # documented range of hstop_general: a <= 0 (inf), or any positive normal a
        out, _ = attempt("hstop_general", [True if p.a <= 0 or np.finfo(float).tiny <= p.a else None],
                         hstop_general, p)
        if out is not None and not (isinstance(out, float) and out >= 0 and not math.isnan(out)):
            violation("hstop_general", f"hstop_general({p!r}) = {out!r}")
        if out is not None and p.a > 0 and p.paper_bcs and not math.isclose(out, p.hstop_default, rel_tol=1e-9):
            violation("hstop_general", f"{out!r} != Eq. 11 {p.hstop_default!r}")


GUESSES = {
    "zero": lambda z: np.zeros_like(z),
    "one": lambda z: np.ones_like(z),
    "cos": lambda z: np.cos(0.5 * np.pi * z / np.max(z)),
    "nan": lambda z: np.full_like(z, np.nan),
    "huge": lambda z: np.full_like(z, 1e300),
}


@budget(2)
@given(p=raw_problems(), guess=st.sampled_from(sorted(GUESSES)), data=st.data())
def test_solve_steady(p, guess, data) -> None:
    args, tags = spoil(data.draw, {"tol": 1e-10}, {"tol": hostile(extreme=[1e-16, 1.0, 0.0])})
    if guess == "nan":
        tags = [False]  # a guess with NaN values is invalid input
    out, _ = attempt("solve_steady", tags, solve_steady, p, GUESSES[guess], **args)
    if out is not None and not (isinstance(out, SteadyState) and _finite_or(out.g) and out.max_g > 0
                                and math.isfinite(out.error_estimate)):
        violation("solve_steady", f"bad state from guess {guess!r} for {p!r}")


# -- calibration, sweeps, export ---------------------------------------------------
CSV_LINES = st.one_of(
    st.sampled_from(["theta_deg,hstop_over_d", "theta_deg, hstop_over_d, sigma", "theta,hstop_over_d",
                     "# comment", "", "  ", "22.5,11.7", "24,5.16", "25.5,2.88", "27,1.73", "28.5,1.03",
                     "30,0.55", "24,abc", "24,nan", "24,-1", "24,0", "95,3", "24,5,6", "24", ",", "inf,inf",
                     "24,5 # note", "\ufeff", "theta_deg,theta_deg,hstop_over_d"]),
    st.text(max_size=12),
)
VALID_ROWS = ["22.5,11.7", "24,5.16", "25.5,2.88", "27,1.73", "28.5,1.03", "30,0.55"]


@st.composite
def csv_texts(draw: st.DrawFn) -> str:
    if not draw(st.booleans()):  # half well-formed with one random line inserted (the simpler case)
        lines = ["theta_deg,hstop_over_d"] + draw(st.lists(st.sampled_from(VALID_ROWS), min_size=1, max_size=6))
        lines.insert(draw(st.integers(0, len(lines))), draw(CSV_LINES))
    else:
        lines = draw(st.lists(CSV_LINES, max_size=8))
    return "\n".join(lines) + ("\n" if draw(st.booleans()) else "")


_TMP = tempfile.mkdtemp(prefix="ngf_fuzz_")


@st.composite
def csv_files(draw: st.DrawFn) -> str:
    if draw(st.integers(0, 9)) == 0:
        return os.path.join(_TMP, "does-not-exist.csv")
    path = os.path.join(_TMP, f"data{draw(st.integers(0, 3))}.csv")
    Path(path).write_text(draw(csv_texts()), encoding="utf-8")
    return path


CSV_FILES = csv_files()


@budget(4)
@given(text=csv_texts(), fit=st.lists(st.sampled_from(["A", "mu_s", "mu2"]), min_size=1, max_size=3, unique=True),
       space=st.sampled_from(["theta", "H"]), rheology=RHEOLOGIES, bcs=st.sampled_from(
           [("neumann", "dirichlet"), ("robin:0.5", "robin:0.2"), ("dirichlet", "dirichlet")]))
def test_calibrate_from_csv(text, fit, space, rheology, bcs) -> None:
    data, exc = attempt("read_hstop_csv", [None], read_hstop_csv, io.StringIO(text))
    if exc is not None:
        if "line" not in str(exc) and "no header" not in str(exc) and "no data" not in str(exc):
            violation("read_hstop_csv", f"error without a line number: {exc}")
        return
    res, exc = attempt("calibrate", [None], calibrate, data, fit=fit, space=space, rheology=rheology,
                       surface=bcs[0], base=bcs[1])
    if res is None:
        return
    if not isinstance(res, CalibrationResult):
        violation("calibrate", f"returned {type(res).__name__}")
        return
    values = [*res.parameters.values(), *res.standard_errors.values(), res.residual_std]
    if not (all(math.isfinite(v) for v in values) and np.all(np.isfinite(res.covariance))
            and np.all(np.isfinite(res.residuals))):
        violation("calibrate", f"non-finite fit for {text!r}: {res.parameters} {res.standard_errors}")
    if not (0 < res.material.mu_s < res.material.mu2 and res.material.A > 0):
        violation("calibrate", f"unphysical fit {res.material!r}")
    out, _ = attempt("to_json", [True], to_json, res)
    if out is not None:
        json.loads(out, parse_constant=_no_constants)


@budget(2)
@given(th=st.lists(st.one_of(st.floats(21.0, 32.0), st.sampled_from(ALWAYS_BAD + [0.0, 90.0, -5.0])),
                   min_size=0, max_size=6),
       H=st.lists(st.one_of(st.floats(0.3, 40.0), st.sampled_from([0.0, -1.0, NAN, INF, "3", None])),
                  min_size=0, max_size=6))
def test_calibrate_from_arrays(th, H) -> None:
    data, exc = attempt("hstop_data", [None], hstop_data, th, H)
    if data is not None:
        attempt("calibrate", [None], calibrate, data, fit=["A"])


@budget(2)
@given(inp=incline_inputs(), n=st.integers(1, 3))
def test_sweep_points(inp, n) -> None:
    pt = {k: v for k, v in inp["args"].items() if k in ("theta_deg", "H_over_d", "rheology", "z_top", "tol",
                                                       "surface", "base")}
    pt.update(mu_s=inp["m"].mu_s, mu2=inp["m"].mu2, b=inp["m"].b, A=inp["m"].A, phi=inp["m"].phi)
    res, _ = attempt("sweep", [True], sweep, incline_point, [pt] * n, executor=SerialExecutor(), quiet=True)
    if res is None:
        return
    if len(res) != n or [o.index for o in res.outcomes] != list(range(n)):
        violation("sweep", "outcomes not in input order")
    direct, exc = attempt("incline_point", inp["tags"], incline_point, **pt)
    for o in res.outcomes:
        if (o.status == "ok") != (exc is None) or (exc is not None and o.error_type != type(exc).__name__):
            violation("sweep", f"sweep outcome {o.status}/{o.error_type} differs from the direct call {exc!r}")
        if o.ok and o.result["Fr"] != direct["Fr"]:
            violation("sweep", "sweep result differs from the direct call")
    buf = io.StringIO()
    attempt("to_csv", [True], to_csv, res, buf)
    out, _ = attempt("to_json", [True], to_json, res)
    if out is not None:
        json.loads(out, parse_constant=_no_constants)


# -- the command line -----------------------------------------------------------
NUM_TEXT = st.one_of(
    st.sampled_from(["24", "22.5", "30", "10", "2.5", "1", "0.5", "0", "-1", "nan", "inf", "-inf", "1e999",
                     "1e-300", "abc", "", "--", "1,5", "0x10", "  7 "]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-1000, 1000).map(str),
)
OPTIONS: dict[str, dict[str, tuple[st.SearchStrategy[str], int]]] = {
    # flag: (value strategy, max number of values; 0 = a switch)
    "hstop": {"--theta": (NUM_TEXT, 3), "--rheology": (st.sampled_from(["jop", "linear", "consistent", "x"]), 1),
              "--A": (NUM_TEXT, 1), "--mu-s": (NUM_TEXT, 1), "--mu2": (NUM_TEXT, 1), "--phi": (NUM_TEXT, 1),
              "--surface": (BC_TEXT, 1), "--base": (BC_TEXT, 1), "--json": (st.just(""), 0)},
    "growth": {"--theta": (NUM_TEXT, 1), "--H": (NUM_TEXT, 1), "--modes": (NUM_TEXT, 1), "--kx": (NUM_TEXT, 1),
               "--state": (st.sampled_from(["static", "flowing", "x"]), 1), "--z-top": (NUM_TEXT, 1),
               "--rheology": (st.sampled_from(["jop", "linear", "consistent"]), 1), "--json": (st.just(""), 0)},
    "incline": {"--theta": (NUM_TEXT, 1), "--H": (NUM_TEXT, 1), "--z-top": (NUM_TEXT, 1), "--tol": (NUM_TEXT, 1),
                "--b": (NUM_TEXT, 1), "--beta": (NUM_TEXT, 1), "--B-const": (NUM_TEXT, 1),
                "--rheology": (st.sampled_from(["jop", "linear", "consistent"]), 1),
                "--surface": (BC_TEXT, 1), "--base": (BC_TEXT, 1), "--json": (st.just(""), 0)},
    "froude": {"--R": (NUM_TEXT, 3), "--beta": (NUM_TEXT, 1), "--tol": (NUM_TEXT, 1),
               "--R-range": (NUM_TEXT, 2), "--points": (st.sampled_from(["2", "3", "0", "-5", "x", "10**9"]), 1),
               "--json": (st.just(""), 0)},
    "asymptotics": {"--theta": (NUM_TEXT, 1), "--beta": (NUM_TEXT, 1), "--z-top": (NUM_TEXT, 1),
                    "--rheology": (st.sampled_from(["jop", "linear", "consistent"]), 1), "--A": (NUM_TEXT, 1),
                    "--surface": (BC_TEXT, 1), "--base": (BC_TEXT, 1), "--json": (st.just(""), 0)},
    "flowrule": {"--R": (NUM_TEXT, 2), "--Fr": (NUM_TEXT, 2), "--theta": (NUM_TEXT, 1), "--H": (NUM_TEXT, 2),
                 "--v-mean": (NUM_TEXT, 1), "--rheology": (st.sampled_from(["jop", "linear", "consistent"]), 1),
                 "--A": (NUM_TEXT, 1), "--json": (st.just(""), 0)},
    # (reproduce is left out: it takes no input and regenerates every figure, ~15 s; hysteresis
    # solves a fold per angle, ~0.5 s: test_hysteresis_cli_fuzz below has its own small budget)
    "sweep": {"--theta": (NUM_TEXT, 2), "--H": (NUM_TEXT, 2), "--A": (NUM_TEXT, 2), "--mu2": (NUM_TEXT, 1),
              "--rheology": (st.sampled_from(["jop", "linear", "consistent", "x"]), 2),
              "--surface": (BC_TEXT, 1), "--z-top": (NUM_TEXT, 1), "--tol": (NUM_TEXT, 1),
              "--workers": (st.sampled_from(["1", "2", "0", "-1", "x"]), 1),
              "--executor": (st.sampled_from(["serial", "thread", "cluster"]), 1),
              "--quiet": (st.just(""), 0), "--json": (st.just(""), 0)},
    "calibrate": {"--fit": (st.sampled_from(["A", "mu_s", "mu2", "B"]), 3),
                  "--space": (st.sampled_from(["theta", "H", "logH"]), 1), "--sigma": (NUM_TEXT, 1),
                  "--rheology": (st.sampled_from(["jop", "linear", "consistent"]), 1),
                  "--A": (NUM_TEXT, 1), "--mu-s": (NUM_TEXT, 1), "--surface": (BC_TEXT, 1),
                  "--json": (st.just(""), 0)},
}
#: the required flags of each command, with sane values
REQUIRED = {"hstop": ["--theta", "24"], "growth": ["--theta", "24", "--H", "10"], "flowrule": ["--R", "2"],
            "incline": ["--theta", "24", "--H", "10"], "froude": ["--R", "2"],
            "sweep": ["--theta", "24", "--H", "10", "--executor", "serial", "--quiet"]}
#: realistic values, so that some CLI calls get past validation
SANE = {"--theta": "24", "--H": "10", "--R": "2", "--z-top": "0.5", "--tol": "1e-10", "--modes": "2",
        "--executor": "serial", "--fit": "A"}


@st.composite
def argvs(draw: st.DrawFn) -> list[str]:
    if draw(st.integers(0, 9)) == 0:  # no or garbage subcommand
        return draw(st.lists(st.text(max_size=6), max_size=3))
    cmd = draw(st.sampled_from(sorted(OPTIONS)))
    argv = [cmd]
    opts = OPTIONS[cmd]
    if not draw(st.booleans()):  # start from a sane call (then spoil it with the random flags below)
        argv += REQUIRED.get(cmd, [])
    if cmd == "calibrate":  # a data file: good, malformed or missing
        argv.append(draw(CSV_FILES))
    if cmd == "sweep" and draw(st.booleans()):
        argv += ["--executor", "serial", "--quiet"]
    for flag in draw(st.lists(st.sampled_from(sorted(opts)), max_size=5, unique=True)) if opts else []:
        strat, nmax = opts[flag]
        argv.append(flag)
        if nmax:
            n = draw(st.integers(1, nmax)) if flag != "--R-range" else 2
            if flag in SANE and draw(st.booleans()):
                argv.extend([SANE[flag]] * n)
            else:
                argv.extend(draw(st.lists(strat, min_size=n, max_size=n)))
    if draw(st.integers(0, 7)) == 0:
        argv.append(draw(st.sampled_from(["--nope", "-x", "extra", "--json=1"])))
    return argv


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` in a scratch directory (nothing a command writes lands in the repository)."""
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(_TMP)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    finally:
        os.chdir(cwd)
    return rc, out.getvalue(), err.getvalue()


def _no_constants(c: str) -> None:
    raise ValueError(f"JSON contains {c}")


def check_cli(target: str, argv: list[str]) -> None:
    try:
        with watchdog(target):
            rc, out, err = run_cli(argv)
    except _Slow as exc:
        STATS[target]["SLOW"] += 1
        violation(target, f"{exc} (argv {argv!r})")
        return
    except Exception as exc:  # main must not raise
        if not CENSUS:
            raise
        STATS[target][f"UNEXPECTED {type(exc).__name__}"] += 1
        VIOLATIONS[f"{target}: main raised {type(exc).__name__}: {str(exc)[:80]}"] += 1
        return
    STATS[target][f"exit {rc}"] += 1
    if rc not in (0, 2):
        violation(target, f"exit status {rc} for {argv!r}")
    if "Traceback" in err:
        violation(target, f"traceback on stderr for {argv!r}")
    if rc == 2 and argv and not {"-h", "--help"} & set(argv):
        lines = [ln for ln in err.splitlines() if ln.strip()]
        if len(lines) != 1:
            violation(target, f"{len(lines)} stderr lines for {argv!r}: {err[:200]!r}")
        leaked = LIBRARY_NAME.match(err)
        if leaked and leaked.group(1) in LIBRARY_NAMES:
            violation(target, f"the error names {leaked.group(1)!r}, not its flag: {err.strip()!r}")
    if rc == 0 and "--json" in argv:
        try:
            json.loads(out, parse_constant=_no_constants)
        except ValueError as exc:
            violation(target, f"invalid JSON for {argv!r}: {exc}")
    if rc == 0 and re_nan(out):
        violation(target, f"nan in the output of {argv!r}")


#: Library parameter names a CLI error must not lead with: the user typed a flag (issue 12, "Messages":
#: sweep said "H = -1.0", flowrule "v_mean = 1e+300", asymptotics "a = -0.0006" for --theta 20.9).
LIBRARY_NAMES = {"H", "theta", "H_over_d", "theta_deg", "v_mean", "delta_mu", "width", "a", "b", "mu", "I",
                 "kappa", "modes", "kx", "tol", "z_top", "sigma", "mu_s", "mu2", "A", "phi", "B", "workers",
                 "problem", "R", "R_max", "H_max", "beta", "max_n", "n"}
LIBRARY_NAME = re.compile(r"^ngf-spectral: error: ([A-Za-z_][\w.]*)(?: = | must )")


def re_nan(text: str) -> bool:
    return any(tok in ("nan", "NaN") for tok in text.replace(",", " ").replace(":", " ").split())


@budget(8)
@given(argv=argvs())
def test_cli(argv) -> None:
    check_cli("cli main(argv)", argv)


# -- explicit edge cases (always run, in every profile) -----------------------------
M = GLASS_BEADS
T1, T2 = M.theta1_deg, M.theta2_deg
HS24 = float(make_rheology("jop", M).hstop(24.0))


# Within 1e-7 of onset the weakly nonlinear state is returned (continuation.onset_state):
# these were ConvergenceErrors before (the state was below the trivial-state threshold).


@pytest.mark.parametrize("theta, H, rheology, expect", [
    (T1, 10.0, "jop", "static"),
    (T1, 1e4, "linear", "static"),
    (T2, 10.0, "jop", NoSteadyStateError),
    (T2, 10.0, "consistent", NoSteadyStateError),
    (T2, 10.0, "linear", "flowing"),
    (24.0, HS24, "jop", "static"),
    (24.0, HS24 * (1 + 1e-6), "jop", "flowing"),
    (24.0, HS24 * (1 + 1e-9), "jop", "flowing"),
    (24.0, HS24 * (1 + 1e-13), "jop", "flowing"),
])
def test_incline_edges(theta, H, rheology, expect) -> None:
    tags: list[bool | None] = [True, True]
    flow, exc = attempt("solve_incline (edges)", tags, inc.solve_incline, M, theta, H, rheology=rheology)
    if isinstance(exc, ConvergenceError) and not isinstance(expect, type):
        raise exc
    if isinstance(expect, type):
        assert isinstance(exc, expect), exc
        return
    assert exc is None, exc
    check_flow("solve_incline (edges)", flow, theta, H, rheology)
    assert flow.flowing == (expect == "flowing")
    if theta == T1:
        assert flow.hstop_over_d == math.inf


@pytest.mark.parametrize("R, Fr_zero", [([1.0], True), ([1.0, 2.0, 1.0], None), ([1.0 + 1e-6], None),
                                        ([1.0 + 1e-12], None)])
def test_froude_edges(R, Fr_zero) -> None:
    out, exc = attempt("froude_curve (edges)", [True], froude_mod.froude_curve, R)
    if isinstance(exc, ConvergenceError):
        raise exc
    assert exc is None, exc
    assert np.all(np.isfinite(out.Fr)) and np.all(out.Fr[np.asarray(R) == 1.0] == 0.0)
    assert np.all(out.Fr[np.asarray(R) > 1.0] > 0.0)


@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_z_top_edges(z_top) -> None:
    flow, exc = attempt("solve_incline (edges)", [True], inc.solve_incline, M, 24.0, 10.0, z_top=z_top)
    assert exc is None, exc
    check_flow("solve_incline (edges)", flow, 24.0, 10.0, "jop")


def test_tempdir_usable() -> None:  # the CSV fuzzers below write into temporary directories
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "x").write_text("ok")


# -- causes found by the second adversarial pass (issue 12) -----------------------------
# Each test covers a cause, not only the input that showed it; the reproducer is in the docstring.

@budget(4)
@given(a=st.floats(1e-3, 1e3), H=st.floats(1e-2, 1e3), log_kappa=st.floats(-200.0, 200.0),
       kx=st.one_of(st.floats(0.0, 1e3), st.sampled_from([1e10, 1e50, 1e100, 1e149, 1e150, 1e154, 1e200, 1e300])),
       modes=st.integers(1, 4))
def test_kx_is_an_exact_shift_and_never_overflows(a, H, log_kappa, kx, modes) -> None:
    """``growth --kx 1e154`` leaked scipy's "array must not contain infs or NaNs", and with
    ``--A 1e100 --kx 1e55`` printed sigma = -inf: kx^2 was put into the matrices.  The operator is
    kappa (d^2/dz^2 - kx^2 + q), so sigma(kx) = sigma(0) - kappa kx^2 exactly; against the closed
    form kappa (a - ((2j+1) pi/(2H))^2 - kx^2) of the paper's BCs, relative to the scale
    max(|sigma|, kappa/H^2): 1e-9, or a ValueError naming kx when kappa kx^2 > 1e300."""
    kappa = 10.0 ** log_kappa
    p = FluidityProblem(a=a, b=1.0, H=H, kappa=kappa)
    out, exc = attempt("spectrum (kx shift)", [None], spectrum, p, modes=modes, kx=kx)
    if kappa * kx * kx > 1e300:
        assert isinstance(exc, ValueError) and str(exc).startswith("kx = "), exc
        return
    assert exc is None, exc
    exact = np.array([kappa * (a - ((2 * j + 1) * math.pi / (2 * H)) ** 2 - kx * kx) for j in range(modes)])
    scale = np.maximum(np.abs(exact), kappa / H**2)
    assert np.all(np.isfinite(out.growth_rates)) and np.all(np.abs(out.growth_rates - exact) <= 1e-9 * scale)


@budget(2)
@given(a=st.floats(0.1, 100.0), H=st.floats(0.5, 50.0), modes=st.integers(1, 100), n=st.integers(4, 40),
       max_n=st.integers(8, 160))
def test_spectrum_refinement_stays_within_max_n(a, H, modes, n, max_n) -> None:
    """``growth --theta 24 --H 261000 --state flowing --modes 20`` ran for minutes: the degree grew
    by 1.5x per piece until each piece reached max_n = 512 (a dense eigen-solve of ~10^4 unknowns).
    Now max_n bounds the total degree: beyond the first comparison no mesh finer than max_n is
    built, and the error says how many leading eigenvalues were resolved."""
    p = FluidityProblem(a=a, b=1.0, H=H)
    first = Mesh(p, [0.0, 1.0], n, "linear").refined(1.5).N
    if n > max_n:
        return
    out, exc = attempt("spectrum (max_n)", [True], spectrum, p, modes=modes, n=n, max_n=max_n)
    if exc is None:
        assert out.N <= max(max_n, first)
        exact = np.array([a - ((2 * j + 1) * math.pi / (2 * H)) ** 2 for j in range(modes)])
        assert np.all(np.abs(out.growth_rates - exact) <= 1e-8 * np.maximum(np.abs(exact), 1 / H**2))
    else:
        assert isinstance(exc, ConvergenceError), exc
        d = exc.diagnostics
        assert d["N"] <= max(max_n, first) and 0 <= d["resolved"] < modes
        assert f"only the {d['resolved']} leading" in str(exc)


def test_flowing_spectrum_gives_up_fast_on_unresolvable_modes() -> None:
    """The flowing state of a tall layer (R = 1e4): 40 modes reach into the bulk continuum, which
    the state's mesh (graded to the boundary layers) does not resolve; with max_n = 300 the second
    refinement is refused before it is run, not after minutes."""
    import time

    hs = float(make_rheology("jop", M).hstop(24.0))
    flow = inc.solve_incline(M, 24.0, 1e4 * hs)
    assert flow.state is not None
    t0 = time.process_time()
    with pytest.raises(ConvergenceError) as exc:
        spectrum(flow.state.problem, flow.state, modes=40, max_n=300)
    assert time.process_time() - t0 < 10
    d = exc.value.diagnostics
    assert 3 <= d["resolved"] < 40 and d["N"] <= 300
    assert "ask for at most" in str(exc.value)


@st.composite
def weakening_laws(draw: st.DrawFn) -> Any:
    from ngf_spectral import VelocityWeakeningRheology

    m = draw(MATERIALS).replace(b=10.0 ** draw(st.floats(-300.0, 300.0)))
    return VelocityWeakeningRheology(m, draw(st.floats(1e-4, 0.99)) * m.mu_s, draw(st.floats(0.05, 20.0)))


@budget(6)
@given(rh=weakening_laws())
def test_weakening_law_has_the_requested_dip_for_every_legal_input(rh) -> None:
    """``hysteresis --delta-mu 0.2 --width 20`` (legal) leaked brentq's "f(a) and f(b) must have
    different signs": a wide bump dips with a positive slope at rest, outside the bracket
    (b I_w, ...]; and ``--b 1e-300`` overflowed (I0 + I)^3.  The law is now solved in units of I0
    and its minimum bracketed on a grid: against a dense sample of mu_loc, the minimum is
    mu_s - delta_mu, at I_m (1e-9 absolute; the sample's own resolution ~1e-6)."""
    m = rh.material
    x = np.linspace(0.0, 1.0, 4001) * rh.I_w
    sample = np.asarray(rh.mu_loc(x), dtype=float)
    target = m.mu_s - rh.delta_mu
    assert abs(float(rh.mu_loc(rh.I_m)) - target) <= 1e-9
    assert -4 * np.finfo(float).eps <= float(np.min(sample)) - target <= 1e-5  # (a sample may hit it to an ulp)
    assert np.all(np.asarray(rh.mu_loc(rh.I_w * np.array([1.0, 10.0, 1e3]))) >= target)  # rises beyond I_w


@budget(0.5)
@given(log_b=st.floats(-300.0, 300.0), log_phi=st.floats(-300.0, 0.0), theta=st.sampled_from([22.0, 24.0, 27.0]))
def test_hysteresis_thresholds_do_not_depend_on_b_and_phi(log_b, log_phi, theta) -> None:
    """``hysteresis --phi 1e-100`` answered H_stop = inf ("no flowing state"), ``--b 1e300`` and
    ``--b 1e-300`` raised: g scales like sqrt(phi)/b and the fold solver worked in absolute g.
    H_start and H_stop depend on neither (the law sees I/I0 = b c_I g/(Delta mu s)), so they are
    solved at glass beads' b, phi and the states handed back in the user's units: H_stop equals the
    glass-beads fold (checked against shooting in tests/test_hysteresis.py) to 1e-9, and the fold's
    state solves the user's own problem."""
    from ngf_spectral import VelocityWeakeningRheology
    from ngf_spectral.analysis.hysteresis import hstop_fold
    from ngf_spectral.solvers.bvp import residual

    ref = _GB_FOLDS.get(theta)
    if ref is None:
        ref = _GB_FOLDS[theta] = hstop_fold(VelocityWeakeningRheology(GLASS_BEADS, 0.02), theta).hstop_over_d
    rh = VelocityWeakeningRheology(GLASS_BEADS.replace(b=10.0**log_b, phi=10.0**log_phi), 0.02)
    pt, exc = attempt("hstop_fold (b, phi)", [None], hstop_fold, rh, theta)
    if log_b - 0.5 * log_phi > 300:  # the user's g^2 coefficient ~ b/sqrt(phi) overflows: refused
        assert exc is None or (isinstance(exc, ValueError) and "sqrt(phi)/b" in str(exc)), exc
        if exc is not None:
            return
    assert exc is None, exc
    assert pt.converged and abs(pt.hstop_over_d - ref) <= 1e-9 * ref, (pt.hstop_over_d, ref)
    assert pt.fold is not None
    scale = float(np.max(np.abs(pt.fold.u)))
    assert scale > 0 and float(np.max(np.abs(residual(pt.fold.mesh, pt.fold.u)))) <= 1e-8 * scale


_GB_FOLDS: dict[float, float] = {}


@budget(4)
@given(rh=weakening_laws(), u=st.floats(0.0, 1.0))
def test_no_flow_at_or_below_the_minimum_friction_is_an_answer(rh, u) -> None:
    """``hysteresis --theta 19`` (glass beads, delta_mu = 0.02: tan 19 < mu_m) raised
    "mu = 0.344 is outside the valid range": below min mu_loc no layer flows (g'' = -f > 0 for
    every g > 0), which is an answer: H_start = H_stop = inf."""
    from ngf_spectral.analysis.hysteresis import METHOD_NO_FLOW, hstop_fold

    theta = math.degrees(math.atan(u * rh.mu_m))
    if not 0.0 < theta < 90.0:
        return
    pt = hstop_fold(rh, theta)
    assert pt.converged and pt.method == METHOD_NO_FLOW
    assert pt.hstart_over_d == pt.hstop_over_d == math.inf


def test_fold_near_theta_2_is_found_not_denied() -> None:
    """``hysteresis --theta 31.5`` (and 32.5, 32.7) answered H_stop = inf "no flowing state up to
    H_max" although rest is unstable above H_start: near theta_2 Newton from the local profile
    landed on sign-changing states.  The upper branch now starts from Jop's state; against an
    independent shooting computation (DOP853 from the surface, minimum depth over g(0)) at 32.5
    deg: 1e-10 (8e-15 measured).  A search that still fails reports converged=False, never inf."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import minimize_scalar

    from ngf_spectral import VelocityWeakeningRheology
    from ngf_spectral.analysis.hysteresis import hstop_fold

    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    pt = hstop_fold(rh, 32.5)
    assert pt.converged and pt.fold is not None and pt.hstop_over_d < pt.hstart_over_d
    lt = rh.local_term(32.5)
    assert lt is not None

    def depth(g0: float) -> float:
        def rhs(z: float, y: np.ndarray) -> list[float]:
            return [y[1], -float(lt.value(np.array(y[0]), np.array(math.sqrt(z + 0.5))))]

        def hit(z: float, y: np.ndarray) -> float:
            return float(y[0])
        hit.terminal = True  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (0.0, 50.0), [g0, 0.0], method="DOP853", rtol=1e-13, atol=1e-15, events=hit)
        return float(sol.t_events[0][0])

    g0 = float(pt.fold.g[0])
    ref = minimize_scalar(depth, bounds=(0.5 * g0, 2.0 * g0), method="bounded", options={"xatol": 1e-9}).fun
    assert abs(pt.hstop_over_d - ref) <= 1e-10 * ref


@pytest.mark.parametrize("argv", [["hysteresis", "--theta", "32.74"],
                                  ["hysteresis", "--theta", "24", "--delta-mu", "0.2", "--width", "20"]])
def test_hysteresis_cli_never_prints_an_undetermined_hstop(argv) -> None:
    """``hysteresis --delta-mu 1e-6`` printed "nan" in the table (the fold was not located):
    a point that did not converge is never a number -- "unknown" in its row (the other angles
    are answered: a multi-angle run no longer fails whole) and a one-line error, exit status 2;
    or, where the branch is now constructed, a converged number."""
    rc, out, err = run_cli(argv)
    if rc == 0:
        assert "nan" not in out and "unknown" not in out and err == ""
        return
    assert rc == 2 and "nan" not in out and err.count("\n") == 1 and "H_stop not determined" in err
    assert out == "" or "unknown" in out


ELL = st.one_of(st.sampled_from([0.0, math.inf]), st.floats(-300.0, 308.0).map(lambda e: 10.0**e))


@budget(4)
@given(ell_s=ELL, ell_b=ELL, theta=st.floats(21.5, 32.0))
@example(ell_s=1e308, ell_b=1e308, theta=24.0)
@example(ell_s=math.inf, ell_b=1e300, theta=24.0)
def test_onset_expansion_has_no_cancellation_at_long_robin_lengths(ell_s, ell_b, theta) -> None:
    """``asymptotics --theta 24 --base robin:1e300``: ZeroDivisionError (the CLI's "computation
    failed"): omega = pi - arctan(ell_s sqrt a) - arctan(ell_b sqrt a) cancels every mpmath digit
    once ell sqrt a > 10^25 (the sibling of issue 12's H_stop at large Robin lengths).  Written as
    arccot + arccot: its H_stop equals the static layer's double-precision formula to 1e-13 for
    every ell in [1e-300, 1e300], or the expansion is refused when H_stop underflows."""
    from ngf_spectral.analysis.asymptotics import onset_slope_jop
    from ngf_spectral.solvers.static_layer import static_hstop

    if math.isinf(ell_s) and math.isinf(ell_b):
        return
    p = inc.incline_problem(make_rheology("jop", M), theta, 1.0, surface=RobinBC(ell_s), base=RobinBC(ell_b))
    out, exc = attempt("onset_slope_jop (ell)", [None], onset_slope_jop, M, theta, 0.5,
                       surface=RobinBC(ell_s), base=RobinBC(ell_b))
    try:
        ref = static_hstop(p).hstop
    except ValueError:  # H_stop underflows: the expansion must be refused too
        assert isinstance(exc, ValueError), exc
        return
    if exc is not None:
        assert isinstance(exc, ValueError) and "leaves the doubles" in str(exc) and ref < 1e-290, exc
        return
    assert abs(out.hstop_over_d - ref) <= 1e-13 * ref
    assert all(math.isfinite(v) and v > 0 for v in (out.slope_R, out.slope_H, out.amplitude))


HYSTERESIS_OPTIONS = {"--theta": (NUM_TEXT, 2), "--delta-mu": (st.sampled_from(["0", "0.02", "1e-300", "0.2", "0.38",
                                                                                "-0.1", "nan", "x"]), 1),
                      "--width": (st.sampled_from(["0.05", "1", "20", "21", "0"]), 1),
                      "--b": (st.sampled_from(["1e-300", "1e300", "0.938", "0"]), 1),
                      "--phi": (st.sampled_from(["1e-300", "1", "2"]), 1), "--z-top": (NUM_TEXT, 1),
                      "--surface": (BC_TEXT, 1), "--base": (BC_TEXT, 1), "--json": (st.just(""), 0)}


@budget(0.25)
@given(flags=st.lists(st.sampled_from(sorted(HYSTERESIS_OPTIONS)), max_size=3, unique=True), data=st.data())
def test_hysteresis_cli_fuzz(flags, data) -> None:
    """``hysteresis`` under the CLI contract (exit 0 or 2, one stderr line, no NaN, flags named)."""
    argv = ["hysteresis", "--theta", data.draw(st.sampled_from(["19", "21", "24", "30", "32.5"]))]
    for flag in flags:
        strat, nmax = HYSTERESIS_OPTIONS[flag]
        argv.append(flag)
        if nmax:
            argv.extend(data.draw(st.lists(strat, min_size=1, max_size=nmax)))
    check_cli("cli hysteresis", argv)


@budget(4)
@given(log_v=st.floats(-300.0, math.log10(0.2)), theta=st.floats(22.0, 30.0), H=st.floats(3.0, 100.0))
def test_implied_layer_from_any_small_velocity(log_v, theta, H) -> None:
    """``flowrule --theta 24 --H 10 --v-mean 1e-300`` leaked brentq's "f(a) and f(b) must have
    different signs": ln Fr was clamped at 1e-300 and the bracket stopped at R - 1 ~ 1e-15
    (Fr ~ 1e-17).  For every v_mean up to the Bagnold limit: the implied A reproduces Fr through
    the forward rule to 1e-9 where R - 1 is resolvable (> 1e-6), and it tends to the onset value
    A(H_stop = H) = A0 H/H_stop(A0) below (H_stop proportional to A)."""
    from ngf_spectral.analysis.flow_rule import flow_rule_dimensional, flow_rule_implied

    jop = make_rheology("jop", M)
    v = 10.0**log_v
    out, exc = attempt("flow_rule_implied", [None], flow_rule_implied, v, H, theta, jop)
    if exc is not None:
        assert isinstance(exc, ValueError) and "Bagnold" in str(exc), exc
        return
    A_onset = M.A * H / float(jop.hstop(theta))
    assert 0 < out.A <= A_onset * (1 + 1e-14) and out.R >= 1.0
    if out.R - 1 > 1e-6:
        Fr = float(flow_rule_dimensional(make_rheology("jop", M.replace(A=out.A)), theta, H).Fr)
        assert abs(Fr / (v / math.sqrt(H)) - 1) <= 1e-9
    else:
        assert abs(out.A / A_onset - 1) <= 1e-5


REINTERPRETABLE = {"bytearray": bytearray(b"24"), "string": "24", "bytes": b"24", "huge int": [10**400],
                   "masked": np.ma.masked_array([24.0, 25.0], mask=[False, True]), "complex": [24 + 1j],
                   "duration": np.array([24], dtype="timedelta64[s]")}


def _array_entry_points() -> dict[str, tuple[Callable[[Any], Any], str]]:
    from ngf_spectral.analysis.asymptotics import (
        beta_eff,
        onset_expansion,
        tall_layer_expansion,
        universal_froude,
    )
    from ngf_spectral.analysis.asymptotics.profile_shape import cosine_profile_deviation
    from ngf_spectral.analysis.collapse import hstop_gap
    from ngf_spectral.analysis.flow_rule import flow_rule_inverse
    from ngf_spectral.analysis.profiles import profile_sets
    from ngf_spectral.analysis.stability import stability_exchange

    jop = make_rheology("jop", M)
    return {
        "beta_eff": (lambda x: beta_eff(jop, x), "theta_deg"),
        "universal_froude (theta)": (lambda x: universal_froude(jop, x, 10.0), "theta_deg"),
        "universal_froude (H)": (lambda x: universal_froude(jop, 24.0, x), "H_over_d"),
        "cosine_profile_deviation": (cosine_profile_deviation, "R"),
        "OnsetExpansion.fr": (onset_expansion().fr, "R"),
        "TallLayerExpansion.fr": (tall_layer_expansion().fr, "R"),
        "stability_exchange": (lambda x: stability_exchange(M, 24.0, x), "H_over_d"),
        "hstop_gap": (lambda x: hstop_gap(angles=x), "angles"),
        "profile_sets": (lambda x: profile_sets(R=x), "R"),
        "flow_rule_inverse": (flow_rule_inverse, "Fr"),
    }


@pytest.mark.parametrize("kind", sorted(REINTERPRETABLE))
def test_array_entry_points_validate_like_the_rest(kind) -> None:
    """beta_eff(jop, "24") returned beta_eff at 24 deg, and 10**400 raised OverflowError in
    beta_eff, universal_froude and cosine_profile_deviation: these took np.asarray(x, float), not
    the shared validation (the buffer/mask/huge-int cause of issue 12, in the analysis layer).
    Every public array parameter goes through validation.real_array: a ValueError naming it."""
    for target, (fn, name) in _array_entry_points().items():
        out, exc = attempt(target, [False], fn, REINTERPRETABLE[kind])
        assert isinstance(exc, ValueError) and str(exc).startswith(name), (target, kind, out, exc)
        assert "np.float64" not in str(exc)


@budget(6)
@given(log_H=st.floats(-323.0, 308.0), rheology=st.sampled_from(["jop", "linear", "consistent"]))
def test_theta_stop_is_finite_and_bounded_for_every_thickness(log_H, rheology) -> None:
    """calibrate.theta_stop(1e-300) returned NaN ((mu2 s + dm mu_s)/(s + dm) with s = inf), and every
    extreme H warned (overflow, divide by zero) -- lines on the CLI's stderr.  theta_stop(H) lies in
    [theta_1, theta_2] ([theta_1, 90] for the linear law), tends to them at the ends, decreases in H,
    and warns about nothing."""
    import warnings

    from ngf_spectral.analysis.calibrate import theta_stop

    H = 10.0**log_H
    if H == 0:
        return
    hi = 90.0 if rheology == "linear" else M.theta2_deg
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        th = theta_stop(np.array([H, 2 * H if 2 * H < math.inf else H]), M, rheology=rheology)
    assert np.all(np.isfinite(th)) and np.all((M.theta1_deg <= th) & (th <= hi)), th
    assert th[1] <= th[0]


@budget(4)
@given(Fr=st.one_of(st.floats(0.0, 1e6), st.floats(0.0, 1e-300), st.sampled_from([1e299, 1e300, 1.7e308])),
       shape=st.sampled_from([(), (1,), (2, 2)]))
def test_flow_rule_inverse_any_shape_and_magnitude(Fr, shape) -> None:
    """flow_rule_inverse(1.7e308) returned R = inf (Fr/beta overflowed), and a 2-D input raised an
    IndexError.  Any shape comes back in that shape; Fr/beta beyond 1e300 is refused; otherwise the
    forward rule reproduces Fr (1e-12 relative, plus the last bit of R)."""
    from ngf_spectral.analysis.flow_rule import flow_rule, flow_rule_inverse

    x = np.full(shape, Fr) if shape else Fr
    out, exc = attempt("flow_rule_inverse (shape)", [None], flow_rule_inverse, x)
    if Fr / 0.136 > 1e300:
        assert isinstance(exc, ValueError) and str(exc).startswith("Fr = "), exc
        return
    assert exc is None, exc
    R = np.asarray(out.R)
    assert R.shape == np.shape(x) and np.all(np.isfinite(R)) and np.all(R >= 1.0)
    back = np.asarray(flow_rule(R))
    # R is a double: near onset its last bit alone moves Fr by up to beta eps R (F' <= beta)
    assert np.all(np.abs(back - Fr) <= 1e-12 * Fr + 0.136 * 4 * np.finfo(float).eps * R)


@pytest.mark.parametrize("delta_mu", [1e-300, 1e-13])
def test_maxwell_angle_of_a_vanishing_dip(delta_mu) -> None:
    """``hysteresis --delta-mu 1e-300`` raised "mu = 0.3819... is outside the valid range": the Maxwell
    bracket (mu_m (1 + 1e-12), mu_s (1 - 1e-12)) was empty.  theta_M lies in (arctan mu_m, theta_1);
    below the bracket's resolution that interval is the answer, with its half-width as the bound."""
    from ngf_spectral import VelocityWeakeningRheology
    from ngf_spectral.analysis.hysteresis import maxwell_angle

    rh = VelocityWeakeningRheology(GLASS_BEADS, delta_mu)
    th, err = maxwell_angle(rh)
    assert rh.theta_stop_inf_deg - err <= th <= T1 + err and err <= 1e-9


class _HostileRheology(Rheology):
    """A user rheology (subclass of Rheology) whose I_loc or k returns what the fuzzer chose."""

    name = "hostile"

    def __init__(self, material: Material, which: str, value: Any) -> None:
        super().__init__(material)
        self.which, self.value = which, value

    def parameters(self) -> dict[str, float]:
        return {}

    @property
    def mu_max(self) -> float:
        return self.material.mu2

    def _out(self, what: str, m: np.ndarray, good: np.ndarray) -> Any:
        if self.which != what:
            return good
        return self.value(m) if callable(self.value) else self.value

    def I_loc(self, mu: Any) -> Any:
        m = self._check_mu(mu)
        return self._out("I_loc", m, (m - self.material.mu_s) / (self.material.mu2 - m))

    def k(self, mu: Any) -> Any:
        m = self._check_mu(mu)
        return self._out("k", m, np.ones_like(m))


USER_OUTPUTS = st.sampled_from([
    ("nan", lambda m: np.full_like(m, np.nan)), ("negative", lambda m: -np.ones_like(m)),
    ("inf", lambda m: np.full_like(m, np.inf)), ("zero", lambda m: np.zeros_like(m)), ("string", "x"),
    ("None", None), ("wrong shape", lambda m: np.ones(np.size(m) + 2)), ("complex", lambda m: m + 1j),
])


@budget(3)
@given(which=st.sampled_from(["I_loc", "k"]), output=USER_OUTPUTS, theta=st.floats(21.5, 32.0),
       entry=st.sampled_from(["hstop", "solve_incline", "spectrum", "froude via incline_curve"]))
def test_user_rheology_outputs_are_checked_at_the_boundary(which, output, theta, entry) -> None:
    """A user rheology whose I_loc or k breaks the contract (README, "Your own rheology"): a negative
    I_loc gave NaN from hstop (sqrt of a negative source), k < 0 "b = -2.6 is outside the valid
    range", a list numpy's TypeError.  Rheology checks what the user's methods return -- real,
    finite, mu's shape, k > 0, I_loc >= 0 in the flowing range -- and names the method; I_loc = 0
    (no source) is legal: H_stop = inf, rest at every H."""
    label, value = output
    rh = _HostileRheology(GLASS_BEADS, which, value)
    calls = {"hstop": lambda: rh.hstop(theta), "solve_incline": lambda: inc.solve_incline(rh, theta, 10.0),
             "spectrum": lambda: spectrum(inc.incline_problem(rh, theta, 10.0)),
             "froude via incline_curve": lambda: inc.incline_curve(rh, theta, [5.0, 10.0])}
    out, exc = attempt(f"user rheology ({entry})", [None], calls[entry])
    if label == "zero" and which == "I_loc":
        assert exc is None, exc
        if entry == "hstop":
            assert out == math.inf
        return
    assert isinstance(exc, ValueError) and str(exc).startswith(f"hostile.{which}(mu"), (label, entry, out, exc)


@budget(2)
@given(log_amp=st.floats(-300.0, 300.0), H=st.sampled_from([2.0, 4.0]))
def test_evolve_reports_what_happened_at_any_amplitude(log_amp, H) -> None:
    """``evolve(problem, lambda z: 1e300 + 0 z, 10)`` leaked scipy's "array must not contain infs or
    NaNs" (the g^2 term overflowed inside Radau), and at 1e100 the integrator failed at t = 1.5e-4
    while the result said stop_reason = "t_end".  An initial state whose right-hand side overflows
    is refused; every returned evolution is finite, and "t_end" means it got there."""
    from ngf_spectral.solvers.dynamics import evolve

    p = inc.incline_problem(make_rheology("jop", M), 24.0, H)
    amp = 10.0**log_amp
    out, exc = attempt("evolve (amplitude)", [None], evolve, p, lambda z: amp * np.ones_like(z), 1.0, n=8,
                       max_steps=400)
    if exc is not None:
        assert isinstance(exc, ValueError) and "overflows at t = 0" in str(exc), exc
        return
    assert out.stop_reason in ("t_end", "amplitude", "steady", "max_steps", "failed")
    assert np.all(np.isfinite(out.g)) and np.all(np.isfinite(out.t))
    if out.stop_reason == "t_end":
        assert out.t[-1] == 1.0 and out.stats.status == 0
    if out.stop_reason == "failed":
        assert out.stats.status < 0 and out.t[-1] < 1.0


@budget(4)
@given(log_ell=st.floats(-3.0, 14.0), end=st.sampled_from(["surface", "base", "both"]), a=st.floats(0.05, 40.0),
       rtol=st.sampled_from([1e-14, 1e-12, 1e-10, 1e-6, 1e-2]))
def test_chebyshev_hstop_is_within_its_bound_or_refused(log_ell, end, a, rtol) -> None:
    """``hstop --theta 24 --base robin:1e12 --check`` printed the eigen route's 7.8e-8 beside the
    exact 2.8e-12, with no estimate (the issue's first cause, in the second method): hstop_chebyshev
    now returns a value only when a tenth of its round-off bound n^2 eps/(a H_stop^2) is within rtol,
    and the value then agrees with the closed form to that bound."""
    from ngf_spectral.solvers.eigen import hstop_chebyshev

    ell = 10.0**log_ell
    s, b = (ell, math.inf) if end == "surface" else (math.inf, ell) if end == "base" else (ell, ell)
    p = FluidityProblem(a=a, b=1.0, H=1.0, surface=RobinBC(s), base=RobinBC(b))
    ref = hstop_general(p)
    out, exc = attempt("hstop_chebyshev (bound)", [None], hstop_chebyshev, p, rtol=rtol)
    bound = 16 * 16 * np.finfo(float).eps / (a * ref * ref)
    if exc is not None:
        assert isinstance(exc, ConvergenceError) and "cannot resolve" in str(exc), exc
        assert bound / 10 > rtol / 100  # refused only where the bound is near or above rtol
        return
    assert abs(out - ref) <= max(bound, 8 * np.finfo(float).eps) * ref + rtol * ref
