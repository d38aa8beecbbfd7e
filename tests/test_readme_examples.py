"""The README's runnable Python examples: each is a file in ``docs_examples/``, included verbatim
in the README after a marker line ``<!-- example: docs_examples/NAME.py -->``, and executed here
as a script (in a temporary directory: the examples write their CSV/JSON/PNG outputs there).
Each example asserts its own results, so a run that exits 0 checks what the README claims."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "docs_examples").glob("*.py"))


def test_there_are_examples() -> None:
    assert {p.name for p in EXAMPLES} >= {"errors.py", "calibration.py", "sweeps.py", "export.py"}


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path: Path, tmp_path: Path) -> None:
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl"), OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, f"{path.name}:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_readme_shows_the_example_verbatim(path: Path) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    marker = f"<!-- example: docs_examples/{path.name} -->"
    assert marker in readme, f"README.md lacks the marker {marker} before the example's code block"
    m = re.search(re.escape(marker) + r"\s*```python\n(.*?)```", readme, re.S)
    assert m, f"no ```python block after {marker}"
    assert m.group(1).strip() == path.read_text(encoding="utf-8").strip(), (
        f"the README block after {marker} differs from docs_examples/{path.name}")
