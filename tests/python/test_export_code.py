"""The export package reads at a glance: every function short, one ONNX runner for parity."""

from __future__ import annotations

import ast
from pathlib import Path

EXPORT = Path(__file__).resolve().parents[2] / "export" / "mlct_export"
MAX_LINES = 80


def functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]


def test_no_function_in_the_export_code_is_over_80_lines():
    sizes = {}
    for path in sorted(EXPORT.glob("*.py")):
        for fn in functions(ast.parse(path.read_text(encoding="utf-8"))):
            start = min([fn.lineno] + [d.lineno for d in fn.decorator_list])
            sizes[f"{path.name}:{fn.name}"] = fn.end_lineno - start + 1
    assert len(sizes) > 30  # the whole package was read
    assert {name: n for name, n in sizes.items() if n > MAX_LINES} == {}


def test_the_length_check_sees_a_long_function():
    body = "\n".join(f"    x{k} = {k}" for k in range(MAX_LINES))
    (fn,) = functions(ast.parse(f"def long():\n{body}\n"))
    assert fn.end_lineno - fn.lineno + 1 == MAX_LINES + 1


def test_parity_runs_through_the_pipeline_the_app_uses():
    imports = {
        (node.module, alias.name)
        for path in EXPORT.glob("*.py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    }
    assert ("mlct.inference.onnx_pipeline", "OnnxPipeline") in imports
    classes = {
        node.name
        for path in EXPORT.glob("*.py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.ClassDef)
    }
    assert "OrtRunner" not in classes
