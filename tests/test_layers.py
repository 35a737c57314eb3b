"""The layers of orchestrator/ and fmus/ (docs/architecture.md): every module imports only
its own layer's modules or lower layers, and no chain of imports leads back to where it
started.

The imports are read from the source (``ast``: every ``import`` and ``from ... import``,
at module level or inside a function), not by importing anything, so a lazy import inside
a function counts like any other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: (module prefix, rank): a module may import gyrobot modules of its own rank or below,
#: and of its own prefix; two different prefixes of one rank are siblings and may not
#: import each other. The longest matching prefix gives a module's layer.
LAYERS = (
    ("fmus", 0),
    ("orchestrator.errors", 0),
    ("orchestrator.interrupt", 0),
    ("orchestrator.host_env", 0),
    ("orchestrator.ssp.names", 0),
    ("orchestrator.ssp.read", 1),
    ("orchestrator.ssp.strict", 0.5),  # between ssp.names and ssp.read
    ("orchestrator.ssp.transform", 0.25),  # SSP transformations (on ssp.names)
    ("orchestrator.ssp.flatten", 0.75),  # nested systems flattened (on ssp.transform)
    ("orchestrator.system", 2),
    ("orchestrator.cosim", 3),
    ("orchestrator.results", 3),
    ("orchestrator.ssp.write", 4),
    ("orchestrator.sweep", 5),
    ("orchestrator.load", 6),
    ("orchestrator.cli", 7),
    ("orchestrator", 7),  # the package's public API (orchestrator/__init__.py)
)
PACKAGES = ("orchestrator", "fmus")


def _modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the two packages (packages by __init__)."""
    found = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _target(name: str) -> str | None:
    """The module of ours that ``name`` (a module or ``module.attribute``) refers to."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, path: Path) -> list[tuple[str, int]]:
    """(imported module of ours, line) for every import statement in ``path``."""
    is_pkg = path.name == "__init__.py"
    package = module if is_pkg else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names] if base else []
        for n in names:
            t = _target(n)
            if t is not None and t != module:
                out.append((t, node.lineno))
    return out


GRAPH = {m: imports_of(m, p) for m, p in MODULES.items()}


def layer(module: str) -> tuple[str, int]:
    best = max((p for p, _ in LAYERS if module == p or module.startswith(p + ".")), key=len)
    return best, dict(LAYERS)[best]


def test_every_module_has_a_layer():
    for m in MODULES:
        assert layer(m)[1] >= 0


def test_no_upward_or_sideways_import():
    bad = []
    for m, targets in GRAPH.items():
        (pm, rm) = layer(m)
        for t, line in sorted(set(targets)):
            (pt, rt) = layer(t)
            if pt == pm or rt < rm:
                continue
            bad.append(f"{MODULES[m].relative_to(ROOT)}:{line}: {m} ({pm}, layer {rm}) "
                       f"imports {t} ({pt}, layer {rt})")
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_fmus_never_import_orchestrator():
    bad = [f"{m} imports {t}" for m, ts in GRAPH.items() if m.startswith("fmus")
           for t, _ in ts if t.startswith("orchestrator")]
    assert not bad, bad


def _cycles(graph: dict[str, list[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    graph = {m: sorted({t for t, _ in ts}) for m, ts in GRAPH.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": ["b"], "b": ["c"], "c": ["a"], "d": ["a"]}) == [["a", "b", "c"]]


def test_the_layer_check_sees_an_upward_import(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from orchestrator.sweep.runner import run_experiment\n")
    assert imports_of("orchestrator.system.resolve", src)[0][0].startswith("orchestrator.sweep")


@pytest.mark.parametrize("pkg", sorted(m for m, p in MODULES.items()
                                       if p.name == "__init__.py" and m != "orchestrator"))
def test_subpackage_inits_import_nothing_of_ours(pkg):
    """Importing one module of a layer must not run another's: the packages' __init__
    files hold a docstring (orchestrator/__init__.py resolves its public names lazily)."""
    assert [t for t, _ in GRAPH[pkg] if not t.startswith(pkg + ".")] == []
