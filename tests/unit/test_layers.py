"""The layer contract of the skyscout package, read from the source with ast (nothing is imported).

planner/ and gnc/ are pure and import nothing of the harness or of each other. The harness's
sub-packages import only downward (LAYERS, lowest first; packages on one row are peers that do not
import each other). Every import counts, function-local ones included, and the module graph has no
cycle. A function-local import is allowed only for a third-party module whose import time was
measured (HEAVY), and then it carries a comment saying so; the command line's dispatcher imports
one command module per call (each command's own stack: JSBSim, numba, Rerun).
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# lowest first; a package may import its own modules, the packages of lower rows, and gnc/planner
LAYERS = [
    ("skyscout.planner",), ("skyscout.gnc",),
    ("skyscout.sim.core",),
    ("skyscout.sim.plants.jsbsim", "skyscout.sim.plants.linear", "skyscout.sim.environment"),
    ("skyscout.sim.loop",),
    ("skyscout.sim.viz",),
    ("skyscout.sim.config",),
    ("skyscout.sim.flight",),
    ("skyscout.sim.campaign", "skyscout.sim.model_id", "skyscout.sim.testing"),
    ("skyscout.sim.cli",),
    ("skyscout",),
]
PURE = ("skyscout.planner", "skyscout.gnc")
# third-party imports the pure packages must never make: simulators, files formats, plots, processes
NOT_PURE = {"jsbsim", "rerun", "matplotlib", "yaml", "pydantic", "dask", "distributed", "subprocess",
            "multiprocessing", "pyarrow", "skyscout.sim"}
# measured import times on this project's machines (s): numba 0.32, rerun 0.49, jsbsim 0.09 (plus
# the model load), scipy.optimize 0.44, scipy.stats 0.81, matplotlib.pyplot 0.55, dask.distributed
# 0.54, pyarrow 0.14, pandas 0.65
HEAVY = {"numba", "rerun", "rerun_bindings", "jsbsim", "scipy", "matplotlib", "dask", "distributed", "pyarrow",
         "pandas"}
DISPATCH = ("skyscout.sim.cli.main", "skyscout.sim.cli.")  # the dispatcher and the modules it picks


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name, from pyproject's package-dir mapping."""
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mods = {}
    for pkg, folder in conf["package-dir"].items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            name = ".".join([pkg, *parts])
            if not any(name.startswith(other + ".") and len(other) > len(pkg)
                       for other in conf["package-dir"] if other != pkg):
                mods[name] = path
    return mods


MODULES = _modules()


def _layer(name: str) -> tuple[int, str] | None:
    """(row, package) of the longest LAYERS entry that owns name."""
    best = None
    for row, pkgs in enumerate(LAYERS):
        for pkg in pkgs:
            if (name == pkg or name.startswith(pkg + ".")) and (best is None or len(pkg) > len(best[1])):
                best = (row, pkg)
    return best


class _Imports(ast.NodeVisitor):
    """(line, imported module, function-local) of every import of one module."""

    def __init__(self, module: str, is_package: bool):
        self.module, self.is_package = module, is_package
        self.found: list[tuple[int, str, bool]] = []
        self._depth = 0

    def _scope(self, node):
        self._depth += 1
        self.generic_visit(node)
        self._depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _scope

    def visit_Import(self, node: ast.Import) -> None:
        for a in node.names:
            self.found.append((node.lineno, a.name, self._depth > 0))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.module.split(".")
            base = base[: len(base) - node.level + (1 if self.is_package else 0)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module
        for a in node.names:
            sub = f"{target}.{a.name}"
            self.found.append((node.lineno, sub if sub in MODULES else target, self._depth > 0))


def _imports(name: str) -> list[tuple[int, str, bool]]:
    path = MODULES[name]
    v = _Imports(name, path.name == "__init__.py")
    v.visit(ast.parse(path.read_text(), str(path)))
    return v.found


IMPORTS = {name: _imports(name) for name in MODULES}


def _internal(target: str) -> str | None:
    """The skyscout module an import names (a module, or the package of an imported name)."""
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def test_the_mapping_covers_every_package_folder():
    """Regression: a sub-package missing from pyproject's packages list is left out of the wheel."""
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = {n for n, p in MODULES.items() if p.name == "__init__.py"}
    assert packages == set(conf["packages"])


def test_every_module_has_a_layer():
    assert [n for n in MODULES if _layer(n) is None] == []


def test_imports_go_only_downward():
    bad = []
    for name, found in IMPORTS.items():
        row, pkg = _layer(name)
        for line, target, _ in found:
            dep = _internal(target)
            if dep is None or dep == name:
                continue
            drow, dpkg = _layer(dep)
            if dpkg == pkg or drow < row or (pkg == "skyscout" and dep.startswith("skyscout.")):
                continue
            bad.append(f"{MODULES[name].relative_to(ROOT)}:{line}: {name} imports {dep} (layer {dpkg})")
    assert bad == [], "\n".join(bad)


def test_pure_packages_touch_no_harness():
    bad = []
    for name, found in IMPORTS.items():
        if not name.startswith(PURE):
            continue
        own = next(p for p in PURE if name.startswith(p))
        for line, target, _ in found:
            top = target.split(".")[0]
            if top in NOT_PURE or target.startswith("skyscout.sim") or (
                    target.startswith(PURE) and not target.startswith(own)):
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{line}: {name} imports {target}")
    assert bad == [], "\n".join(bad)


def test_no_import_cycles():
    graph = {n: sorted({d for _, t, _ in found if (d := _internal(t)) and d != n}) for n, found in IMPORTS.items()}
    # a package's __init__ importing its own modules is not a cycle of code
    state: dict[str, int] = {}
    cycles = []

    def visit(n: str, stack: list[str]) -> None:
        state[n] = 1
        stack.append(n)
        for d in graph.get(n, ()):
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n, [])
    assert cycles == [], "\n".join(cycles)


def _line(name: str, lineno: int) -> str:
    return MODULES[name].read_text().splitlines()[lineno - 1]


def test_function_local_imports_are_measured_heavy_ones():
    bad = []
    for name, found in IMPORTS.items():
        for line, target, local in found:
            if not local:
                continue
            if name == DISPATCH[0] and target.startswith(DISPATCH[1]):
                continue
            text = _line(name, line)
            if target.split(".")[0] not in HEAVY or "#" not in text:
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{line}: {text.strip()}")
    assert bad == [], "\n".join(bad)


@pytest.mark.parametrize("name", sorted(n for n, p in MODULES.items() if p.name == "__init__.py"))
def test_every_package_says_what_it_owns(name):
    """Each sub-package opens with a docstring: what it owns."""
    assert ast.get_docstring(ast.parse(MODULES[name].read_text()))
