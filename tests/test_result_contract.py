"""The one result contract (issue 10): every result carries N, converged, message and an
``error_estimate`` that means the same everywhere -- the estimated *relative* error of
the result's headline quantity -- and every export goes through one record layout.

The meaning is checked against independent references: closed-form eigenvalues and
stopping heights, the mpmath shooting reference of Eq. 18 (tests/reference.py), and a
second, tighter solve.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import io
import json
import math
import pkgutil
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import ngf_spectral
from ngf_spectral.results import ERROR_ESTIMATE_MEANING, Report, Result, relative_error, report_of

REPORT_FIELDS = ("N", "converged", "message", "error_estimate")


def _package_classes() -> list[type]:
    out = []
    for m in pkgutil.walk_packages(ngf_spectral.__path__, "ngf_spectral."):
        if m.name.endswith("__main__"):
            continue
        mod = importlib.import_module(m.name)
        out.extend(c for c in vars(mod).values() if inspect.isclass(c) and c.__module__ == m.name)
    return out


def _has(cls: type, name: str) -> bool:
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    return name in fields or hasattr(cls, name)


RESULT_TYPES = [c for c in _package_classes() if issubclass(c, Result) and c is not Result]


def test_the_meaning_is_written_down() -> None:
    assert "relative" in ERROR_ESTIMATE_MEANING and "headline" in ERROR_ESTIMATE_MEANING
    assert "relative" in (Result.__doc__ or "")


@pytest.mark.parametrize("cls", RESULT_TYPES, ids=lambda c: c.__name__)
def test_every_result_type_declares_the_report(cls: type) -> None:
    missing = [n for n in REPORT_FIELDS if not _has(cls, n)]
    assert not missing, f"{cls.__module__}.{cls.__name__} lacks {missing}"


def test_every_class_with_an_error_estimate_is_a_result() -> None:
    """No result type outside the contract: whatever reports an error estimate is a Result
    (the Newton report is a part of a steady state)."""
    from ngf_spectral.solvers.bvp import NewtonReport
    from ngf_spectral.solvers.continuation import Branch

    strays = [c.__name__ for c in _package_classes()
              if _has(c, "error_estimate") and not issubclass(c, Result) and c not in (NewtonReport, Report)]
    assert not strays
    assert issubclass(Branch, Result)
    assert len(RESULT_TYPES) >= 45


def _check_report(result: object) -> Report:
    rep = result.report() if hasattr(result, "report") else report_of(result)  # type: ignore[attr-defined]
    assert isinstance(rep, Report)
    assert isinstance(rep.N, int) and rep.N >= 0
    assert isinstance(rep.converged, bool)
    assert isinstance(rep.message, str) and rep.message
    assert isinstance(rep.error_estimate, float) and rep.error_estimate >= 0
    return rep


def test_relative_error_conversion() -> None:
    assert relative_error(1e-3, 2.0) == 5e-4
    assert relative_error(0.0, 0.0) == 0.0  # exact zero: exact
    assert relative_error(1e-16, 0.0) == math.inf  # nothing known relatively
    assert relative_error(0.0, math.inf) == 0.0  # H_stop = inf below theta_1 is exact
    np.testing.assert_array_equal(relative_error([1.0, 0.0], [-4.0, 3.0]), [0.25, 0.0])


# -- the meaning, against independent references ------------------------------------------
def test_spectrum_estimate_is_relative_to_sigma() -> None:
    """Closed-form static spectrum (Neumann/Dirichlet): sigma_k = kappa (a - ((2k+1) pi/2H)^2)."""
    from ngf_spectral.model.problem import FluidityProblem
    from ngf_spectral.solvers.eigen import spectrum

    a, H = 3.0, 2.0
    s = spectrum(FluidityProblem(a=a, b=1.0, H=H), modes=3)
    exact = a - ((2 * np.arange(3) + 1) * math.pi / (2 * H)) ** 2
    np.testing.assert_allclose(s.error_estimate, s.growth_rate_errors / np.abs(s.growth_rates), rtol=1e-15)
    true_rel = np.abs(s.growth_rates - exact) / np.abs(exact)
    assert np.all(true_rel <= 10 * s.error_estimate + 1e-13)
    assert _check_report(s).error_estimate == float(np.max(s.error_estimate))


def test_hstop_estimate_is_relative() -> None:
    """Robin base: H_stop = arctan(1/(ell k))/k in closed form; the estimate bounds the relative error."""
    import mpmath as mp

    from ngf_spectral import GLASS_BEADS, JopRheology
    from ngf_spectral.analysis.hstop import stopping_height

    rh = JopRheology(GLASS_BEADS)
    h = stopping_height(rh, 24.0, base="robin:1e12")  # the issue's reproducer: H_stop ~ 1e-12
    with mp.workdps(40):
        m = GLASS_BEADS
        mu = mp.tan(mp.radians(24))
        k = mp.sqrt((m.mu2 - m.mu_s) * (mu - m.mu_s) / (m.mu2 - mu)) / m.A
        exact = mp.atan(1 / (mp.mpf(1e12) * k)) / k
    assert float(abs(h.hstop_over_d - exact) / exact) <= h.error_estimate < 1e-13
    assert _check_report(h).N == 0


def test_froude_curve_estimate_is_relative_to_fr() -> None:
    """Fr of Eq. 18 against the mpmath reference (R = 20 tabulated to 25 digits)."""
    from reference import reference_fr

    from ngf_spectral import froude_curve

    c = froude_curve([1.0, 20.0])
    assert c.error_estimate[0] == 0.0 and c.Fr[0] == 0.0  # Fr(1) = 0 exactly
    ref = reference_fr(20.0)
    true_rel = abs(c.Fr[1] - ref) / ref
    assert c.error_estimate[1] < 1e-9  # relative, at the default tol 1e-10
    assert true_rel <= 100 * c.error_estimate[1] + 1e-14
    assert c.states is None
    assert _check_report(c).N == int(c.N[1])


def test_incline_estimate_against_a_tighter_solve() -> None:
    from ngf_spectral import GLASS_BEADS, solve_incline

    flow = solve_incline(GLASS_BEADS, 24.0, 10.0, tol=1e-8)
    tight = solve_incline(GLASS_BEADS, 24.0, 10.0, tol=1e-13)
    assert abs(flow.Fr - tight.Fr) / tight.Fr <= 10 * flow.error_estimate
    assert flow.error_estimate < 1e-7
    rest = solve_incline(GLASS_BEADS, 24.0, 2.0)
    assert not rest.flowing and rest.Fr == 0.0
    assert rest.error_estimate < 1.0  # the sign of the static growth rate is certain
    for r in (flow, rest):
        _check_report(r)


def test_fold_and_hysteresis_estimates_are_relative() -> None:
    from ngf_spectral import GLASS_BEADS
    from ngf_spectral.analysis.hysteresis import hstop_fold
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

    p = hstop_fold(VelocityWeakeningRheology(GLASS_BEADS, 0.01), 24.0)
    assert p.fold is not None and p.converged
    assert p.fold.error_estimate == pytest.approx(p.fold.H_error / p.fold.H, rel=1e-15)
    assert p.error_estimate == pytest.approx(max(p.hstart_error / p.hstart_over_d, p.hstop_error / p.hstop_over_d),
                                             rel=1e-15)
    assert p.error_estimate < 1e-9
    _check_report(p)


# -- reports on the composite results -------------------------------------------------------
def test_reports_of_composite_results() -> None:
    from ngf_spectral import GLASS_BEADS, JopRheology
    from ngf_spectral.analysis.asymptotics import onset_expansion, tall_layer_expansion
    from ngf_spectral.analysis.hstop_curves import hstop_curves
    from ngf_spectral.analysis.incline import incline_branch, incline_problem
    from ngf_spectral.io.sweep import incline_point, sweep

    t = tall_layer_expansion()
    rep = _check_report(t)
    assert rep.N == max(t.surface.N, t.base.N) and rep.error_estimate == max(t.error_estimates.values())
    # relative: the estimates do not scale with beta (the coefficients are proportional to it)
    t2 = tall_layer_expansion(2 * 0.136)
    assert t2.error_estimates["c2"] == pytest.approx(t.error_estimates["c2"], rel=1e-12)
    _check_report(onset_expansion())
    _check_report(hstop_curves(theta_deg=[22.0, 25.0], robin_ells=(1.0,)))
    br = incline_branch(incline_problem(JopRheology(GLASS_BEADS), 24.0, 3.0), 8.0)
    rep = _check_report(br)
    assert rep.error_estimate == max(pt.state.error_estimate for pt in br.points)
    with ThreadPoolExecutor(1) as ex:
        sw = sweep(incline_point, {"theta_deg": [24.0], "H_over_d": [1.0, 10.0]}, executor=ex, quiet=True)
        # above theta_2 there is no steady state: the point fails, and the report says so
        bad = sweep(incline_point, {"theta_deg": [40.0], "H_over_d": [10.0]}, executor=ex, quiet=True)
    rep = _check_report(sw)
    assert rep.converged and rep.error_estimate == max(r["report"]["error_estimate"] for r in sw.results)
    assert not _check_report(bad).converged and "0 of 1" in bad.message


# -- the one record layout ------------------------------------------------------------------
def test_records_carry_the_report_and_one_layout() -> None:
    from ngf_spectral import GLASS_BEADS, froude_curve, solve_incline
    from ngf_spectral.io.export import make_record, to_dict, to_record

    flow = solve_incline(GLASS_BEADS, 24.0, 10.0)
    rec = to_record(flow, profiles=False)
    assert to_dict is to_record
    assert list(rec)[:1] == ["kind"] and rec["kind"] == "InclineFlow"
    assert rec["report"] == json.loads(json.dumps(dataclasses.asdict(flow.report())))
    assert rec["units"]["error_estimate"].startswith("1 (relative")
    keys = list(make_record("X", {"Fr": 1.0}, {"theta_deg": 24.0}))
    assert keys == ["kind", "Fr", "version", "parameters", "units"]
    assert list(rec).index("Fr") < list(rec).index("version") < list(rec).index("parameters")
    c = to_record(froude_curve([2.0, 3.0]))
    assert c["report"]["N"] == max(c["profiles"]["N"])


def test_cli_json_uses_the_same_layout(capsys: pytest.CaptureFixture[str]) -> None:
    from ngf_spectral.cli.main import main

    assert main(["incline", "--theta", "24", "--H", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out)[0] == "kind" and list(out)[-2:] == ["parameters", "units"]
    assert out["units"]["theta_deg"] == "degrees"  # the one unit table


# -- CSV: a '#' inside a text cell is quoted ------------------------------------------------
def test_hash_in_a_text_cell_is_quoted() -> None:
    from ngf_spectral.io.export import write_table

    buf = io.StringIO()
    write_table(buf, {"name": ["run #1", "plain"], "x": [1.5, 2.0]}, {"source": "data#2.csv"})
    lines = buf.getvalue().splitlines()
    assert lines == ["name,x", "# source: data#2.csv", '"run #1",1.5', "plain,2.0"]


def test_pandas_reads_hash_cells_back() -> None:
    """The reader the issue names: pandas.read_csv(comment='#') keeps a quoted '#'."""
    pd = pytest.importorskip("pandas")
    from ngf_spectral.io.export import write_table

    buf = io.StringIO()
    write_table(buf, {"error": ["ValueError: theta #3, bad", 'say "x"'], "Fr": [0.25, 1e-300]},
                {"message": "line one\nline two # with hash"})
    df = pd.read_csv(io.StringIO(buf.getvalue()), comment="#")
    assert list(df["error"]) == ["ValueError: theta #3, bad", 'say "x"']
    assert list(df["Fr"]) == [0.25, 1e-300]


# -- near onset: the estimate meets tol, or the result says it does not --------------------
@pytest.mark.parametrize("e", [2.0**-52, 1e-12, 1e-8, 1e-6, 1e-5, 1e-4, 3e-4, 1e-3])
def test_froude_curve_near_onset_meets_tol(e: float) -> None:
    """Eq. 18's onset is R = 1 exactly: near it Fr comes from the onset expansion (Fresnel
    closed forms plus a measured third term) wherever that beats the discrete solve, whose
    own onset is R = 1 only to round-off; every estimate is then below tol = 1e-10."""
    from ngf_spectral import froude_curve
    from ngf_spectral.analysis.asymptotics import onset_expansion

    c = froude_curve([1.0 + e, 3.0])
    assert c.converged and c.error_estimate[0] <= 1e-10, c.message
    ex = onset_expansion()
    e = (1.0 + e) - 1.0  # the e the input really carries (exact in floating point)
    # the first two terms alone are within s3 e^2/s1 ~ 0.53 e^2 (relative) of Fr
    assert abs(c.Fr[0] / (ex.slope * e + ex.second * e**2) - 1.0) <= 0.6 * e**2 + 1e-15


@pytest.mark.parametrize("e", [1e-4, 2e-4, 1e-3])
def test_froude_curve_near_onset_against_mpmath(e: float) -> None:
    """Against the mpmath shooting reference; that reference takes a = pi^2 R^2/4 rounded to a
    double, which moves its own onset by ~1e-16 and so its Fr by ~1.1e-16/(2e) relative."""
    from reference import fr_eq18

    from ngf_spectral import froude_curve

    c = froude_curve([1.0 + e])
    ref = fr_eq18(1.0 + e)
    assert abs(c.Fr[0] - ref) / ref <= c.error_estimate[0] + 2 * 1.1e-16 / (2 * e)


def test_incline_near_onset_is_flagged_not_returned_as_accurate(capsys: pytest.CaptureFixture[str]) -> None:
    """The dimensional onset is H_stop, known to 4 eps: at H = H_stop (1 + 1e-9) Fr is determined
    only to ~1e-6 relative by the input itself.  The flow says so (converged False, message),
    and the CLI prints one warning line."""
    from ngf_spectral import GLASS_BEADS, JopRheology, solve_incline
    from ngf_spectral.cli.main import main

    H = float(JopRheology(GLASS_BEADS).hstop(24.0)) * (1 + 1e-9)
    f = solve_incline(GLASS_BEADS, 24.0, H)
    assert f.flowing and not f.converged and f.error_estimate > 1e-10
    assert "rounding of H_stop" in f.message and not f.report().converged
    assert solve_incline(GLASS_BEADS, 24.0, 10.0).converged
    assert main(["incline", "--theta", "24", "--H", repr(H)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ngf-spectral: warning: Fr is known only to")


# -- the contract end to end, as a property ---------------------------------------------------
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@given(theta=st.floats(21.0, 32.5), log_ratio=st.floats(-14.0, 1.5), log_tol=st.floats(-13.0, -4.0))
def test_no_flow_is_returned_as_accurate_beyond_its_tol(theta: float, log_ratio: float, log_tol: float) -> None:
    """Any angle, thickness from 1e-14 above H_stop to 30 H_stop, any tol: a returned flow either
    meets tol (converged) or says it does not (converged False, with the reason)."""
    from ngf_spectral import GLASS_BEADS, JopRheology, solve_incline
    from ngf_spectral.errors import NoSteadyStateError

    hs = float(JopRheology(GLASS_BEADS).hstop(theta))
    H, tol = hs * (1.0 + 10.0**log_ratio), 10.0**log_tol
    try:
        f = solve_incline(GLASS_BEADS, theta, H, tol=tol)
    except (NoSteadyStateError, ValueError):  # above theta_2, or outside the supported range: said so
        return
    rep = f.report()
    assert rep.converged == (rep.error_estimate <= tol) or not f.flowing
    if not rep.converged:
        assert "known only to" in rep.message


@given(log_e=st.floats(-15.5, 3.0), log_tol=st.floats(-12.0, -4.0))
def test_no_froude_point_is_returned_as_accurate_beyond_its_tol(log_e: float, log_tol: float) -> None:
    from ngf_spectral import froude_curve

    tol = 10.0**log_tol
    c = froude_curve([1.0 + 10.0**log_e], tol=tol)
    assert c.converged == bool(np.all(c.error_estimate <= tol))
    assert c.converged or "known only to" in c.message


# -- the base's value semantics: every result type pickles, copies, compares and prints --------
import copy  # noqa: E402
import pickle  # noqa: E402

from test_results_immutable import reachable  # noqa: E402

from ngf_spectral.results import REPORT_FIELDS as BASE_REPORT_FIELDS  # noqa: E402
from ngf_spectral.results import FrozenResult  # noqa: E402

PART_TYPES = [c for c in _package_classes() if issubclass(c, FrozenResult) and not issubclass(c, Result)
              and c is not FrozenResult]


def test_report_fields_are_declared_once_in_the_base() -> None:
    """The four report fields are the base's keyword-only fields; no result type declares them
    again (as a field, a class attribute or a property), and every one keeps the base's repr
    and equality (declared ``@dataclass(frozen=True, repr=False, eq=False)``)."""
    assert BASE_REPORT_FIELDS == REPORT_FIELDS
    base = {f.name: f for f in dataclasses.fields(Result)}
    assert all(base[n].kw_only for n in (*REPORT_FIELDS, "status"))
    for cls in RESULT_TYPES:
        own = [n for c in cls.__mro__[: cls.__mro__.index(Result)]
               for n in (*vars(c), *vars(c).get("__annotations__", {})) if n in REPORT_FIELDS]
        assert not own, f"{cls.__name__} declares {own} again"
        assert cls.__repr__ is Result.__repr__ and cls.__eq__ is Result.__eq__, cls.__name__
        assert cls.__hash__ is None, cls.__name__  # value equality over arrays: unhashable
        assert {f.name for f in dataclasses.fields(cls)} >= {*REPORT_FIELDS, "status"}


def test_a_report_field_neither_given_nor_derived_is_an_error() -> None:
    from ngf_spectral.analysis.hysteresis_loop import LoopConvergence

    with pytest.raises(TypeError, match="error_estimate"):
        LoopConvergence(thresholds=None, loops=[], N=3, converged=True, message="x")  # type: ignore[arg-type]


def _synthetic_value(annotation: str, name: str) -> object:
    """A stand-in field value by the field's annotation: arrays with a NaN (NaN-aware equality),
    mappings of arrays (read-only mappings must survive pickling), nested parts as None."""
    a = annotation.replace(" ", "")
    if "ndarray" in a.split("|")[0] or a.startswith("np.ndarray"):
        return np.array([0.5, np.nan, 2.0, -1.0])
    first = a.split("|")[0]
    for prefix, value in (("float", 0.25), ("int", 7), ("bool", True), ("str", f"{name} text")):
        if first == prefix:
            return value
    if first.startswith(("dict", "Mapping")):
        return {"a": np.arange(3.0), "b": [1.0, np.nan]}
    if first.startswith(("tuple", "list", "Sequence")) and ("float" in first or "int" in first):
        return [1.0, 2.0, np.nan]
    if first.startswith(("tuple", "list", "Sequence")):
        return ()
    return None


def _synthetic(cls: type) -> FrozenResult:
    """An instance of ``cls`` with stand-in fields, built the way unpickling builds one (no
    __post_init__: the values need not be consistent, only of the declared kinds)."""
    hints = {}
    for c in reversed(cls.__mro__):
        hints.update(vars(c).get("__annotations__", {}))
    state = {f.name: _synthetic_value(str(hints.get(f.name, "")), f.name) for f in dataclasses.fields(cls)}
    if issubclass(cls, Result):
        state.update(N=24, converged=True, message="resolved at N = 24", error_estimate=np.array([1e-12, np.nan]),
                     status=None)
    obj = cls.__new__(cls)
    obj.__setstate__(state)
    return obj


def _check_value_semantics(result: object) -> None:
    """Pickles and deep-copies to an equal, still read-only result; prints in a few lines."""
    for twin in (pickle.loads(pickle.dumps(result)), copy.deepcopy(result)):
        assert type(twin) is type(result)
        assert twin == result and not (twin != result)
        parts = list(reachable(twin))
        for p in parts:
            assert not isinstance(p, dict | list), f"a writable {type(p).__name__} in {type(result).__name__}"
            if isinstance(p, np.ndarray):
                assert not p.flags.writeable, f"a writable array in {type(result).__name__}"
    text = repr(result)
    assert len(text) <= 1000 and len(text.splitlines()) <= 10, text
    assert text.startswith(type(result).__name__ + "(") and "message" in text
    assert "np." not in text and "array(" not in text  # numbers as written, arrays by shape
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.N = 3  # type: ignore[attr-defined]
    with pytest.raises(TypeError):
        hash(result)


@pytest.mark.parametrize("cls", RESULT_TYPES, ids=lambda c: c.__name__)
def test_every_result_type_pickles_copies_compares_and_prints(cls: type) -> None:
    result = _synthetic(cls)
    _check_value_semantics(result)
    assert any(isinstance(p, np.ndarray) for p in reachable(result))  # the check saw arrays


@pytest.mark.parametrize("cls", PART_TYPES, ids=lambda c: c.__name__)
def test_every_part_of_a_result_pickles_copies_and_compares(cls: type) -> None:
    """The frozen parts of results (Newton reports, sweep outcomes, H_stop data, ...) compare by
    value too (a dataclass's own == fails on arrays) and stay read-only through pickling."""
    assert cls.__eq__ is FrozenResult.__eq__ and cls.__hash__ is None, cls.__name__
    part = _synthetic(cls)
    for twin in (pickle.loads(pickle.dumps(part)), copy.deepcopy(part)):
        assert twin == part
        assert not any(isinstance(p, dict | list) or isinstance(p, np.ndarray) and p.flags.writeable
                       for p in reachable(twin))


@pytest.fixture(scope="module")
def real_results() -> dict[str, object]:
    """A few real results, the kinds the issue names among them (all cheap: ~0.5 s together)."""
    from ngf_spectral import GLASS_BEADS, JopRheology, froude_curve, solve_incline
    from ngf_spectral.analysis.calibrate import calibrate, hstop_data
    from ngf_spectral.analysis.hstop import stopping_height
    from ngf_spectral.io.sweep import SerialExecutor, incline_point, sweep
    from ngf_spectral.solvers.eigen import spectrum

    rh = JopRheology(GLASS_BEADS)
    th = np.array([22.0, 24.0, 26.0, 28.0])
    flow = solve_incline(GLASS_BEADS, 24.0, 10.0)
    return {
        "flow": flow,
        "state": flow.state,
        "rest": solve_incline(GLASS_BEADS, 24.0, 2.0),
        "froude": froude_curve([1.0, 3.0]),
        "spectrum": spectrum(flow.state.problem, flow.state, modes=2),
        "hstop": stopping_height(rh, 24.0),
        "calibration": calibrate(hstop_data(th, rh.hstop(th) * (1 + 0.01 * np.array([1, -1, 1, -1]))), fit=["A"]),
        "sweep": sweep(incline_point, {"theta_deg": [24.0], "H_over_d": [1.0, 10.0]},
                       executor=SerialExecutor(), quiet=True),
    }


@pytest.mark.parametrize("name", ["flow", "state", "rest", "froude", "spectrum", "hstop", "calibration", "sweep"])
def test_real_results_pickle_copy_compare_and_print(real_results: dict[str, object], name: str) -> None:
    _check_value_semantics(real_results[name])


def test_equality_is_by_value(real_results: dict[str, object]) -> None:
    from ngf_spectral import GLASS_BEADS, solve_incline

    flow = real_results["flow"]
    again = solve_incline(GLASS_BEADS, 24.0, 10.0)
    assert again == flow  # deterministic: the same answer twice
    assert solve_incline(GLASS_BEADS, 24.0, 10.5) != flow
    assert dataclasses.replace(flow, version="other") != flow  # type: ignore[type-var]
    assert flow != real_results["rest"] and flow != "flow"


def test_derived_report_fields_follow_replace(real_results: dict[str, object]) -> None:
    """A type that writes its message from its fields writes it again on dataclasses.replace."""
    rest = real_results["rest"]
    bistable = dataclasses.replace(rest, coexisting_Fr=0.5)  # type: ignore[type-var]
    assert "bistable" in bistable.message and "bistable" not in rest.message  # type: ignore[attr-defined]


def test_a_fit_and_a_sweep_come_back_from_a_process_pool(real_results: dict[str, object]) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from ngf_spectral.analysis.calibrate import calibrate

    fit = real_results["calibration"]
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as ex:
        back = ex.submit(calibrate, fit.data, fit=["A"]).result()  # type: ignore[attr-defined]
        echoed = ex.submit(copy.copy, real_results["sweep"]).result()
    assert back == fit and not back.covariance.flags.writeable
    assert echoed == real_results["sweep"]


def test_nested_mesh_is_not_assignable(real_results: dict[str, object]) -> None:
    """The plain objects inside a result (mesh, grid, basis) refuse assignment, also after a copy."""
    state = real_results["state"]
    for mesh in (state.mesh, copy.deepcopy(state).mesh, pickle.loads(pickle.dumps(state)).mesh):  # type: ignore[attr-defined]
        for part in (mesh, mesh.grid, mesh.grid.basis):
            with pytest.raises(AttributeError, match="read-only: cannot set 'N'"):
                part.N = 3
            with pytest.raises(AttributeError, match="read-only"):
                del part.N
            assert part.N == state.N  # type: ignore[attr-defined]
        with pytest.raises(ValueError, match="read-only"):
            mesh.grid.basis.breakpoints[0] = 0.5


def test_repr_is_short_and_names_the_report(real_results: dict[str, object]) -> None:
    text = repr(real_results["flow"])
    first = text.splitlines()[0]
    assert first.startswith("InclineFlow(converged=True, N=") and "error_estimate=" in first
    assert "g float64[" in text and "Fr=" in text  # arrays by shape, scalars by value
    assert len(repr(real_results["froude"]).splitlines()) <= 10


def test_value_equality_rules() -> None:
    """values_equal, the == of every result: arrays by shape and element with NaN equal to NaN,
    floats the same way, containers element by element, a mapping whatever its key order."""
    from ngf_spectral.results import values_equal

    nan = float("nan")
    assert values_equal(np.array([1.0, nan]), np.array([1.0, nan]))
    assert not values_equal(np.array([1.0, nan]), np.array([1.0, 2.0]))
    assert not values_equal(np.zeros(2), np.zeros((2, 1)))  # shape matters
    assert not values_equal(np.zeros(2), [0.0, 0.0])  # an array is not a list
    assert values_equal(nan, np.float64(nan)) and values_equal(0.0, -0.0) and not values_equal(1.0, 1.0 + 1e-16 * 4)
    assert values_equal({"a": np.arange(2.0), "b": 1}, {"b": 1, "a": np.arange(2.0)})
    assert not values_equal({"a": 1}, {"a": 1, "b": 2})
    assert values_equal((1, [np.ones(1)]), (1, (np.ones(1),)))  # a frozen list is a tuple
    assert not values_equal((1, 2), (1, 2, 3))
