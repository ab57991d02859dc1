"""No import circle among the sources: the Python modules of python/ and export/ (every `import` and
`from ... import`, those inside functions included: a circle drawn through a late import is still a
circle), and the TypeScript modules of web/src (static `import ... from`, `import type`, `export ...
from`, bare `import './x'`, and `import('./x')` of a fixed path, which loads later but still makes the
two modules depend on each other). A circle fails the test, named module by module."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PYTHON_ROOTS = (ROOT / "python", ROOT / "export")
WEB_SRC = ROOT / "web" / "src"
# import / export statements that name a relative module: `import x from './a'`, `import type { T }
# from '../b'`, `export { y } from './c'`, `export * from './d'`, `import './e'`
TS_IMPORT = re.compile(
    r"^\s*(?:import|export)\b(?:[^;'\"]*?\bfrom\s*)?['\"](\.{1,2}/[^'\"]+)['\"]", re.MULTILINE | re.DOTALL
)
TS_DYNAMIC_IMPORT = re.compile(r"\bimport\(\s*['\"](\.{1,2}/[^'\"]+)['\"]\s*\)")


def python_modules() -> dict[str, Path]:
    """Dotted module name -> file, for every .py under the Python roots (packages by their __init__)."""
    modules = {}
    for root in PYTHON_ROOTS:
        for path in root.rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if parts:
                modules[".".join(parts)] = path
    return modules


def python_graph() -> dict[str, set[str]]:
    modules = python_modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join([*up, base] if base else up)
                # `from pkg import mod` imports the module pkg.mod when there is one, else a name of pkg
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for target in targets:
                while target and target not in modules:  # `import a.b.c` of a name: its module
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


def ts_graph() -> dict[str, set[str]]:
    files = {p.relative_to(WEB_SRC).as_posix(): p for p in WEB_SRC.rglob("*.ts")}
    graph: dict[str, set[str]] = {name: set() for name in files}
    for name, path in files.items():
        text = path.read_text(encoding="utf-8")
        for spec in TS_IMPORT.findall(text) + TS_DYNAMIC_IMPORT.findall(text):
            target = (path.parent / spec).resolve()
            stem = target.with_suffix("") if target.suffix in (".js", ".ts") else target
            for candidate in (stem.with_suffix(".ts"), stem / "index.ts"):
                key = candidate.relative_to(WEB_SRC.resolve()).as_posix() if candidate.is_file() else None
                if key in files:
                    graph[name].add(key)
                    break
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One circle per strongly connected component of more than one module (Tarjan), as a path that
    returns to its first module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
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
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [circle_in(graph, set(c)) for c in components]


def circle_in(graph: dict[str, set[str]], component: set[str]) -> list[str]:
    """A shortest path from the component's first module back to itself, inside the component."""
    start = min(component)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & component):
                if w == start:
                    return [*paths[v], start]
                if w not in paths:
                    paths[w] = [*paths[v], w]
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no circle through {start}")  # a component of more than one module has one


def message(found: list[list[str]]) -> str:
    return "import circles: " + "; ".join(" -> ".join(c) for c in found)


def test_the_walker_finds_a_circle_and_names_it():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c", "a"]]
    assert message(cycles(graph)) == "import circles: a -> b -> c -> a"
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_python_graph_sees_relative_late_and_package_imports():
    graph = python_graph()
    assert "mlct.eval.benches" in graph["mlct.cli"]  # `from mlct.eval import benches`
    assert "mlct.data.corpus" in graph["mlct.eval.train"]  # an import inside a function
    assert "mlct" in graph["mlct.eval.prompts_bench"]  # `from mlct import SHIPPED_MODELS_DIR`


def test_the_typescript_graph_sees_type_only_and_dynamic_imports():
    text = "import type { A } from './a';\nexport {\n  b,\n} from '../b';\nvoid import('./c');\nimport 'x';\n"
    assert TS_IMPORT.findall(text) + TS_DYNAMIC_IMPORT.findall(text) == ["./a", "../b", "./c"]
    assert "client.ts" in ts_graph()["boot.ts"]  # import { MotionClient, type ClientEvents } from './client'


def test_no_python_import_circle():
    found = cycles(python_graph())
    assert not found, message(found)


def test_no_typescript_import_circle():
    found = cycles(ts_graph())
    assert not found, message(found)
