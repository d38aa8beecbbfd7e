"""The README's runnable Python examples: each is a file in ``docs_examples/``, included verbatim
in the README after a marker line ``<!-- example: docs_examples/NAME.py -->``, and executed here
as a script (in a temporary directory: the examples write their CSV/JSON/PNG outputs there;
in this interpreter, all but one, see ``test_example_runs``).
Each example asserts its own results, so a run that exits 0 checks what the README claims."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from scripts import run_as_main

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "docs_examples").glob("*.py"))


def test_there_are_examples() -> None:
    assert {p.name for p in EXAMPLES} >= {"errors.py", "calibration.py", "sweeps.py", "export.py"}


#: run in a fresh interpreter: its process pool needs the ``__main__`` guard it shows, and one
#: example in its own interpreter proves that nothing the test session imported is needed
FRESH_INTERPRETER = {"sweeps.py"}


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                      capsys: pytest.CaptureFixture[str]) -> None:
    """Each example as ``__main__`` in its own temporary directory; all but FRESH_INTERPRETER in
    this interpreter (tests/scripts.py: ~0.5 s of imports saved apiece), an exception or a
    failed assertion of the example failing the test as a non-zero exit did."""
    if path.name == "dask_sweep.py":  # needs the dask extra and a cluster: run by tests/test_sweep.py
        pytest.skip("executed by tests/test_sweep.py::test_dask_local_cluster_runs_the_readme_example")
    if path.name not in FRESH_INTERPRETER:
        run_as_main(path, tmp_path, monkeypatch)
        assert "Traceback" not in capsys.readouterr().err
        return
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


# -- every file the README and the code refer to exists ------------------------------------
_TEXT_DIRS = ("ngf_spectral", "derivations", "tests", "benchmarks", "docs", "docs_examples")


def _text_files() -> list[Path]:
    files = [ROOT / "README.md"]
    for d in _TEXT_DIRS:
        files += [p for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".md") and p.is_file()]
    return files


def test_design_notes_are_in_the_repository() -> None:
    """The design notes live in docs/design.md; no file points to a DESIGN.md outside the repo,
    and every "docs/design.md, section N" names a section that exists."""
    design = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    sections = set(re.findall(r"^## (\d+)\. ", design, re.M))
    assert sections >= {"1", "2", "3", "4"}
    for path in _text_files():
        text = path.read_text(encoding="utf-8")
        if path.name == Path(__file__).name:
            continue
        assert "DESIGN.md" not in text, f"{path.relative_to(ROOT)} still refers to DESIGN.md"
        for n in re.findall(r"docs/design\.md,\s+section\s+(\d+)", text):
            assert n in sections, f"{path.relative_to(ROOT)} refers to docs/design.md section {n}, which is missing"


def test_files_named_in_the_readme_exist() -> None:
    """Every repository path the README names (images, notebooks, scripts, docs) exists."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    pattern = r"(?<![\w./-])((?:figures|derivations|docs|docs_examples|benchmarks|tests|\.ci)/[\w./-]*[\w])(?![*\w])"
    named = set(re.findall(pattern, readme))
    assert len(named) > 10, named
    missing = [p for p in sorted(named) if not (ROOT / p).exists()]
    assert not missing, f"the README names files that do not exist: {missing}"


# -- README command-line examples that show output print that output ----------------------------
def _plain_fenced_blocks(text: str) -> list[list[str]]:
    """The lines of every fenced block opened by a bare ``` (console blocks; ```python and
    other languages are skipped), fences paired in order."""
    blocks: list[list[str]] = []
    inside: list[str] | None = None
    plain = False
    for line in text.splitlines():
        if line.startswith("```"):
            if inside is None:
                inside, plain = [], line.strip() == "```"
            else:
                if plain:
                    blocks.append(inside)
                inside = None
        elif inside is not None:
            inside.append(line)
    return blocks


def _console_examples() -> list[tuple[str, list[str]]]:
    """(command, expected output lines) for every ``$ ngf-spectral ...`` line of the README that is
    followed by output; a line ``  ...`` ends the expected part (the rest is elided)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    examples = []
    for block in _plain_fenced_blocks(readme):
        current: tuple[str, list[str]] | None = None
        for line in block:
            if line.startswith("$ "):
                current = (line[2:].split("  #")[0].strip(), [])
                examples.append(current)
            elif current is not None:
                current[1].append(line)
    return [(cmd, out) for cmd, out in examples if out]


CONSOLE = _console_examples()


def test_readme_shows_command_output() -> None:
    assert len(CONSOLE) >= 2 and any("hstop" in cmd for cmd, _ in CONSOLE)


@pytest.mark.parametrize("command, expected", CONSOLE, ids=[c for c, _ in CONSOLE])
def test_readme_command_output(command: str, expected: list[str]) -> None:
    import contextlib
    import io
    import shlex

    from ngf_spectral.cli.main import main

    argv = shlex.split(command)
    assert argv[0] == "ngf-spectral"
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main(argv[1:]) == 0, err.getvalue()
    got = [ln.rstrip() for ln in out.getvalue().splitlines()]
    if expected and expected[-1].strip() == "...":
        want = [ln.rstrip() for ln in expected[:-1]]
        assert got[: len(want)] == want and len(got) > len(want), f"README output of {command!r} is stale"
    else:
        assert got == [ln.rstrip() for ln in expected], f"README output of {command!r} is stale"


def test_packaging_uses_an_spdx_license() -> None:
    """setuptools deprecates ``license = {text = ...}`` (a warning on every build, unsupported after
    2027-02-18); the SPDX form needs setuptools >= 77, which the build requirement pins."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert re.search(r'^license = "MIT"$', text, re.M) and 'license-files = ["LICENSE"]' in text
    assert (ROOT / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    m = re.search(r'^requires = \["setuptools>=([\d.]+),<(\d+)"\]', text, re.M)
    assert m and tuple(int(x) for x in m.group(1).split(".")) >= (77,)
    deps = re.search(r"^dependencies = \[(.*)\]$", text, re.M)
    assert deps and all(">=" in d for d in deps.group(1).split(",")), "every runtime dependency has a lower bound"
