"""bench/quality_vs_aits.png: FID and R-precision top-1 of each measured row against its AITS.

Top-1, not the paper's usual top-3: our evaluator retrieves real test pairs at top-3 ~ 0.996
(bench/evaluator.md), so top-3 cannot separate rows. FID is drawn on a log axis because it spans
orders of magnitude between the Real row and weak generators.
"""

from __future__ import annotations

from pathlib import Path

GROUP_MARKERS = {"history": "P", "mlct": "o", "baseline": "s", "ablation": "^", "omega": "D", "clusters": "v"}
BACKENDS = (("pytorch_cpu", "PyTorch CPU", "full"), ("onnxruntime_cpu", "onnxruntime CPU", "none"))


def plot_quality_vs_aits(rows: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(12, 5))
    panels = (
        ("fid", "FID (lower is better, log)", "log"),
        ("r_precision_top1", "R-precision top-1 (higher is better)", "linear"),
    )
    real = next((r for r in rows if r.get("group") == "real" and r.get("status") == "ok"), None)
    measured = 0
    for axis, (metric, title, yscale) in zip(axes, panels, strict=True):
        if real is not None:
            axis.axhline(real["metrics"][metric]["mean"], color="grey", linestyle="--", label="Real (test)")
        for row in rows:
            if row.get("status") != "ok" or not row.get("aits"):
                continue
            value = row["metrics"][metric]
            for backend, name, fill in BACKENDS:
                if backend not in row["aits"]:
                    continue
                measured += 1
                axis.errorbar(
                    row["aits"][backend]["total_s"],
                    value["mean"],
                    yerr=value["ci95"],
                    marker=GROUP_MARKERS.get(row["group"], "o"),
                    fillstyle=fill,
                    linestyle="none",
                    label=f"{row['label']} ({name})",
                )
        axis.set_xscale("log")
        axis.set_yscale(yscale)
        axis.set_xlabel("AITS, seconds per sentence (log)")
        axis.set_title(title)
        axis.grid(True, alpha=0.3)
    if measured:
        axes[1].legend(fontsize=6, loc="best")
    else:
        for axis in axes:
            axis.text(0.5, 0.5, "no generated row measured yet", transform=axis.transAxes, ha="center")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
