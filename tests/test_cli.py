"""CLI: JSON output against the closed forms, errors as one line + exit 2."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.cli.main import main
from ngf_spectral.io.export import record_rows

PAPER_ANGLES = ["22.5", "24", "25.5", "27", "28.5", "30"]


def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def run_rows(capsys: pytest.CaptureFixture[str], argv: list[str]):
    """A tabular command's record (one shape for all: the table under profiles) as rows."""
    rec = run_json(capsys, argv)
    assert set(rec) >= {"kind", "version", "parameters", "units", "profiles"}
    return record_rows(rec)


def test_hstop_json_paper_angles(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_rows(capsys, ["hstop", "--theta", *PAPER_ANGLES, "--json"])
    assert [r["theta_deg"] for r in rows] == [float(t) for t in PAPER_ANGLES]
    m = GLASS_BEADS
    for r in rows:
        t = math.tan(math.radians(r["theta_deg"]))
        eq11 = math.pi * m.A / 2 * math.sqrt((m.mu2 - t) / (m.delta_mu * (t - m.mu_s)))
        assert r["hstop_over_d"] == pytest.approx(eq11, rel=1e-14)
        assert r["rheology"] == "jop"


def test_hstop_material_override(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_rows(capsys, ["hstop", "--theta", "25", "--A", "1.0", "--rheology", "linear", "--json"])
    expected = JopRheology(GLASS_BEADS).hstop(25.0)  # different rheology and A: must differ
    assert rows[0]["hstop_over_d"] != pytest.approx(expected)
    t = math.tan(math.radians(25.0))
    assert rows[0]["hstop_over_d"] == pytest.approx(math.pi / 2 / math.sqrt(t - GLASS_BEADS.mu_s))


def test_hstop_static_angle_json_inf(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_rows(capsys, ["hstop", "--theta", "15", "40", "--json"])
    assert rows[0]["hstop_over_d"] == "inf" and rows[1]["hstop_over_d"] == 0.0


def test_hstop_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hstop", "--theta", "24"]) == 0
    out = capsys.readouterr().out
    assert "hstop_over_d" in out and "2.61" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["hstop", "--theta", "95"], "theta_deg"),
        (["hstop", "--theta", "x"], "invalid float"),
        (["hstop", "--theta", "24", "--mu2", "0.1"], "mu2"),
        (["hstop", "--theta", "24", "--phi", "nan"], "phi"),
        (["hstop", "--theta", "24", "--rheology", "nope"], "rheology"),
        (["nosuchcommand"], "invalid choice"),
        ([], ""),
    ],
)
def test_cli_errors_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert "Traceback" not in err


