"""The package's layers (docs/reference/architecture.md): import-linter's contract in
pyproject.toml holds, and no import cycle runs anywhere in the repository's code: no two
modules of dac, hydra_plugins and benchmarks import each other, directly or through others."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import grimp
import networkx as nx

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("dac", "hydra_plugins", "benchmarks")


def test_layers_contract_is_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run([str(lint)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]


def import_graph(graph: grimp.ImportGraph) -> nx.DiGraph:
    """The modules and imports of `graph`, less a package's __init__ importing its own
    submodules (that is not a cycle between modules)."""
    g = nx.DiGraph()
    g.add_nodes_from(graph.modules)
    for m in graph.modules:
        for imported in graph.find_modules_directly_imported_by(m):
            if imported not in graph.find_children(m):
                g.add_edge(m, imported)
    return g


def cycles(g: nx.DiGraph) -> list[list[str]]:
    """Each set of modules that import each other (a strongly connected component of more
    than one module, or a module importing itself), sorted."""
    out = [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1]
    out += [[m] for m in nx.nodes_with_selfloops(g)]
    return sorted(out)


def ours(module: str) -> bool:
    """Whether `module` is the repository's: hydra_plugins is a namespace package, which the
    installed Hydra plugins (the joblib launcher, ...) share."""
    parts = module.split(".")
    return parts[0] != "hydra_plugins" or \
        len(parts) > 1 and (ROOT / "hydra_plugins" / parts[1] / "__init__.py").is_file()


def test_no_import_cycle_in_the_repository():
    sys.path.insert(0, str(ROOT))
    graph = grimp.build_graph(*PACKAGES, cache_dir=None)
    g = import_graph(graph)
    g = g.subgraph([m for m in g if ours(m)])
    # the graph covers every package: the commands, the plugins, the benchmark folders
    for module in ("dac.run", "dac.core.config", "hydra_plugins.dac_sweeper.sweeper",
                   "hydra_plugins.dac_searchpath.searchpath",
                   "benchmarks.speed.bench_gridlock", "benchmarks.fidelity.casim_table"):
        assert module in g, module
    assert g.has_edge("hydra_plugins.dac_sweeper.sweeper", "dac.core.config")
    assert g.has_edge("benchmarks.fidelity.casim_switches", "benchmarks.fidelity.casim_table")
    assert cycles(g) == []


def test_cycle_finder_sees_a_cycle():
    graph = grimp.ImportGraph()
    for importer, imported in [("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.d", "p.a"),
                               ("p", "p.d"), ("q", "q")]:
        graph.add_import(importer=importer, imported=imported)
    # p -> p.d is a package importing its submodule: dropped, so no cycle through p
    assert cycles(import_graph(graph)) == [["p.a", "p.b", "p.c"], ["q"]]
