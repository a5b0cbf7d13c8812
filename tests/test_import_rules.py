"""The import rules of anchoring/architecture.py: pure modules reach none of zenoh, mcap,
pybullet, the Zenoh bus or lab code; every import points down the layers.

Purity is followed transitively through the project's own modules, so a pure module cannot
get Zenoh in through a helper either. Parsed with ast: nothing is imported to check it.
The checker takes its source root and package names as arguments, so its self-tests run
it on a temporary package holding a real violation.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

from anchoring.architecture import FORBIDDEN_IN_PURE, LAYERS, PURE_MODULES

REPO = Path(__file__).resolve().parents[1]
PROJECT_PACKAGES = ("anchoring", "protocol", "agents", "world_sim", "recordings", "conformance", "lab")


def _is_under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


@dataclass(frozen=True)
class Tree:
    """A source tree: ``root`` holds the top-level ``packages``."""

    root: Path
    packages: tuple[str, ...]

    def module_name(self, path: Path) -> str:
        parts = list(path.relative_to(self.root).with_suffix("").parts)
        return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)

    def module_file(self, dotted: str) -> Path | None:
        """The file of module ``dotted`` (a package's ``__init__.py``), if it is in this tree."""
        if dotted.split(".")[0] not in self.packages:
            return None
        base = self.root.joinpath(*dotted.split("."))
        if base.with_suffix(".py").is_file():
            return base.with_suffix(".py")
        if (base / "__init__.py").is_file():
            return base / "__init__.py"
        return None

    def files(self) -> list[Path]:
        return sorted(p for package in self.packages for p in (self.root / package).rglob("*.py"))

    def direct_imports(self, path: Path) -> frozenset[str]:
        """Every name ``path`` imports, anywhere in the file (function-level imports too);
        ``from a import b`` gives both ``a`` and ``a.b`` (b may be a module)."""
        return _imports_in(path.read_text(encoding="utf-8"), self.module_name(path), path.name == "__init__.py")

    def reachable(self, start: Path) -> dict[str, list[str]]:
        """Every import name reachable from ``start`` through this tree's modules, with the
        chain that reaches it (importing ``a.b.c`` runs ``a`` and ``a.b`` first)."""
        chains: dict[str, list[str]] = {}
        todo = [(start, [self.module_name(start)])]
        visited: set[Path] = set()
        while todo:
            path, chain = todo.pop()
            if path in visited:
                continue
            visited.add(path)
            for name in self.direct_imports(path):
                chains.setdefault(name, chain + [name])
                parts = name.split(".")
                for depth in range(1, len(parts) + 1):
                    target = self.module_file(".".join(parts[:depth]))
                    if target is not None and target not in visited:
                        todo.append((target, chain + [".".join(parts[:depth])]))
        return chains


@cache
def _imports_in(source: str, module: str, is_package: bool) -> frozenset[str]:
    tree = ast.parse(source, filename=module)
    package = module if is_package else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.add(name)
            found.update(f"{name}.{alias.name}" for alias in node.names)
    return frozenset(found)


def forbidden_chains(tree: Tree, module: str, forbidden: tuple[str, ...]) -> list[str]:
    """The import chains by which ``module`` reaches a forbidden name (empty: it is pure)."""
    path = tree.module_file(module)
    assert path is not None, f"no module {module} under {tree.root}"
    chains = tree.reachable(path)
    bad = {name for name in chains if any(_is_under(name, f) for f in forbidden)}
    return sorted(" -> ".join(chains[name]) for name in bad if name.rpartition(".")[0] not in bad)


def layer_of(name: str, layers: tuple[tuple[str, ...], ...]) -> tuple[int, str] | None:
    """(layer index, member) of the most specific layer member ``name`` belongs to."""
    best = None
    for index, members in enumerate(layers):
        for member in members:
            if _is_under(name, member) and (best is None or len(member) > len(best[1])):
                best = (index, member)
    return best


def layer_violations(tree: Tree, layers: tuple[tuple[str, ...], ...]) -> list[str]:
    """Imports that point up the layers or sideways to a sibling package, as lines."""
    found = []
    for path in tree.files():
        module = tree.module_name(path)
        source = layer_of(module, layers)
        if source is None:
            continue
        for name in sorted(tree.direct_imports(path)):
            if tree.module_file(name) is None:
                continue  # not ours (or ``from package import function``: its package is checked)
            target = layer_of(name, layers)
            if target is None or target[1] == source[1]:
                continue
            if target[0] >= source[0]:
                how = "sideways" if target[0] == source[0] else "up"
                found.append(f"{module} imports {name} ({how}: {source[1]} -> {target[1]})")
    return found


PROJECT = Tree(REPO, PROJECT_PACKAGES)


def test_every_declared_pure_module_exists():
    """Names, not folders: a listed package stands for its ``__init__.py`` only (checked with
    what it imports), never for modules added to it later."""
    missing = [module for module in PURE_MODULES if PROJECT.module_file(module) is None]
    assert not missing, f"declared pure but not found: {missing}"


def test_every_project_module_is_in_a_layer():
    unplaced = [PROJECT.module_name(p) for p in PROJECT.files() if layer_of(PROJECT.module_name(p), LAYERS) is None]
    allowed = {"agents"}  # the namespace package of the agents' sub-packages
    assert set(unplaced) <= allowed, sorted(set(unplaced) - allowed)


@pytest.mark.parametrize("module", PURE_MODULES)
def test_pure_module_reaches_no_forbidden_import(module):
    bad = forbidden_chains(PROJECT, module, FORBIDDEN_IN_PURE)
    assert not bad, "\n".join(bad)


def test_imports_point_down_the_layers():
    bad = layer_violations(PROJECT, LAYERS)
    assert not bad, "\n".join(bad)


# -- the checker can fail ----------------------------------------------------------------------------
def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_the_checker_catches_a_violation_through_a_helper(tmp_path):
    """A pure module that imports only a project helper, which imports zenoh inside a function,
    is caught, with the chain that reaches it; the same module without the helper's import is
    not (so the first verdict is for the reason it names)."""
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/pure.py": "from pkg.helpers import tools\n\nVALUE = tools.answer()\n",
            "pkg/helpers/__init__.py": "",
            "pkg/helpers/tools.py": "def answer():\n    import zenoh\n\n    return zenoh\n",
        },
    )
    tree = Tree(tmp_path, ("pkg",))
    assert forbidden_chains(tree, "pkg.pure", ("zenoh",)) == ["pkg.pure -> pkg.helpers.tools -> zenoh"]
    (tmp_path / "pkg/helpers/tools.py").write_text("def answer():\n    return 42\n", encoding="utf-8")
    assert forbidden_chains(Tree(tmp_path, ("pkg",)), "pkg.pure", ("zenoh",)) == []


