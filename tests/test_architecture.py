"""The import layering of ``gbmpc``, read from the source with :mod:`ast`.

Every import of every module under ``src/gbmpc`` is parsed, at module level and inside
functions (a lazy import is still a dependency).  The tests assert:

* every module has a layer (a new module must be placed in :data:`LAYERS`);
* no module imports a module of a higher layer, except the pending violations listed by name
  in :data:`PENDING` (to be removed; a listed entry that no longer occurs fails too, so the
  list can only shrink);
* a module below ``gbmpc.viz`` imports ``gbmpc.viz`` only lazily, inside one of the thin
  plotting delegates listed in :data:`VIZ_DELEGATES` (a result's ``.plot()`` draws itself by
  calling ``viz``); nothing else may import it;
* the import graph has no cycle (lazy imports included);
* only ``gbmpc.viz`` imports matplotlib;
* no module uses another module's private names (``from m import _x``, or ``obj._x`` on a
  name ``_x`` the module does not define itself).

The package root ``gbmpc/__init__.py`` is the public facade: it re-exports names of every
layer (the heavy ones lazily) and is exempt; ``from gbmpc import __version__`` is allowed
anywhere.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "gbmpc"

#: The layers, lowest first, derived from the real dependencies.  A module may import its own
#: layer and any lower one.  A layer entry is a module-name prefix (``gbmpc.graph`` covers
#: ``gbmpc.graph.io``).  The same-layer pairs (cost/constraints) do not import each other today;
#: they are peers so either may use the other (the cycle test still forbids both directions).
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("generated", ("gbmpc._kernels_generated",)),  # sympy output of tools/generate_kernels.py
    # the one validator and the atomic writes: numpy and the standard library only
    ("base", ("gbmpc.validation", "gbmpc.fileio")),
    ("model", ("gbmpc.model", "gbmpc.kernels")),  # gbmpc.kernels: re-export of model.kernels
    ("transition", ("gbmpc.transition",)),
    ("cost", ("gbmpc.cost", "gbmpc.constraints")),
    ("gait", ("gbmpc.gait",)),
    ("graph", ("gbmpc.graph", "gbmpc.config")),  # config: the TOML schemas (gait, graph)
    ("realtime", ("gbmpc.realtime",)),
    ("controller", ("gbmpc.controller", "gbmpc.policy", "gbmpc.replan")),
    ("plants", ("gbmpc.simulate", "gbmpc.plants", "gbmpc.validate")),
    ("baselines", ("gbmpc.baselines",)),
    ("analysis", ("gbmpc.analysis", "gbmpc.scenario", "gbmpc.speed_ramp")),
    ("viz", ("gbmpc.viz",)),
    ("cli", ("gbmpc.cli", "gbmpc.__main__")),
)

#: Known upward imports still in the code, as (importer, imported) module pairs.  None are
#: left (the survival sweeps moved to gbmpc.analysis, the breakpoint pushes to
#: gbmpc.simulate.breakpoints).  Do not add to this list.
PENDING: frozenset[tuple[str, str]] = frozenset()

#: The only functions below ``viz`` allowed to import ``gbmpc.viz`` (lazily): thin delegates
#: that draw a result, as (module, qualified function name).
VIZ_DELEGATES: frozenset[tuple[str, str]] = frozenset(
    {
        ("gbmpc.gait.result", "Gait.plot"),
        ("gbmpc.graph.io", "Graph.plot"),
        ("gbmpc.simulate.result", "Trajectory.plot"),
        ("gbmpc.simulate.result", "Trajectory.animate"),
        ("gbmpc.scenario", "ScenarioResult.figures"),
    }
)

#: Private modules owned by one public module (importer, private module).
PRIVATE_MODULES: frozenset[tuple[str, str]] = frozenset(
    {("gbmpc.model.kernels", "gbmpc._kernels_generated")}
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str) -> bool:
    rel = Path(*name.split("."))
    return (SRC / rel).with_suffix(".py").is_file() or (SRC / rel / "__init__.py").is_file()


class _Imports(ast.NodeVisitor):
    """All imports of one module: (target, imported name or None, enclosing qualname, line)."""

    def __init__(self, module: str, is_package: bool) -> None:
        self.module = module
        self.package = module if is_package else module.rpartition(".")[0]
        self.stack: list[str] = []
        self.found: list[tuple[str, str | None, str, int]] = []

    def _scope(self, node) -> None:
        self.stack.append(node.name)
        self.generic_visit(node)
        self.stack.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = _scope

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self.found.append((alias.name, None, ".".join(self.stack), node.lineno))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.package.split(".")
            base = base[: len(base) - (node.level - 1)]
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        for alias in node.names:
            self.found.append((mod, alias.name, ".".join(self.stack), node.lineno))


def _scan():
    """{module: [(target module, imported name, scope, line)]} and {module: ast tree}."""
    imports, trees = {}, {}
    for path in sorted(PKG.rglob("*.py")):
        name = _module_name(path)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        v = _Imports(name, path.name == "__init__.py")
        v.visit(tree)
        out = []
        for mod, alias, scope, line in v.found:
            # ``from pkg import sub`` imports the submodule pkg.sub
            target = mod
            if alias is not None and _is_module(f"{mod}.{alias}"):
                target = f"{mod}.{alias}"
            out.append((target, alias, scope, line))
        imports[name], trees[name] = out, tree
    return imports, trees


IMPORTS, TREES = _scan()
LIBRARY = sorted(m for m in IMPORTS if m != "gbmpc")


def _layer(module: str) -> int | None:
    best, index = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, index = len(p), i
    return index


def _internal_edges():
    """(importer, imported, scope, line) for imports of gbmpc modules (root excluded)."""
    for mod in LIBRARY:
        for target, _alias, scope, line in IMPORTS[mod]:
            if target.startswith("gbmpc.") and target != mod:
                yield mod, target, scope, line


def test_scan_sees_the_package():
    # the scanner must find the modules and their imports, or every test below is vacuous
    assert {"gbmpc.model", "gbmpc.transition", "gbmpc.controller", "gbmpc.viz"} <= set(LIBRARY)
    edges = {(a, b) for a, b, _, _ in _internal_edges()}
    assert ("gbmpc.cli", "gbmpc.viz") in edges
    assert any(a.startswith("gbmpc.cost") and b.startswith("gbmpc.transition") for a, b in edges)


@pytest.mark.parametrize("module", LIBRARY)
def test_every_module_has_a_layer(module):
    assert _layer(module) is not None, f"{module} has no layer: add it to LAYERS"


def _pending(mod: str, target: str) -> bool:
    return any(a == mod and (target == b or target.startswith(b + ".")) for a, b in PENDING)


def test_no_upward_import():
    bad = []
    for mod, target, scope, line in _internal_edges():
        lo, hi = _layer(mod), _layer(target)
        if lo is None or hi is None or hi <= lo:
            continue
        if LAYERS[hi][0] == "viz" and (mod, scope) in VIZ_DELEGATES:
            continue
        if _pending(mod, target):
            continue
        bad.append(
            f"{mod}:{line} ({scope or 'module level'}) imports {target} "
            f"(layer {LAYERS[lo][0]} < {LAYERS[hi][0]})"
        )
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_pending_violations_still_exist():
    # the allow-list can only shrink: an entry whose violation is gone must be deleted
    edges = {(a, b) for a, b, _, _ in _internal_edges()}
    for mod, target in PENDING:
        assert any(a == mod and (b == target or b.startswith(target + ".")) for a, b in edges), (
            f"{mod} no longer imports {target}: delete the entry from PENDING"
        )


def test_viz_imported_only_by_delegates_and_higher_layers():
    bad = []
    viz = _layer("gbmpc.viz")
    for mod, target, scope, line in _internal_edges():
        if _layer(target) == viz and _layer(mod) < viz:
            if (mod, scope) not in VIZ_DELEGATES:
                bad.append(f"{mod}:{line} ({scope or 'module level'}) imports {target}")
    assert not bad, "viz imported outside the plotting delegates:\n" + "\n".join(bad)


def test_no_import_cycle():
    graph: dict[str, set[str]] = {m: set() for m in LIBRARY}
    for mod, target, _, _ in _internal_edges():
        if target in graph:
            graph[mod].add(target)
    # Tarjan's strongly connected components
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            comps.append(comp)

    for v in graph:
        if v not in index:
            strong(v)
    cycles = [sorted(c) for c in comps if len(c) > 1]
    cycles += [[v] for v in graph if v in graph[v]]
    assert not cycles, f"import cycles: {cycles}"


def test_only_viz_imports_matplotlib():
    bad = [
        f"{mod}:{line}"
        for mod in IMPORTS
        for target, _, _, line in IMPORTS[mod]
        if (target == "matplotlib" or target.startswith("matplotlib."))
        and not (mod == "gbmpc.viz" or mod.startswith("gbmpc.viz."))
    ]
    assert not bad, f"matplotlib imported outside gbmpc.viz: {bad}"
    assert any(t.startswith("matplotlib") for t, _, _, _ in IMPORTS["gbmpc.viz"])


def _unit(module: str) -> str:
    """A module's privacy unit: its top-level module or subpackage (gbmpc.graph, gbmpc.cost)."""
    return ".".join(module.split(".")[:2])


def _defined_private_names(tree: ast.AST) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.alias):
            names.add(node.asname or node.name)
    return {n for n in names if n.startswith("_") and not n.startswith("__")}


def test_no_private_name_crosses_a_module():
    bad = []
    for mod in LIBRARY:
        for target, alias, _scope, line in IMPORTS[mod]:
            if not target.startswith("gbmpc") or _unit(target) == _unit(mod):
                continue
            if any(p.startswith("_") for p in target.split(".")[1:]):
                if (mod, target) not in PRIVATE_MODULES:
                    bad.append(f"{mod}:{line} imports private module {target}")
            elif alias and alias.startswith("_") and not alias.startswith("__"):
                bad.append(f"{mod}:{line} imports {target}.{alias}")
        own = _defined_private_names(TREES[mod])
        for node in ast.walk(TREES[mod]):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")):
                continue
            if node.attr.startswith("__") or node.attr in own:
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            bad.append(f"{mod}:{node.lineno} uses {ast.unparse(node)}")
    assert not bad, "private names used across modules:\n" + "\n".join(bad)
