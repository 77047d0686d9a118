"""The pipeline's layout, checked over the import graph (module- and function-level imports alike).

Stages: ``derive`` (SymPy) writes ``generated/``; the engine ``runtime`` reads it; ``analysis``, ``paper``,
``stress``, ``control``, ``sweep`` and ``bench`` are stages on top of the engine. The engine never imports
a stage above it; nothing that runs a scene imports ``derive`` or SymPy; no two modules import each other,
directly or in a longer circle.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {k: ROOT / v for k, v in
            tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"].items()}

ENGINE = "selfimpact.runtime"
ABOVE_ENGINE = ("selfimpact.analysis", "selfimpact.paper", "selfimpact.stress", "selfimpact.control",
                "selfimpact.sweep", "selfimpact.bench")
RUN_TIME = (ENGINE, *ABOVE_ENGINE[:-1])   # bench measures derive's own cost, in a subprocess


def _modules() -> dict[str, Path]:
    out = {}
    for pkg, folder in PACKAGES.items():
        if pkg == "selfimpact.generated":
            continue
        for path in folder.glob("*.py"):
            out[pkg if path.stem == "__init__" else f"{pkg}.{path.stem}"] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Every module ``name`` imports anywhere in its file, resolved to absolute names."""
    package = name if path.stem == "__init__" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parent = ".".join(parts[:len(parts) - node.level + 1])
                base = f"{parent}.{base}" if base else parent
            subs = {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES}
            found |= subs or {base}
    return found


# a module's own parent packages are initialised before it whatever it imports: not an edge
GRAPH = {name: {m for m in _imports(name, path) if m in MODULES and not name.startswith(m)}
         for name, path in MODULES.items()}
RAW = {name: _imports(name, path) for name, path in MODULES.items()}


def _in(module: str, prefixes) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def test_the_layout_is_read_from_pyproject():
    assert {"selfimpact.runtime", "selfimpact.derive", "selfimpact.analysis", "selfimpact.paper",
            "selfimpact.stress", "selfimpact.control"} <= set(PACKAGES)
    assert len([m for m in MODULES if m.startswith(ENGINE)]) >= 10


def test_the_engine_imports_no_stage_above_it_nor_derive():
    bad = {m: sorted(i for i in RAW[m] if _in(i, (*ABOVE_ENGINE, "selfimpact.derive", "selfimpact.cli")))
           for m in MODULES if _in(m, (ENGINE,))}
    assert {m: v for m, v in bad.items() if v} == {}


def test_nothing_that_runs_a_scene_imports_derive_or_sympy():
    bad = {m: sorted(i for i in RAW[m] if _in(i, ("selfimpact.derive", "sympy")))
           for m in MODULES if _in(m, RUN_TIME)}
    assert {m: v for m, v in bad.items() if v} == {}


def test_stages_do_not_import_each_other():
    stages = ABOVE_ENGINE
    bad = {}
    for m in MODULES:
        own = next((s for s in stages if _in(m, (s,))), None)
        if own is None:
            continue
        others = sorted(i for i in RAW[m] if _in(i, stages) and not _in(i, (own,))
                        and not (own == "selfimpact.bench" and _in(i, ("selfimpact.analysis",))))
        if others:
            bad[m] = others
    # the paper study, the stress suite and control may use the analysis stage; nothing else crosses
    allowed = {m: v for m, v in bad.items() if all(_in(i, ("selfimpact.analysis",)) for i in v)}
    assert {m: v for m, v in bad.items() if m not in allowed} == {}


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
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

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    assert _cycles() == []


def test_the_cycle_finder_finds_a_cycle():
    GRAPH["selfimpact.runtime.model"].add("selfimpact.runtime.simulate")
    try:
        assert any("selfimpact.runtime.model" in c for c in _cycles())
    finally:
        GRAPH["selfimpact.runtime.model"].discard("selfimpact.runtime.simulate")