def test_the_checker_catches_a_violation_in_a_package_init(tmp_path):
    """Importing ``pkg.a.b`` runs ``pkg/a/__init__.py`` too: a forbidden import there counts."""
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/pure.py": "import pkg.a.b\n",
            "pkg/a/__init__.py": "from mcap.writer import Writer\n",
            "pkg/a/b.py": "X = 1\n",
        },
    )
    assert forbidden_chains(Tree(tmp_path, ("pkg",)), "pkg.pure", ("mcap",)) == ["pkg.pure -> pkg.a -> mcap.writer"]


def test_the_layer_check_catches_upward_and_sideways_imports(tmp_path):
    _write(
        tmp_path,
        {
            "low/__init__.py": "",
            "low/base.py": "def f():\n    from high.app import main\n\n    return main\n",
            "mid_a/__init__.py": "",
            "mid_a/x.py": "from low.base import f\nfrom mid_b import y\n",
            "mid_b/__init__.py": "",
            "mid_b/y.py": "from low import base\n",
            "high/__init__.py": "",
            "high/app.py": "from mid_a import x\n\n\ndef main():\n    return x\n",
        },
    )
    tree = Tree(tmp_path, ("low", "mid_a", "mid_b", "high"))
    layers = (("low",), ("mid_a", "mid_b"), ("high",))
    assert layer_violations(tree, layers) == [
        "low.base imports high.app (up: low -> high)",
        "mid_a.x imports mid_b (sideways: mid_a -> mid_b)",
        "mid_a.x imports mid_b.y (sideways: mid_a -> mid_b)",
    ]


def test_the_agents_and_the_world_are_siblings():
    """An agent knows its body and the room from the world's messages (P-6.7, P-6.8), not from
    world_sim's code: the layer table keeps them apart, so the layer check above enforces it."""
    world, gesturer, observer = (layer_of(name, LAYERS) for name in ("world_sim", "agents.gesturer", "agents.observer"))
    assert world is not None and gesturer is not None and observer is not None
    assert world[0] == gesturer[0] == observer[0]
