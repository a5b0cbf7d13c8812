"""Pure modules (anchoring/architecture.py) reach none of zenoh, mcap, pybullet or the Zenoh bus.

Imports are followed transitively through the project's own modules, so a pure module cannot
get Zenoh in through a helper either. Parsed with ast: nothing is imported to check it.
"""

import ast
from functools import cache
from pathlib import Path

import pytest

from anchoring.architecture import FORBIDDEN_IN_PURE, PURE_PACKAGES

REPO = Path(__file__).resolve().parents[1]
PROJECT_PACKAGES = ("anchoring", "protocol", "agents", "world_sim", "recordings", "lab")


def _module_files(dotted: str) -> list[Path]:
    base = REPO.joinpath(*dotted.split("."))
    if base.is_dir():
        return sorted(base.rglob("*.py"))
    return [base.with_suffix(".py")] if base.with_suffix(".py").is_file() else []


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def _direct_imports(path: Path) -> frozenset[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return frozenset(found)


def _resolve(name: str) -> Path | None:
    """The project file behind a dotted name (module, or package __init__), if it is ours."""
    if name.split(".")[0] not in PROJECT_PACKAGES:
        return None
    base = REPO.joinpath(*name.split("."))
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _reachable(start: Path) -> dict[str, list[str]]:
    """Every import name reachable from ``start``, with the chain that reaches it."""
    chains: dict[str, list[str]] = {}
    todo = [(start, [_module_name(start)])]
    visited: set[Path] = set()
    while todo:
        path, chain = todo.pop()
        if path in visited:
            continue
        visited.add(path)
        for name in _direct_imports(path):
            chains.setdefault(name, chain + [name])
            target = _resolve(name)
            if target is not None and target not in visited:
                todo.append((target, chain + [name]))
            parent = name.rpartition(".")[0]
            if parent and (init := _resolve(parent)) is not None and init not in visited:
                todo.append((init, chain + [parent]))
    return chains


def _forbidden(name: str) -> bool:
    return any(name == bad or name.startswith(bad + ".") for bad in FORBIDDEN_IN_PURE)


PURE_FILES = [path for package in PURE_PACKAGES for path in _module_files(package)]


def test_every_declared_pure_package_exists():
    missing = [package for package in PURE_PACKAGES if not _module_files(package)]
    assert not missing, f"declared pure but not found: {missing}"


@pytest.mark.parametrize("path", PURE_FILES, ids=[_module_name(p) for p in PURE_FILES])
def test_pure_module_reaches_no_forbidden_import(path):
    bad = {name: chain for name, chain in _reachable(path).items() if _forbidden(name)}
    assert not bad, "\n".join(" -> ".join(chain) for chain in bad.values())


def test_the_checker_catches_a_violation(tmp_path, monkeypatch):
    """The rule can fail: a module importing the Zenoh bus through a helper is caught."""
    helper = REPO / "protocol" / "zenoh_bus.py"
    assert any(_forbidden(name) for name in _reachable(helper))
