"""Running a script (a derivation notebook, a README example) inside the test process.

A fresh interpreter per script spent ~0.5-1.5 s importing numpy, scipy, sympy, matplotlib and
the package before the script's first line (issue 23); here the script runs as ``__main__`` by
``runpy`` in the test's own interpreter instead.  What a script may change globally -- the
working directory and ``sys.argv`` (through the test's ``monkeypatch``), warnings filters,
numpy's error state, matplotlib's rc parameters and open figures -- is restored afterwards.
A script that fails raises here, as it would have exited non-zero; one test per kind still
runs a script in a fresh interpreter (nothing the session imported or cached is needed).
"""

from __future__ import annotations

import runpy
import sys
import warnings
from pathlib import Path

import pytest


def run_as_main(path: Path, cwd: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Execute ``path`` as ``__main__`` with ``cwd`` as the working directory (matplotlib on Agg)."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(cwd)
    monkeypatch.setattr(sys, "argv", [str(path)])
    try:
        with warnings.catch_warnings(), np.errstate(), matplotlib.rc_context():
            runpy.run_path(str(path), run_name="__main__")
    finally:
        plt.close("all")
