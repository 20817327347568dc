"""The package's layers hold (docs/architecture.md): no import cycle anywhere, imports go downward only.

The import graph is grimp's (the library under import-linter): every import statement of every
module, at the top or inside a function, and an import of a package (``from .. import x``) as an
import of its ``__init__``. ``.ci/run`` also runs ``lint-imports`` on the contracts in pyproject.toml.
"""

import grimp
import pytest

#: top to bottom, as in pyproject.toml's layers contract
LAYERS = [
    {"saltation.studies"},
    {"saltation.__main__", "saltation.cli", "saltation.bench", "saltation.viz", "saltation.campaign"},
    {"saltation.application"}, {"saltation.io", "saltation.scene"}, {"saltation.engine"}, {"saltation.observe"},
    {"saltation.kernels"}, {"saltation.laws"}, {"saltation.core"},
]
#: packages of one layer that may not import each other
INDEPENDENT = [("saltation.io", "saltation.scene"), ("saltation.campaign", "saltation.viz", "saltation.bench")]


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("saltation", cache_dir=None)


def _layer(module: str):
    for k, layer in enumerate(LAYERS):
        if any(module == top or module.startswith(top + ".") for top in layer):
            return k
    return None


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components of more than one module (or a module importing itself): Tarjan."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.find_modules_directly_imported_by(v)):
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
            if len(comp) > 1 or v in graph.find_modules_directly_imported_by(v):
                out.append(sorted(comp))

    for v in sorted(graph.modules):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_anywhere(graph):
    assert len(graph.modules) > 40  # the graph is the package's, not an empty one
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    """The check above could fail: one import added against the layers closes a cycle it reports."""
    graph = grimp.build_graph("saltation", cache_dir=None)  # a fresh copy to change
    graph.add_import(importer="saltation.core.errors", imported="saltation.scene.loader")
    found = _cycles(graph)
    assert found and any("saltation.core.errors" in c and "saltation.scene.loader" in c for c in found)


def test_imports_go_downward_only(graph):
    upward = []
    for module in sorted(graph.modules):
        k = _layer(module)
        if k is None:
            continue
        for imported in graph.find_modules_directly_imported_by(module):
            j = _layer(imported)
            if imported == "saltation" or (j is not None and j < k):
                upward.append(f"{module} -> {imported}")
    assert upward == []


def test_laws_import_nothing_above_them(graph):
    laws = [m for m in graph.modules if m.startswith("saltation.laws")]
    assert "saltation.laws.contact" in laws
    for module in laws:
        for imported in graph.find_modules_directly_imported_by(module):
            assert imported.startswith(("saltation.laws", "saltation.core")), f"{module} imports {imported}"


def test_no_module_imports_the_package_root(graph):
    """``from .. import __version__`` would import saltation/__init__, which imports every layer."""
    assert sorted(graph.find_modules_that_directly_import("saltation")) == []


def test_independent_packages_do_not_import_each_other(graph):
    """Files know no scene and scenes no file; the campaign machinery, the figures and the benchmark stand apart."""
    crossing = []
    for group in INDEPENDENT:
        for a in group:
            for b in group:
                if a != b and graph.chain_exists(importer=a, imported=b, as_packages=True):
                    crossing.append(f"{a} -> {b}")
    assert crossing == []


def test_nothing_imports_a_study(graph):
    """A study is found through its entry point (saltation.campaign.study.load_study), never imported."""
    assert any(m.startswith("saltation.studies.paper") for m in graph.modules)
    importers = {m for s in graph.modules if s.startswith("saltation.studies")
                 for m in graph.find_modules_that_directly_import(s) if not m.startswith("saltation.studies")}
    assert importers == set()
