"""The package layout: every module imports, and no two modules import each other at load time.

A cycle would make the import order matter (a module half-initialised when its partner reads
it) and would blur the layers the folders show: core (state, boundary, scenes), contact,
forces, dynamics, analysis, studies, theory, io, rings, runtime, cli.
"""

import ast
import importlib
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "granjax"


def _module_name(path):
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = sorted(_module_name(p) for p in PACKAGE.rglob("*.py"))


def _load_time_imports(path):
    """The granjax modules a module imports when it loads: its top-level import statements
    (imports inside functions run later, and on purpose)."""
    found = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("granjax"):
            for alias in node.names:  # "from granjax.x import y" may name the module granjax.x.y
                found.add(f"{node.module}.{alias.name}" if f"{node.module}.{alias.name}" in MODULES else node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("granjax")}
    return found & set(MODULES)


def test_no_module_imports_itself_back():
    graph = {_module_name(p): _load_time_imports(p) for p in PACKAGE.rglob("*.py")}
    cycles = []

    def visit(module, trail):
        for target in sorted(graph.get(module, ())):
            if target in trail:
                cycles.append(trail[trail.index(target):] + [target])
            elif target not in done:
                visit(target, trail + [target])
        done.add(module)

    done = set()
    for module in sorted(graph):
        if module not in done:
            visit(module, [module])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("module", MODULES)
def test_every_module_imports(module):
    importlib.import_module(module)
