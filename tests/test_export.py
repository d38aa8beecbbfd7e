"""Take-away results: dict / JSON / CSV of every result type, and --csv/--json on the CLI.

The reference for every exported value is the attribute of the result object
it came from (the export must be lossless: CSV cells are written with repr and
read back bit for bit) and, for the CLI, the same computation in Python.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ngf_spectral import GLASS_BEADS, FluidityProblem, __version__, make_rheology
from ngf_spectral.analysis.froude import froude_curve
from ngf_spectral.analysis.incline import incline_curve, solve_incline
from ngf_spectral.cli.main import main
from ngf_spectral.io.export import (
    columns,
    describe_material,
    jsonable,
    record_rows,
    to_csv,
    to_dict,
    to_json,
)
from ngf_spectral.solvers.bvp import solve_steady
from ngf_spectral.solvers.eigen import spectrum

M = GLASS_BEADS


def strict_loads(text: str):
    def no(c):
        raise ValueError(c)

    return json.loads(text, parse_constant=no)


def read_csv(text: str) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns (numeric) and the ``# key: value`` metadata of an exported CSV."""
    meta = {}
    for line in text.splitlines():
        if line.startswith("# "):
            k, _, v = line[2:].partition(": ")
            meta[k] = v
    arr = np.genfromtxt(io.StringIO(text), delimiter=",", names=True)
    return {n: np.atleast_1d(arr[n]) for n in arr.dtype.names}, meta


def test_jsonable_conventions() -> None:
    assert jsonable({"a": math.inf, "b": -math.inf, "c": math.nan, "d": np.float64(2.5), "e": np.arange(3),
                     "f": (np.int64(1), np.bool_(True))}) == {"a": "inf", "b": "-inf", "c": None, "d": 2.5,
                                                              "e": [0, 1, 2], "f": [1, True]}


def test_incline_flow_dict_json_csv() -> None:
    flow = solve_incline(M, 24.0, 12.0)
    rh = make_rheology("jop", M)
    d = to_dict(flow, parameters=rh)
    assert d["kind"] == "InclineFlow" and d["version"] == __version__
    p = d["parameters"]
    assert (p["theta_deg"], p["H_over_d"], p["z_top"], p["rheology"], p["surface"], p["base"]) == (
        24.0, 12.0, 0.5, "jop", "neumann", "dirichlet")
    assert (p["mu_s"], p["mu2"], p["b"], p["A"], p["phi"]) == (M.mu_s, M.mu2, M.b, M.A, M.phi)
    assert d["Fr"] == flow.Fr and d["N"] == flow.N and d["flowing"] is True
    for k in ("z", "g", "shear_rate", "velocity"):
        assert d["profiles"][k] == getattr(flow, k).tolist()
    assert d["units"]["velocity"] == "sqrt(G d)"
    assert strict_loads(to_json(flow, parameters=rh)) == d
    buf = io.StringIO()
    to_csv(flow, buf, parameters=rh)
    cols, meta = read_csv(buf.getvalue())
    assert list(cols) == ["z", "g", "shear_rate", "velocity"]
    for k, v in cols.items():
        np.testing.assert_array_equal(v, getattr(flow, k))  # bit for bit
    assert meta["version"] == __version__ and float(meta["Fr"]) == flow.Fr and float(meta["A"]) == M.A
    assert "profiles" not in to_dict(flow, profiles=False)


def test_static_flow_inf_is_json_safe() -> None:
    flow = solve_incline(M, 15.0, 10.0)  # below theta_1: static at every H, H_stop = inf
    d = to_dict(flow)
    assert d["hstop_over_d"] == "inf" and d["flowing"] is False
    strict_loads(to_json(flow))


def test_froude_curve() -> None:
    curve = froude_curve([1.0, 2.0, 5.0], profiles=True)
    d = to_dict(curve)
    assert d["kind"] == "FroudeCurve" and d["parameters"]["beta"] == 0.136
    assert d["profiles"]["Fr"] == curve.Fr.tolist()
    buf = io.StringIO()
    to_csv(curve, buf)
    cols, meta = read_csv(buf.getvalue())
    np.testing.assert_array_equal(cols["R"], curve.R)
    np.testing.assert_array_equal(cols["Fr"], curve.Fr)
    assert meta["kind"] == "FroudeCurve"


