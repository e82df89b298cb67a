"""The packages import in one direction (sim <- viewer <- rig) and no module imports itself back.

Read from the source with `ast` (every import statement, at module level or inside a function),
so a late import inside a function body counts as much as one at the top.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("sim", "viewer", "rig")
# What each package may import from the project (itself included); third-party imports are free
# except those listed in FORBIDDEN_THIRD_PARTY.
ALLOWED = {"sim": {"sim"}, "viewer": {"sim", "viewer"}, "rig": {"sim", "viewer", "rig"}}
FORBIDDEN_THIRD_PARTY = {"sim": {"serial"}, "viewer": {"serial"}, "rig": set()}


def module_files() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the three packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def imported_names(module: str, path: Path) -> list[tuple[str, int]]:
    """(dotted name, line) of everything `module` imports, relative imports resolved."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = module.split(".")
                parent = parent[: len(parent) - node.level + (1 if is_package else 0)]
                base = ".".join(parent + ([base] if base else []))
            for alias in node.names:
                # `from pkg import submodule` imports the submodule; `from mod import name` the module
                names.append((f"{base}.{alias.name}", node.lineno))
    return names


def project_target(name: str, modules: dict[str, Path]) -> str | None:
    """The most specific project module that an imported dotted name refers to, if any."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in modules:
            return candidate
        parts.pop()
    return None


def import_graph() -> tuple[dict[str, set[str]], dict[tuple[str, str], int], list[str]]:
    """Module -> project modules it imports; the line of each edge; third-party violations."""
    modules = module_files()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    lines: dict[tuple[str, str], int] = {}
    bad_third_party = []
    for module, path in modules.items():
        pkg = module.split(".")[0]
        for name, line in imported_names(module, path):
            target = project_target(name, modules)
            if target is None:
                if name.split(".")[0] in FORBIDDEN_THIRD_PARTY[pkg]:
                    bad_third_party.append(f"{path.relative_to(ROOT)}:{line}: imports {name}")
                continue
            if target != module:
                graph[module].add(target)
                lines.setdefault((module, target), line)
    return graph, lines, bad_third_party


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module (the import cycles)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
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
                out.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@pytest.mark.slow
def test_packages_import_only_downwards():
    graph, lines, bad_third_party = import_graph()
    modules = module_files()
    wrong = [
        f"{modules[src].relative_to(ROOT)}:{lines[(src, dst)]}: {src} imports {dst}"
        for src, targets in graph.items() for dst in sorted(targets)
        if dst.split(".")[0] not in ALLOWED[src.split(".")[0]]
    ]
    assert not wrong + bad_third_party, "\n".join(wrong + bad_third_party)


def test_no_import_cycles_between_modules():
    graph, _, _ = import_graph()
    cycles = strongly_connected(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_checker_sees_a_cycle_and_an_upward_import():
    """The checks above can fail: a made-up graph with a cycle and a sim -> rig edge."""
    graph = {"sim.a": {"sim.b"}, "sim.b": {"sim.a", "rig.x"}, "rig.x": set()}
    assert strongly_connected(graph) == [["sim.a", "sim.b"]]
    assert "rig" not in ALLOWED["sim"]


@pytest.mark.slow
def test_importing_the_simulation_and_viewer_loads_no_rig_and_no_pyserial():
    code = ("import sim.world, sim.surface, sim.scene_file, viewer.renderer, viewer.app; import sys; "
            "bad = [m for m in sys.modules if m == 'rig' or m.startswith('rig.') or m == 'serial']; "
            "assert not bad, bad")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("pkg", PACKAGES)
def test_no_product_module_reads_the_tests_folder(pkg):
    hits = []
    for path in sorted((ROOT / pkg).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Constant) and node.value == "tests":
                hits.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not hits, hits