def test_reproduce_runs(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    # the smoke version of the main job (the full job is what CI's first command runs)
    argv = ["reproduce", "--small", "--only", "fig2b_hstop", "--formats", "png", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert "H_stop" in capsys.readouterr().out
    assert (tmp_path / "fig2b_hstop.png").stat().st_size > 0


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert "ngf-spectral" in capsys.readouterr().out


def test_hstop_check_adds_the_eigen_value(capsys: pytest.CaptureFixture[str]) -> None:
    # the eigenproblem (an independent method) against the closed form Eq. 11, on request only:
    # the default answer needs no solver (and no scipy import)
    rec = run_json(capsys, ["hstop", "--theta", "24", "27", "--check", "--json"])
    for r in record_rows(rec):
        assert r["hstop_eigen_over_d"] == pytest.approx(r["hstop_over_d"], rel=1e-12)
    assert rec["units"]["hstop_eigen_over_d"] == "d"
    assert "hstop_eigen_over_d" not in run_rows(capsys, ["hstop", "--theta", "24", "--json"])[0]
    assert main(["hstop", "--theta", "24", "--check"]) == 0
    assert "hstop_eigen_over_d" in capsys.readouterr().out


def test_hstop_robin_base_from_eigenproblem(capsys: pytest.CaptureFixture[str]) -> None:
    # Neumann surface, Robin base g + ell g_z = 0: cos(kH) - ell k sin(kH) = 0 with
    # k = sqrt(source)/A, so H_stop = arctan(1/(ell k))/k (derived by hand).
    rows = run_rows(capsys, ["hstop", "--theta", "24", "--base", "robin:1", "--json"])
    jop = JopRheology(GLASS_BEADS)
    k = math.sqrt(jop.source(math.tan(math.radians(24.0)))) / GLASS_BEADS.A
    assert rows[0]["hstop_over_d"] == pytest.approx(math.atan(1 / k) / k, rel=1e-12)
    assert rows[0]["method"].startswith("eigen")


def test_growth_json(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["growth", "--theta", "24", "--H", "5", "--modes", "2", "--json"])
    jop = JopRheology(GLASS_BEADS)
    src = jop.source(math.tan(math.radians(24.0)))
    A2 = GLASS_BEADS.A ** 2
    expected = [src - A2 * ((2 * j + 1) * math.pi / 10) ** 2 for j in range(2)]
    assert out["profiles"]["growth_rates"] == pytest.approx(expected, rel=1e-12)
    assert out["N"] > 0 and out["report"]["error_estimate"] < 1e-10
    assert len(out["profiles"]["error_estimate"]) == 2  # one relative estimate per rate, as in Python


def test_growth_flowing_state_is_stable(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["growth", "--theta", "24", "--H", "5", "--state", "flowing", "--json"])
    assert out["profiles"]["growth_rates"][0] < 0


def base_layer_mode_limit() -> float:
    """sigma_1/(kappa a) of the flowing state as H/H_stop -> infinity: the base boundary layer's bound mode.

    Across the base layer (width ~H_stop << H) sqrt(z + z_top) = sqrt(H) to O(1/R), so the steady
    state is g = (a sqrt(H)/b) f(y) with f'' + a (f - f^2) = 0, f(0) = 0, f(inf) = 1, i.e.
    f = 1 - (3/2) sech^2(s), s = sqrt(a) y/2 + c, sech^2 c = 2/3.  The linearisation
    phi'' + a (1 - 2 f) phi = (sigma/kappa) phi is, in s, the Poeschl-Teller operator
    (a/4)(phi_ss + 12 sech^2(s) phi - 4 phi); its solution decaying like exp(-k s) is
    (-d/ds + 3 tanh)(-d/ds + 2 tanh)(-d/ds + tanh) exp(-k s), and Dirichlet at s = c gives
    3 k^3 + 6 sqrt(3) k^2 + 3 k - 4 sqrt(3) = 0 (one positive root), sigma/(kappa a) = (k^2 - 4)/4.
    """
    roots = np.roots([3.0, 6.0 * math.sqrt(3.0), 3.0, -4.0 * math.sqrt(3.0)])
    k = float(next(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0))
    return (k * k - 4.0) / 4.0


def test_growth_flowing_state_over_the_whole_range(capsys: pytest.CaptureFixture[str]) -> None:
    """--state flowing answers up to the steady solver's H/H_stop <= 1e5 (it refused above 500, issue 12),
    and its leading rate there is the tall-layer limit: the base layer's bound mode, approached
    as 1/R; the Richardson extrapolation of R = 1e4 and ~1e5 removes the 1/R term and agrees with
    the closed form to 5.4e-10 (measured), asserted to 5e-9 (the O(1/R^2) remainder)."""
    from ngf_spectral.analysis.incline import solve_incline
    from ngf_spectral.solvers.eigen import spectrum

    hs = JopRheology(GLASS_BEADS).hstop(24.0)
    t0 = time.process_time()
    out = run_json(capsys, ["growth", "--theta", "24", "--H", "261000", "--state", "flowing", "--modes", "1",
                            "--json"])
    assert time.process_time() - t0 < 20  # CPU (a wall bound failed under load): ~2 s
    flow = solve_incline(GLASS_BEADS, 24.0, 1e4 * hs)
    assert flow.state is not None
    p = flow.state.problem
    scale = p.kappa * p.a
    s1 = spectrum(p, flow.state, modes=1).leading / scale
    R1, R2 = 1e4, 261000.0 / hs
    s2 = out["profiles"]["growth_rates"][0] / scale
    assert out["profiles"]["error_estimate"][0] < 1e-9  # relative (the one meaning of error_estimate)
    limit = base_layer_mode_limit()
    assert abs((R2 * s2 - R1 * s1) / (R2 - R1) - limit) < 5e-9
    assert 0 < s2 - limit < 0.3 / R2  # approached from above, as 1/R (0.236/R measured)


@pytest.mark.parametrize("argv, fragment", [
    (["growth", "--theta", "24", "--H", "-1"], "H_over_d"),
    (["growth", "--theta", "24", "--H", "5", "--kx", "-1"], "kx"),
    (["growth", "--theta", "24", "--H", "5", "--modes", "0"], "modes"),
    (["hstop", "--theta", "24", "--base", "robin:-1"], "ell"),
    (["hstop", "--theta", "24", "--surface", "sticky"], "sticky"),
    (["froude", "--R", "0.5"], "R"),
    (["incline", "--theta", "40", "--H", "10"], "theta_2"),
])
def test_more_cli_errors(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_incline_and_froude_json(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["incline", "--theta", "24", "--H", "2", "--json"])
    assert out["flowing"] is False and out["Fr"] == 0.0
    out = run_json(capsys, ["incline", "--theta", "24", "--H", "10", "--json"])
    assert out["flowing"] is True and out["Fr"] > 0 and out["surface_velocity"] > 0
    rows = run_rows(capsys, ["froude", "--R", "1", "3", "--json"])
    assert rows[0]["Fr"] == 0.0 and rows[1]["Fr"] > 0 and set(rows[1]) >= {"R", "Fr", "g_surface", "N", "error_estimate"}


# -- one convention for every subcommand ---------------------------------------------------
import contextlib  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from ngf_spectral._version import __version__  # noqa: E402
from ngf_spectral.cli.main import build_parser  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _subparsers() -> dict[str, object]:
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(action.choices)  # type: ignore[attr-defined]


def fast_argv(cmd: str, tmp_path: Path) -> list[str]:
    """A quick, valid call of every subcommand (a new subcommand must be added here)."""
    data = tmp_path / "hstop.csv"
    data.write_text("theta_deg,hstop_over_d\n22,6.0\n23,4.1\n24,2.7\n25,2.1\n27,1.5\n29,1.1\n")
    figs = ["--small", "--only", "fig2b_hstop", "--formats", "png", "--out", str(tmp_path / "figs")]
    return {
        "hstop": ["hstop", "--theta", "24", "27"],
        "thetastop": ["thetastop", "--H", "5", "10"],
        "growth": ["growth", "--theta", "24", "--H", "5", "--modes", "2"],
        "incline": ["incline", "--theta", "24", "--H", "10"],
        "froude": ["froude", "--R", "1.5", "3"],
        "asymptotics": ["asymptotics"],
        "calibrate": ["calibrate", str(data)],
        "sweep": ["sweep", "--theta", "24", "--H", "5", "10", "--executor", "serial"],
        "reproduce": ["reproduce", *figs],
        "figures": ["figures", *figs],
        "flowrule": ["flowrule", "--R", "1.5", "3"],
        "hysteresis": ["hysteresis", "--theta", "24"],
        "waves": ["waves", "--theta", "25", "--H", "10", "--long-wave"],
        "wellposed": ["wellposed", "--I", "0.005", "0.1"],
    }[cmd]


def _records(out: object) -> list[dict]:
    return out if isinstance(out, list) else [out]  # type: ignore[list-item, return-value]


@pytest.mark.parametrize("cmd", sorted(_subparsers()))
def test_every_subcommand_follows_the_json_convention(cmd: str, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """README "JSON convention": every record has kind, version, parameters and units beside its
    results, the units name keys that exist, and the output is strict JSON."""
    out = json.loads(run_json_text(capsys, [*fast_argv(cmd, tmp_path), "--json"]),
                     parse_constant=lambda c: pytest.fail(f"{cmd} --json wrote {c}"))
    recs = _records(out)
    assert recs, cmd
    for r in recs:
        assert isinstance(r["kind"], str) and r["kind"], cmd
        assert r["version"] == __version__, cmd
        assert isinstance(r["parameters"], dict) and r["parameters"], cmd
        assert isinstance(r["units"], dict) and all(isinstance(v, str) for v in r["units"].values()), cmd
        columns = set(r.get("profiles") or {})  # per-point columns (sweep, calibrate)
        stray = set(r["units"]) - set(r) - set(r["parameters"]) - columns - {"error_estimate", "error_estimates"}
        assert not stray, f"{cmd}: units for keys that are not in the record: {stray}"


def run_json_text(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return cap.out


def test_the_keys_scripts_read_stay_where_they_were(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_rows(capsys, ["hstop", "--theta", "24", "--json"])
    assert rows[0]["theta_deg"] == 24.0 and rows[0]["hstop_over_d"] > 0 and rows[0]["A"] == GLASS_BEADS.A
    # since issue 19 every tabular command has one shape: inputs under parameters, the table as columns
    # under profiles (README changelog); record_rows gives the rows with their inputs
    out = run_json(capsys, ["growth", "--theta", "24", "--H", "5", "--modes", "1", "--json"])
    assert len(out["profiles"]["growth_rates"]) == 1 and out["parameters"]["theta_deg"] == 24.0
    assert out["units"]["growth_rates"] == "1/t0"
    rows = run_rows(capsys, ["froude", "--R", "2", "--json"])
    assert set(rows[0]) >= {"R", "Fr", "g_surface", "N", "error_estimate"} and rows[0]["beta"] == 0.136
    out = run_json(capsys, ["asymptotics", "--theta", "25", "--json"])
    assert out["theta_deg"] == 25.0 and out["parameters"]["z_top"] == 0.5 and out["hstop_over_d"] > 0


@pytest.mark.parametrize("cmd", sorted(_subparsers()))
def test_every_help_page_has_description_example_units_json_csv(cmd: str,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main([cmd, "--help"]) == 0
    page = capsys.readouterr().out
    for fragment in ("examples:", "  $ ngf-spectral ", "units:", "--json", "--csv FILE"):
        assert fragment in page, f"{cmd} --help lacks {fragment!r}"
    description = page.split("\n\n")[1]  # usage, then the description paragraph
    assert len(description.split()) >= 20, f"{cmd} --help: description too short: {description!r}"


def test_same_option_same_default_everywhere() -> None:
    seen: dict[str, set[str]] = {}
    for name, sub in _subparsers().items():
        for action in sub._actions:  # type: ignore[attr-defined]
            for flag in action.option_strings:
                if flag in ("--z-top", "--tol", "--surface", "--base", "--rheology", "--formats"):
                    default = action.default[0] if isinstance(action.default, list) and len(action.default) == 1 \
                        else action.default
                    seen.setdefault(flag, set()).add(repr(default))
        assert name == "asymptotics" or all(a.dest != "z_top" or a.default in (0.5, [0.5])
                                            for a in sub._actions), name  # type: ignore[attr-defined]
    for flag, defaults in seen.items():
        # asymptotics keeps None for "not given" (Eq. 18 is z_top = 0; with --theta it uses 0.5)
        assert len(defaults - {"None"}) == 1, f"{flag} has different defaults: {defaults}"
    sweep_flags = {f for a in _subparsers()["sweep"]._actions for f in a.option_strings}  # type: ignore[attr-defined]
    assert {"--beta", "--B-const", "--z-top"} <= sweep_flags


def test_asymptotics_incline_default_z_top_is_half_a_grain(capsys: pytest.CaptureFixture[str]) -> None:
    from ngf_spectral.analysis.asymptotics import onset_slope_jop

    out = run_json(capsys, ["asymptotics", "--theta", "25", "--json"])
    assert out["z_top"] == 0.5
    assert out["onset_slope"] == pytest.approx(onset_slope_jop(GLASS_BEADS, 25.0, 0.5).slope_R, rel=1e-14)
    assert main(["asymptotics", "--z-top", "0.5"]) == 2  # Eq. 18 is the exact problem
    assert "need --theta" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", ["hstop", "growth", "incline", "froude", "asymptotics", "sweep", "calibrate"])
def test_csv_dash_writes_to_stdout(cmd: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import csv
    import io

    text = run_json_text(capsys, [*fast_argv(cmd, tmp_path), "--csv", "-"])
    rows = list(csv.DictReader(ln for ln in io.StringIO(text) if not ln.startswith("#")))
    assert rows, f"{cmd} --csv - wrote no rows"
    assert not (tmp_path / "-").exists() and not Path("-").exists()
    f = tmp_path / "out.csv"
    table = run_json_text(capsys, [*fast_argv(cmd, tmp_path), "--csv", str(f)])
    written = f.read_text()  # the same CSV in the file (timings aside), and the table on stdout
    assert written.splitlines()[0] == text.splitlines()[0] and len(written.splitlines()) == len(text.splitlines())
    assert table.strip() and table != text


def test_csv_dash_and_json_together_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hstop", "--theta", "24", "--json", "--csv", "-"]) == 2
    assert "standard output" in capsys.readouterr().err


# -- angles in radians by mistake --------------------------------------------------------------
def test_radians_warning(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hstop", "--theta", "0.4189"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "warning" in err and "radians" in err and "24.0012 deg" in err
    assert main(["hstop", "--theta", "24"]) == 0 and capsys.readouterr().err == ""
    assert main(["incline", "--theta", "0.4189", "--H", "-1"]) == 2  # an error keeps its one line
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "H_over_d" in err


def test_calibration_file_in_radians_warns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "rad.csv"
    f.write_text("theta_deg,hstop_over_d\n0.384,6.0\n0.401,4.1\n0.419,2.7\n0.436,2.1\n0.471,1.5\n0.506,1.1\n")
    rc = main(["calibrate", str(f)])
    err = capsys.readouterr().err
    assert "radians" in err and "below 2 deg" in err, err
    assert rc in (0, 2) and "Traceback" not in err


# -- no tracebacks: one line, exit 2 ----------------------------------------------------------
@pytest.mark.parametrize("argv, fragment", [
    (["froude", "--R", "2", "--beta", "1e308"], "--beta"),
    (["froude", "--R", "2", "--beta", "1e-300"], "--beta"),
    (["reproduce", "--only", "fig5_frude", "--out", "IGNORED"], "fig5_frude"),
    (["figures", "--out", "/proc/x", "--only", "fig2b_hstop"], "/proc/x"),
])
def test_cli_failures_are_one_line(argv: list[str], fragment: str, capsys: pytest.CaptureFixture[str]) -> None:
    t0 = time.process_time()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert time.process_time() - t0 < 20  # refused before any figure is computed
    assert not Path("IGNORED").exists()


def test_figures_out_does_not_create_missing_parents(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "a" / "b" / "c"
    assert main(["figures", "--out", str(target), "--only", "fig2b_hstop", "--small"]) == 2
    assert "parent directory" in capsys.readouterr().err and not (tmp_path / "a").exists()


def test_output_that_is_an_input_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "data.csv"
    data.write_text("theta_deg,hstop_over_d\n22,6.0\n23,4.1\n24,2.7\n25,2.1\n27,1.5\n29,1.1\n")
    before = data.read_bytes()
    for flag in ("--csv", "--report", "--plot"):
        assert main(["calibrate", str(data), flag, str(data)]) == 2
        err = capsys.readouterr().err
        assert "input" in err and err.count("\n") == 1
    link = tmp_path / "alias.csv"
    link.symlink_to(data)
    assert main(["calibrate", str(data), "--csv", str(link)]) == 2
    assert data.read_bytes() == before


def test_closed_pipe_is_a_quiet_exit() -> None:
    # 5000 rows (~200 kB) overfill the pipe's buffer: the writer is still writing when the reader goes
    thetas = [f"{21 + 0.011 * i:.3f}" for i in range(5000)]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "ngf_spectral", "hstop", "--theta", *thetas], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()  # what `| head -1` does
    err = proc.stderr.read()
    proc.wait(timeout=60)
    assert first.startswith("theta_deg")
    assert err == "", err


def test_full_disk_is_a_one_line_error() -> None:
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    with open("/dev/full", "w") as full:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
        proc = subprocess.run([sys.executable, "-m", "ngf_spectral", "hstop", "--theta", "24"], cwd=ROOT, env=env,
                              text=True, stdout=full, stderr=subprocess.PIPE, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "No space left on device" in proc.stderr


def test_csv_to_a_full_disk_file_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    assert main(["hstop", "--theta", "24", "--csv", "/dev/full"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left" in err and "--csv" in err


def _sigint_as_from_a_terminal() -> None:
    """In the child before exec: SIGINT to its default, so that Python installs its Ctrl-C handler.
    A signal ignored in the parent stays ignored through exec, and Python then leaves it ignored:
    under a non-interactive shell's ``&`` (SIGINT ignored, POSIX), the sweep never saw the
    interrupt and ran to its end (exit 0, as if it had finished before the signal)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_during_a_process_sweep_stops_at_once() -> None:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    thetas = [str(t) for t in range(22, 30)]
    # 8 x 400 points (24 s of CPU, ~12 s on the two workers, measured): still running when the
    # interrupt lands, with points in flight (48 points took under a second after issue 23);
    # interrupted, the size costs nothing
    heights = [str(h) for h in range(300, 40300, 100)]
    args = ["sweep", "--theta", *thetas, "--H", *heights, "--executor", "process", "--workers", "2", "--quiet"]
    proc = subprocess.Popen([sys.executable, "-m", "ngf_spectral", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_sigint_as_from_a_terminal, start_new_session=True)
    try:
        # Interrupt once the pool's workers exist (imports done, points in flight): a fixed sleep
        # was too short on a loaded machine, where the imports alone took longer.
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        deadline = time.perf_counter() + 60.0
        while time.perf_counter() < deadline and proc.poll() is None:
            if not children.exists():  # no procfs: fall back to the fixed wait
                time.sleep(4.0)
                break
            if children.read_text().split():
                time.sleep(1.0)
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before the interrupt"
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        waited = time.perf_counter() - t0
    finally:
        if proc.poll() is None:  # not stopped: end it and its pool (its own session) here
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, err
    assert err.strip() == "ngf-spectral: interrupted", err
    assert waited < 5.0, f"took {waited:.1f} s to stop"


def test_help_and_hstop_import_no_solver_stack() -> None:
    """--help and hstop need neither scipy, sympy nor matplotlib (about 1 s of imports)."""
    code = ("import sys, contextlib, io\n"
            "from ngf_spectral.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['--help']); main(['hstop', '--help']); main(['hstop', '--theta', '24', '--json'])\n"
            "print(sorted(m for m in ('scipy', 'sympy', 'matplotlib') if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize("argv, fragment", [
    (["froude", "--R", "0.999"], "--R = 0.999 is outside"),  # the flag and a plain number, no numpy repr
    (["froude", "--R-range", "0.5", "2"], "--R-range RMIN = 0.5"),
    (["asymptotics", "--beta", "1e308"], "--beta = 1e+308"),
    (["incline", "--theta", "24", "--H", "10", "--beta", "-5"], "--beta applies only to --rheology consistent"),
    (["hstop", "--theta", "24", "--B-const", "2"], "--B-const applies only"),
    (["sweep", "--theta", "24", "--H", "5", "--beta", "0.1", "--executor", "serial"], "--beta applies only"),
    (["growth", "--theta", "24", "--H", "3e5", "--state", "flowing"], "H_over_d <= 100000 H_stop = 261014.98"),
])
def test_flags_that_do_not_apply_or_are_out_of_range(argv: list[str], fragment: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    t0 = time.process_time()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "np.float64" not in err
    assert time.process_time() - t0 < 10


def test_consistent_rheology_flags_are_used(capsys: pytest.CaptureFixture[str]) -> None:
    from ngf_spectral import ConsistentRheology

    rows = run_rows(capsys, ["hstop", "--theta", "25", "--rheology", "consistent", "--B-const", "2.17", "--json"])
    assert rows[0]["hstop_over_d"] == pytest.approx(float(ConsistentRheology(GLASS_BEADS, B=2.17).hstop(25.0)),
                                                    rel=1e-15)
    out = run_json(capsys, ["sweep", "--theta", "25", "--H", "10", "--rheology", "consistent", "--beta", "0.1",
                            "0.136", "--executor", "serial", "--json"])
    assert out["profiles"]["beta"] == [0.1, 0.136] and out["profiles"]["status"] == ["ok", "ok"]
    from ngf_spectral.analysis.incline import solve_incline

    assert out["profiles"]["Fr"][0] == solve_incline(GLASS_BEADS, 25.0, 10.0, rheology="consistent", beta=0.1).Fr


def test_errors_name_the_flag(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hstop", "--theta", "95"]) == 2
    assert capsys.readouterr().err.startswith("ngf-spectral: error: --theta (theta_deg) = 95.0 is outside")
    assert main(["hstop", "--theta", "24", "--mu2", "0.1"]) == 2
    assert capsys.readouterr().err.startswith("ngf-spectral: error: --mu2 = 0.1 must exceed mu_s")


def test_python_warnings_are_one_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import warnings

    import ngf_spectral.cli.hstop_command as hstop_command

    real = hstop_command.run

    def noisy(args):  # type: ignore[no-untyped-def]
        warnings.warn("overflow encountered\n  in exp", RuntimeWarning, stacklevel=1)
        return real(args)

    monkeypatch.setattr(hstop_command, "run", noisy)
    assert main(["hstop", "--theta", "24"]) == 0
    err = capsys.readouterr().err
    assert err == "ngf-spectral: warning: RuntimeWarning: overflow encountered in exp\n"
    assert main(["hstop", "--theta", "95"]) == 2  # with an error: still one line
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "note: RuntimeWarning" in err


def test_abbreviations_and_repeated_flags_are_refused(capsys) -> None:
    """'--h 5' printed the help and exited 0 (an abbreviation of --help); '--H 5 --H 6' kept 6."""
    from ngf_spectral.cli.main import main

    assert main(["hstop", "--h", "5"]) == 2
    assert main(["incline", "--theta", "24", "--H", "5", "--H", "6"]) == 2
    err = capsys.readouterr().err
    assert "--H given more than once" in err and err.count("\n") == 2


def test_the_python_api_warns_of_radians_like_the_cli() -> None:
    import math

    import pytest

    from ngf_spectral import GLASS_BEADS, solve_incline
    from ngf_spectral.errors import AngleUnitWarning

    with pytest.warns(AngleUnitWarning, match=f"{math.degrees(0.55):.6g} deg"):
        solve_incline(GLASS_BEADS, 0.55, 10)
