"""Imports run downhill: no cycle between the package's modules, an engine that imports only
the engine and its data layout (see docs/architecture.md).

The imports are read with ``ast`` from the source, nothing is imported; an import inside a
function counts like one at the top of its module.
"""
import ast
from pathlib import Path

PACKAGE = "landlab_sphflow"
ROOT = Path(__file__).resolve().parent.parent / PACKAGE

ENGINE = f"{PACKAGE}.sph"
ENGINE_MAY_IMPORT = (ENGINE, f"{PACKAGE}.particles", f"{PACKAGE}.rheology",
                     f"{PACKAGE}.terrain", f"{PACKAGE}.layout")
"""What a module of ``sph/`` may import from the package: ``sph/`` itself (its kernels
included), the particle layout, the basal laws, the terrain and ``layout`` (the offsets and
named structures of what the engine is passed; it imports nothing of the package)."""



def module_name(path):
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(path): path for path in sorted(ROOT.rglob("*.py"))}


def resolve(module, node):
    """Package modules named by one import statement of ``module``."""
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    else:
        if node.level:
            package = module if MODULES[module].name == "__init__.py" else \
                module.rpartition(".")[0]
            for _ in range(node.level - 1):
                package = package.rpartition(".")[0]
            base = f"{package}.{node.module}" if node.module else package
        else:
            base = node.module
        # ``from pkg import name``: the submodule pkg.name where there is one, else pkg
        names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                 for alias in node.names]
    found = set()
    for name in names:
        while name and name not in MODULES:  # ``import a.b.c`` of a package's attribute
            if not name.startswith(PACKAGE):
                break
            name = name.rpartition(".")[0]
        if name in MODULES and name != module:
            found.add(name)
    return found


def import_graph():
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        graph[module] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                graph[module] |= resolve(module, node)
    return graph


def cycles(graph):
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def engine_violations(graph):
    return {(module, target)
            for module, targets in graph.items()
            if module == ENGINE or module.startswith(ENGINE + ".")
            for target in targets
            if not any(target == allowed or target.startswith(allowed + ".")
                       for allowed in ENGINE_MAY_IMPORT)}


GRAPH = import_graph()


def test_the_graph_sees_the_package():
    assert f"{PACKAGE}.cli" in GRAPH and f"{ENGINE}.integrator" in GRAPH
    assert f"{PACKAGE}.analysis" in GRAPH[f"{PACKAGE}.cli"]
    assert f"{PACKAGE}.analysis" in GRAPH[f"{PACKAGE}.hazard.members"]
    assert f"{PACKAGE}.results" in GRAPH[f"{PACKAGE}.io.netcdf"]  # ``from ..results import``


def test_no_import_cycle():
    assert cycles(GRAPH) == []


def test_nothing_imports_the_console_script():
    importers = sorted(m for m, targets in GRAPH.items() if f"{PACKAGE}.cli" in targets)
    assert importers == []


def test_the_engine_imports_only_the_engine_and_its_layout():
    assert engine_violations(GRAPH) == set()


def test_the_checks_see_a_cycle_and_an_engine_import():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}
    assert cycles(graph) == [["a", "b", "c"]]
    graph = {f"{ENGINE}.x": {f"{PACKAGE}.io", f"{ENGINE}.kernels", f"{PACKAGE}.particles"}}
    assert engine_violations(graph) == {(f"{ENGINE}.x", f"{PACKAGE}.io")}
