"""What both training stages share: checkpoints that survive kill -9, CSV logs, loss-curve
plots, the NaN stop, a wall-clock budget, and optional DDP (torchrun, or one-process gloo)."""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from mlct.models.runs import load_checkpoint

# Fields that only say how long to train: a run may be resumed with larger values (extended).
# what a resume may change: the budget, and the CPU threads (speed only; float reductions may
# differ in the last bits)
BUDGET_KEYS = ("max_steps", "stop_at_step", "max_minutes", "eval_every", "ckpt_every", "log_every", "threads")


def add_run_arguments(p: argparse.ArgumentParser, default_config: str) -> None:
    """The arguments both training commands take: the config, the run folder and overrides."""
    p.add_argument("--config", default=default_config, help="a name in configs/ or a YAML path")
    p.add_argument("--out", help="run folder (default runs/<name>)")
    p.add_argument(
        "--set", nargs="*", default=[], metavar="KEY=VALUE", help="override, e.g. train.max_steps=10"
    )


def same_run(saved: dict[str, Any], current: dict[str, Any]) -> bool:
    """True when two run configs differ at most in their training budget."""
    def strip(cfg: dict[str, Any]) -> dict[str, Any]:
        return cfg | {"train": {k: v for k, v in cfg["train"].items() if k not in BUDGET_KEYS}}

    return strip(saved) == strip(current)


def load_resume_checkpoint(
    path: Path, config: dict[str, Any], normalise: Callable[[dict[str, Any]], dict[str, Any]] | None = None
) -> dict[str, Any] | None:
    """The checkpoint to resume from (None if there is none), refused when its run config differs
    from `config` in anything but the training budget. `normalise` rebuilds the saved config
    through the run's dataclass, so a key added by a later version at its default (which the old
    run followed without naming it) does not block a resume."""
    if not path.exists():
        return None
    ck = load_checkpoint(path)
    saved = normalise(ck["config"]) if normalise else ck["config"]
    if not same_run(saved, config):
        raise ValueError(f"{path} was written with a different config; use a new --out or delete it "
                         f"(only {', '.join(BUDGET_KEYS)} may change when resuming)")
    return ck


class NonFiniteLoss(RuntimeError):
    pass


def check_finite(loss: torch.Tensor, step: int) -> None:
    if not torch.isfinite(loss).all():
        raise NonFiniteLoss(f"loss became {loss.item()} at step {step}; stopping. The last good "
                            "checkpoint is last.pt; lower the learning rate or check the data.")


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """Write atomically: a kill during the write leaves the previous checkpoint intact."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class CsvLog:
    """Append-only CSV of metrics; on resume, rows past the resumed step are dropped."""

    def __init__(self, path: Path, fields: list[str], resume_step: int = 0):
        self.path, self.fields = path, fields
        rows = []
        if path.exists() and resume_step > 0:
            with open(path, newline="") as fh:
                rows = [r for r in csv.DictReader(fh) if int(r["step"]) <= resume_step]
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)

    def write(self, **row: Any) -> None:
        with open(self.path, "a", newline="") as fh:
            csv.DictWriter(fh, fieldnames=self.fields, extrasaction="ignore").writerow(row)


def plot_curves(csv_path: Path, out: Path, keys: list[str], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(7, 4))
    for k in keys:
        pts = [(int(r["step"]), float(r[k])) for r in rows if r.get(k) not in (None, "")]
        if pts:
            ax.plot(*zip(*pts, strict=True), label=k)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


class Budget:
    """Stop cleanly after max_minutes of wall clock (0 = no limit), counted across resumes."""

    def __init__(self, max_minutes: float, already_s: float = 0.0):
        self.limit = max_minutes * 60 if max_minutes > 0 else math.inf
        self.start = time.time() - already_s

    @property
    def elapsed(self) -> float:
        return time.time() - self.start

    def exhausted(self) -> bool:
        return self.elapsed >= self.limit


def init_distributed(enabled: bool) -> tuple[int, int]:
    """(rank, world_size). Under torchrun (WORLD_SIZE set) or with enabled=True, start a process
    group: NCCL on GPUs, gloo on CPU (one process is a valid group, which is how it is tested)."""
    import torch.distributed as dist

    if not enabled and "WORLD_SIZE" not in os.environ:
        return 0, 1
    os.environ.setdefault("MASTER_ADDR", "127.0.0.1")
    os.environ.setdefault("MASTER_PORT", str(29500 + os.getpid() % 1000))
    os.environ.setdefault("RANK", "0")
    os.environ.setdefault("WORLD_SIZE", "1")
    if not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    return dist.get_rank(), dist.get_world_size()


def shutdown_distributed() -> None:
    import torch.distributed as dist

    if dist.is_initialized():
        dist.destroy_process_group()
