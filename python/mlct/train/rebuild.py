"""`mlct rebuild`: the shipped models rebuilt from the BVH data, step by step, resuming where it stopped.

The steps are data, not code: configs/shipped/chain.yaml lists them in order (prepare-data,
train-ae, encode, train-ct, export), each with its config, output folder and overrides. Every step
runs as its own `mlct` process, so a step is exactly the command a user could type, and a killed
rebuild resumes: steps whose result is there are skipped, and a training step that was stopped
resumes from its last checkpoint (the training commands do that themselves).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from mlct.config import CONFIG_DIR

DEFAULT_CHAIN = CONFIG_DIR / "shipped" / "chain.yaml"
COMMANDS = ("prepare-data", "train-ae", "encode", "train-ct", "train-evaluator", "export", "runs-from-models")
STEP_KEYS = {"name", "command", "config", "out", "run", "set", "copy_from"}


@dataclass(frozen=True)
class Step:
    name: str
    command: str
    config: str = ""
    out: str = ""
    run: str = ""
    overrides: dict[str, object] = field(default_factory=dict)
    copy_from: str = ""

    def argv(self, source: str | None) -> list[str]:
        """The `mlct` arguments of this step."""
        args = [self.command]
        if self.command == "prepare-data":
            if source:
                args += ["--source", source]
            return args + ["--out", self.out]
        if self.command == "runs-from-models":  # `run` names the exported models folder
            return args + ["--models", self.run, "--out", self.out]
        if self.config:
            args += ["--config", self.config]
        if self.out:
            args += ["--out", self.out]
        if self.run:
            args += ["--run", self.run]
        if self.overrides:
            args += ["--set", *(f"{k}={_scalar(v)}" for k, v in self.overrides.items())]
        return args

    def target_step(self) -> int:
        """The training step a finished training step has reached (its config with the overrides)."""
        from mlct.config import load_config

        if self.command == "train-ae":
            from mlct.models.runs import AERunConfig
            from mlct.train.ae import stop_step

            return stop_step(load_config(AERunConfig, self.config, dict(self.overrides)).train)
        from mlct.models.runs import CTRunConfig

        return load_config(CTRunConfig, self.config, dict(self.overrides)).train.max_steps


def _scalar(value: object) -> str:
    return json.dumps(value) if isinstance(value, bool | list) else str(value)


def load_chain(path: Path) -> list[Step]:
    """The steps of a chain file, checked: known commands and keys, what each command needs."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such chain file") from None
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(data, dict) or not isinstance(data.get("steps"), list) or not data["steps"]:
        raise ValueError(f"{path}: expected a mapping with a non-empty list `steps:`")
    steps = []
    for i, raw in enumerate(data["steps"], 1):
        where = f"{path}: step {i}"
        if not isinstance(raw, dict):
            raise ValueError(f"{where}: expected a mapping with name and command")
        unknown = set(raw) - STEP_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(STEP_KEYS)}")
        command = raw.get("command")
        if command not in COMMANDS:
            raise ValueError(f"{where}: command must be one of {', '.join(COMMANDS)}, got {command!r}")
        needs = {"prepare-data": ("out",), "train-ae": ("config", "out"), "train-ct": ("config", "out"),
                 "encode": ("run",), "train-evaluator": ("out",), "export": ("run",),
                 "runs-from-models": ("run", "out")}[command]
        missing = [k for k in needs if not raw.get(k)]
        if missing:
            raise ValueError(f"{where} ({command}): missing {', '.join(missing)}")
        steps.append(Step(name=str(raw.get("name") or f"step {i}"), command=command,
                          config=str(raw.get("config", "")), out=str(raw.get("out", "")),
                          run=str(raw.get("run", "")), overrides=dict(raw.get("set") or {}),
                          copy_from=str(raw.get("copy_from", ""))))
    return steps