def test_spectrum_and_steady_state() -> None:
    flow = solve_incline(M, 24.0, 12.0)
    sp = spectrum(flow.state.problem, flow.state, modes=2)
    d = to_dict(sp)
    assert d["kind"] == "Spectrum" and d["growth_rates"] == sp.growth_rates.tolist()
    assert d["parameters"]["a"] == flow.state.problem.a and d["parameters"]["kappa"] == M.A**2
    c = columns(sp)
    assert list(c) == ["z", "eigenfunction_1", "eigenfunction_2"]
    np.testing.assert_array_equal(c["eigenfunction_2"], sp.eigenfunctions[:, 1])
    st = flow.state
    d = to_dict(st)
    assert d["kind"] == "SteadyState" and d["first_moment"] == st.first_moment()
    buf = io.StringIO()
    to_csv(st, buf, metadata=False)
    assert not buf.getvalue().startswith("#") and "#" not in buf.getvalue()
    cols, _ = read_csv(buf.getvalue())
    np.testing.assert_array_equal(cols["dg_dz"], st.w)


def test_raw_steady_state() -> None:
    p = FluidityProblem(a=(0.5 * math.pi) ** 2 * 4.0, b=1.0, H=1.0)
    st = solve_steady(p, lambda z: 2.0 * np.cos(0.5 * np.pi * z))
    assert to_dict(st)["parameters"]["b"] == 1.0


def test_list_of_flows_one_row_per_flow(tmp_path: Path) -> None:
    flows = incline_curve(M, 25.0, [1.0, 8.0, 16.0])
    f = tmp_path / "curve.csv"
    to_csv(flows, f, parameters=M)
    rows = list(csv.DictReader(ln for ln in f.read_text().splitlines() if not ln.startswith("#")))
    assert [float(r["H_over_d"]) for r in rows] == [1.0, 8.0, 16.0]
    assert [float(r["Fr"]) for r in rows] == [fl.Fr for fl in flows]
    assert rows[0]["flowing"] == "False" and float(rows[2]["A"]) == M.A
    d = to_dict(flows)
    assert d["kind"] == "list" and len(d["items"]) == 3


def test_generic_dataclass_and_errors() -> None:
    @dataclasses.dataclass(frozen=True)
    class Toy:
        x: np.ndarray
        y: np.ndarray
        label: str
        N: int
        error_estimate: float

    t = Toy(np.arange(3.0), np.arange(3.0) ** 2, "toy", 7, 1e-12)
    d = to_dict(t)
    assert d["kind"] == "Toy" and d["label"] == "toy" and d["profiles"]["y"] == [0.0, 1.0, 4.0]
    assert list(columns(t)) == ["x", "y"]
    with pytest.raises(ValueError, match="cannot export"):
        to_dict(3.0)
    with pytest.raises(ValueError, match="parameters"):
        to_dict(t, parameters=3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="Material or a Rheology"):
        describe_material("glass")  # type: ignore[arg-type]


def test_describe_consistent_rheology() -> None:
    assert describe_material(make_rheology("consistent", M))["beta"] == 0.136
    d = describe_material(make_rheology("consistent", M, B=2.17))
    assert d["beta"] is None and d["B"] == 2.17


# -- the CLI writes --csv and --json everywhere -----------------------------------------
def run(capsys, argv):
    assert main(argv) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def test_cli_incline_csv_matches_json(tmp_path: Path, capsys) -> None:
    f = tmp_path / "flow.csv"
    d = strict_loads(run(capsys, ["incline", "--theta", "24", "--H", "12", "--A", "0.5", "--json", "--csv", str(f)]))
    flow = solve_incline(M.replace(A=0.5), 24.0, 12.0)
    assert d["Fr"] == flow.Fr and d["parameters"]["A"] == 0.5 and d["version"] == __version__
    cols, meta = read_csv(f.read_text())
    np.testing.assert_array_equal(cols["velocity"], flow.velocity)
    assert float(meta["A"]) == 0.5 and float(meta["tol"]) == 1e-10


