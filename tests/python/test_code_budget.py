"""The product is the larger part of the Python code: python/mlct/eval/ (the evaluator, metrics,
protocols and benches) has no more lines than models/, train/ and inference/ together."""

from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "python" / "mlct"
PRODUCT = ("models", "train", "inference")


def lines(folder: Path) -> int:
    """Lines of the folder's own .py files, as `wc -l <folder>/*.py` counts them (newlines)."""
    return sum(p.read_bytes().count(b"\n") for p in folder.glob("*.py"))


def test_the_lines_are_counted_as_wc_counts_them(tmp_path):
    (tmp_path / "a.py").write_text("one\ntwo\n", encoding="utf-8")
    (tmp_path / "b.py").write_text("three\n\nno newline at the end", encoding="utf-8")
    (tmp_path / "c.txt").write_text("not python\n", encoding="utf-8")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "d.py").write_text("a sub-package is not the folder's own\n", encoding="utf-8")
    assert lines(tmp_path) == 4


def test_evaluation_has_no_more_lines_than_the_product():
    evaluation, product = lines(PACKAGE / "eval"), sum(lines(PACKAGE / f) for f in PRODUCT)
    assert evaluation <= product, (
        f"python/mlct/eval/ has {evaluation} lines, models/ + train/ + inference/ {product}: simplify the "
        "evaluation code (shared helpers in report.py, dead code, probes retired) rather than grow it"
    )
