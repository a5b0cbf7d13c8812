"""Lint, format and types run in make test, so CI enforces them (ruff and pyright, configured in
pyproject.toml)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
RUFF = [sys.executable, "-m", "ruff"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*RUFF, *args], cwd=REPO, capture_output=True, text=True, timeout=300, check=False)


def test_ruff_lint_is_clean():
    result = _run("check", "--output-format", "concise", ".")
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_is_applied():
    result = _run("format", "--check", ".")
    assert result.returncode == 0, "run `ruff format .`:\n" + result.stdout + result.stderr


@pytest.mark.slow
def test_pyright_finds_no_type_errors():
    """One pyright run over the paths [tool.pyright] lists: strict on protocol/, the pure
    policies and the pure cores, basic on the rest of agents/, world_sim/, conformance/,
    anchoring/, recordings/, lab/ and tools/ (about 50 s of CPU; minutes of wall time when the
    two cores are shared by many jobs)."""
    # the wrapper would ask PyPI for a newer pyright and warn; tests stay on loopback
    env = {**os.environ, "PYRIGHT_PYTHON_IGNORE_WARNINGS": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "pyright"], cwd=REPO, capture_output=True, text=True, timeout=900, check=False, env=env
    )
    assert result.returncode == 0, "pyright found type errors:\n" + result.stdout + result.stderr


def test_the_license_file_is_the_one_pyproject_declares():
    """pyproject says Apache-2.0 and ships LICENSE: the file must hold that licence's full text."""
    import tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["license"] == "Apache-2.0"
    assert project["license-files"] == ["LICENSE"]
    text = (REPO / "LICENSE").read_text(encoding="utf-8")
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "END OF TERMS AND CONDITIONS" in text  # the full terms, not a notice pointing elsewhere