def test_cli_hstop_csv(tmp_path: Path, capsys) -> None:
    f = tmp_path / "h.csv"
    rows = record_rows(strict_loads(run(capsys, ["hstop", "--theta", "15", "24", "--json", "--csv", str(f)])))
    assert rows[0]["hstop_over_d"] == "inf" and rows[1]["version"] == __version__ and rows[1]["A"] == M.A
    cols, meta = read_csv(f.read_text())
    assert cols["hstop_over_d"][0] == math.inf and cols["hstop_over_d"][1] == rows[1]["hstop_over_d"]
    assert meta["unit.hstop_over_d"] == "d" and meta["A"] == repr(M.A)  # the CSV says its units


def test_cli_growth_and_froude_csv(tmp_path: Path, capsys) -> None:
    f = tmp_path / "g.csv"
    d = strict_loads(run(capsys, ["growth", "--theta", "24", "--H", "5", "--modes", "2", "--json", "--csv", str(f)]))
    cols, meta = read_csv(f.read_text())
    assert [float(v) for v in cols["growth_rates"]] == d["profiles"]["growth_rates"] and meta["mu_s"] == repr(M.mu_s)
    assert meta["unit.growth_rates"] == "1/t0"
    f2 = tmp_path / "fr.csv"
    run(capsys, ["froude", "--R", "2", "--csv", str(f2)])
    cols, meta = read_csv(f2.read_text())
    assert cols["Fr"][0] == froude_curve([2.0]).Fr[0] and meta["version"] == __version__


@pytest.mark.parametrize("cmd", [["incline", "--theta", "24", "--H", "12"], ["hstop", "--theta", "24"],
                                 ["growth", "--theta", "24", "--H", "5"], ["froude", "--R", "2"]])
def test_cli_unwritable_csv_is_one_line_error(tmp_path: Path, capsys, cmd) -> None:
    bad = str(tmp_path / "no" / "such" / "dir.csv")
    assert main([*cmd, "--csv", bad]) == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and err.count("\n") == 1


# -- writing files: never a file descriptor, never a directory, never half a file -------------------
def test_to_json_refuses_an_int_path_and_leaves_fd_2_open(tmp_path: Path) -> None:
    import os

    flow = froude_curve([2.0])
    with pytest.raises(ValueError, match=r"path = 2 is not a file path.*indent=2"):
        to_json(flow, 2)  # type: ignore[arg-type]
    os.fstat(2)  # still open (the bug wrote to stderr and closed it)
    with pytest.raises(ValueError, match="path = True"):
        to_json(flow, True)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="is a directory"):
        to_json(flow, tmp_path)
    with pytest.raises(ValueError, match="is a directory"):
        to_csv(flow, str(tmp_path))
    with pytest.raises(ValueError, match="not a file path"):
        to_csv(flow, 3)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


def test_writes_are_atomic(tmp_path: Path) -> None:
    from ngf_spectral.io.export import atomic_open

    target = tmp_path / "result.json"
    target.write_text("good\n")
    target.chmod(0o640)
    with pytest.raises(RuntimeError), atomic_open(target) as fh:
        fh.write("half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "good\n"  # the old file survives an interrupted write
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]  # and no temporary is left
    to_json(froude_curve([2.0]), target)
    assert strict_loads(target.read_text())["kind"] == "FroudeCurve"
    assert target.stat().st_mode & 0o777 == 0o640  # the mode of the file it replaced
    fresh = tmp_path / "new.csv"
    to_csv(froude_curve([2.0]), fresh)
    import os

    umask = os.umask(0)
    os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask  # as open(path, "w") would create it
    with pytest.raises(FileNotFoundError):
        to_csv(froude_curve([2.0]), tmp_path / "missing" / "x.csv")  # parents are not created


def test_atomic_open_writes_through_devices() -> None:
    from ngf_spectral.io.export import atomic_open

    with atomic_open("/dev/null") as fh:  # not replaced by a regular file
        fh.write("x")
    assert not Path("/dev/null").is_file()


def test_cli_outputs_are_written_atomically(tmp_path: Path, capsys) -> None:
    f = tmp_path / "h.csv"
    f.write_text("previous\n")
    assert main(["hstop", "--theta", "24", "--csv", str(f), "--mu2", "0.1"]) == 2  # fails before writing
    assert f.read_text() == "previous\n"
    capsys.readouterr()
    run(capsys, ["hstop", "--theta", "24", "--csv", str(f)])
    assert f.read_text().startswith("theta_deg,") and [p.name for p in tmp_path.iterdir()] == ["h.csv"]
