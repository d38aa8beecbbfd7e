"""Every derivation notebook (``derivations/*.py``, percent format) runs as a script, and opens as a
notebook: jupytext (``derivations/jupytext.toml``) pairs each with an ``.ipynb`` without rewriting it.

The scripts run in this interpreter (``runpy``, as ``__main__``, from the repository root): a fresh
interpreter apiece spent ~1.5 s each importing numpy, scipy, sympy, matplotlib and the package
(issue 23); one script (FRESH) runs in a subprocess instead, from a clean interpreter."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from scripts import run_as_main

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "derivations").glob("*.py"))
#: the notebook run in a fresh interpreter: the one whose work the tests share least (the others'
#: SymPy derivations are cached functions the symbolic tests call too: 01 took 3.2 s cold and
#: 0.4 s after tests/test_symbolic.py in the same process, 04 2.8 s and 2.1 s)
FRESH = ROOT / "derivations" / "04_flow_rule.py"
IN_PROCESS = [p for p in NOTEBOOKS if p != FRESH]


@pytest.mark.parametrize("path", IN_PROCESS, ids=[p.name for p in IN_PROCESS])
def test_notebook_runs(path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """As a script, here (tests/scripts.py: what a notebook may change globally is restored)."""
    run_as_main(path, ROOT, monkeypatch)
    assert capsys.readouterr().out  # every notebook prints its results


def test_a_notebook_runs_in_a_fresh_interpreter(tmp_path: Path) -> None:
    """One notebook (FRESH) as a subprocess: nothing the test session imported or cached is needed."""
    path = FRESH
    assert path in NOTEBOOKS
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl"))
    proc = subprocess.run(
        [sys.executable, str(path)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, (
        f"{path.name} exited with {proc.returncode}\n"
        f"--- stdout (tail) ---\n{proc.stdout[-3000:]}\n--- stderr ---\n{proc.stderr[-5000:]}"
    )


def test_notebooks_are_paired_with_ipynb() -> None:
    config = (ROOT / "derivations" / "jupytext.toml").read_text(encoding="utf-8")  # (no tomllib on 3.10)
    m = re.search(r'^formats\s*=\s*"([^"]+)"', config, re.M)
    assert m and set(m.group(1).split(",")) == {"ipynb", "py:percent"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_opens_as_a_notebook(path: Path) -> None:
    """jupytext reads the script as a valid notebook of markdown and code cells, and writes it back
    unchanged (so opening and saving it in Jupyter does not rewrite the source)."""
    jupytext = pytest.importorskip("jupytext", reason="the notebooks extra is not installed")
    import nbformat

    nb = jupytext.read(path)
    nbformat.validate(nb)
    kinds = {c.cell_type for c in nb.cells}
    assert kinds == {"markdown", "code"} and len(nb.cells) >= 6
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# ")  # a title
    assert jupytext.writes(nb, fmt="py:percent") == path.read_text(encoding="utf-8")