def is_done(step: Step, root: Path) -> bool:
    """Whether a step's result is already there (export always runs: it is quick and last)."""
    if step.command == "prepare-data":
        return (root / step.out / "report.json").exists()
    if step.command == "encode":
        run = root / step.run
        latents, last = run / "latents.npz", run / "last.pt"
        return latents.exists() and last.exists() and latents.stat().st_mtime >= last.stat().st_mtime
    if step.command == "train-evaluator":
        return (root / step.out / "evaluator.pt").exists()
    if step.command == "runs-from-models":
        return (root / step.out / "ct" / "last.pt").exists()
    if step.command in ("train-ae", "train-ct"):
        last = root / step.out / "last.pt"
        if not last.exists():
            return False
        from mlct.models.runs import load_checkpoint

        return int(load_checkpoint(last)["step"]) >= step.target_step()
    return False


def copy_run(source: Path, target: Path) -> None:
    """Start a run from another one's checkpoint (same optimizer and step), without its latents."""
    if target.exists():
        return
    if not (source / "last.pt").exists():
        raise FileNotFoundError(f"{source}/last.pt is missing: the step that trains {source} must run first")
    partial = target.with_name(target.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(source, partial, ignore=shutil.ignore_patterns("latents.npz", "cache"))
    partial.rename(target)  # atomic: a killed copy leaves no half run behind


def rebuild(chain: list[Step], source: str | None, root: Path, until: str | None = None,
            dry_run: bool = False, mlct: list[str] | None = None) -> list[tuple[str, str]]:
    """Run the steps in order; returns (step name, "done" | "ran" | "planned") per step reached."""
    mlct = mlct or [sys.executable, "-m", "mlct.cli"]
    names = [s.name for s in chain]
    if until is not None and until not in names:
        raise ValueError(f"--until {until!r} is not a step; steps: {'; '.join(names)}")
    outcome: list[tuple[str, str]] = []
    for i, step in enumerate(chain, 1):
        head = f"[{i}/{len(chain)}] {step.name}"
        if is_done(step, root):
            print(f"{head}: done, skipped")
            outcome.append((step.name, "done"))
        else:
            if step.command == "prepare-data" and not source:
                raise ValueError(f"step {step.name!r} needs the dataset: pass --source (the Bandai Namco "
                                 "repository as cloned, or its archive)")
            command = [*mlct, *step.argv(source)]
            print(f"{head}: mlct {' '.join(step.argv(source))}", flush=True)
            if dry_run:
                outcome.append((step.name, "planned"))
            else:
                if step.copy_from:
                    copy_run(root / step.copy_from, root / step.out)
                started = time.time()
                code = subprocess.call(command, cwd=root)
                if code != 0:
                    raise RuntimeError(f"step {step.name!r} failed (exit {code}); fix what it said and run "
                                       "`mlct rebuild` again: finished steps are skipped, this one resumes")
                print(f"{head}: finished in {(time.time() - started) / 60:.1f} min", flush=True)
                outcome.append((step.name, "ran"))
        if step.name == until:
            break
    return outcome


def _cmd_rebuild(args: argparse.Namespace) -> int:
    chain = load_chain(Path(args.chain))
    try:
        rebuild(chain, args.source, Path.cwd(), until=args.until, dry_run=args.dry_run)
    except RuntimeError as e:
        print(f"mlct rebuild: error: {e}", file=sys.stderr)
        return 1
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rebuild", help="rebuild the shipped models from the BVH data, resuming where it stopped"
    )
    p.add_argument("--source", help="the Bandai Namco dataset: its repository as cloned, or an archive of it")
    p.add_argument("--chain", default=str(DEFAULT_CHAIN), help="the steps, in order (YAML)")
    p.add_argument("--until", help="stop after this step (a step name of the chain)")
    p.add_argument("--dry-run", action="store_true", help="print the steps that would run, run none")
    p.set_defaults(func=_cmd_rebuild)
