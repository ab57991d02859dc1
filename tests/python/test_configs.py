"""Every shipped configuration builds through its stage's dataclass, and the recipes whose runs
are quoted in bench/ stay what those runs were trained with."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlct.config import CONFIG_DIR, load_config, resolve_config_path
from mlct.models.runs import AERunConfig, CTRunConfig

CONFIGS = sorted(p for p in Path(CONFIG_DIR).rglob("*.yaml") if p.name != "chain.yaml")


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_config_builds(path):
    cls = AERunConfig if path.stem.startswith("ae_") else CTRunConfig
    run = load_config(cls, path)
    assert run.name


def test_the_cpu_autoencoder_recipes():
    v2 = load_config(AERunConfig, "ae_cpu_v2").train
    assert (v2.root_weight, v2.position_weight, v2.balance, v2.max_steps) == (1.0, 1.0, 0.0, 11000)
    assert load_config(AERunConfig, "ae_cpu_l64").train.position_weight == 1.0  # ablations on v2
    cpu = load_config(AERunConfig, "ae_cpu").train
    assert (cpu.root_weight, cpu.position_weight, cpu.balance, cpu.balance_by) == (20.0, 16.0, 0.5, "action")


def test_configs_are_found_by_name_in_their_folders():
    assert resolve_config_path("ct_cpu_v7_ae6") == CONFIG_DIR / "shipped" / "ct_cpu_v7_ae6.yaml"
    assert resolve_config_path("ct_cpu_vanilla.yaml") == CONFIG_DIR / "ablations" / "ct_cpu_vanilla.yaml"
    # a base in another folder: shipped/ct_cpu_v5 -> ct_cpu_v4_student (top) -> history/ct_cpu_v4
    run = load_config(CTRunConfig, "ct_cpu_v5")
    assert (run.ae_run, run.train.target_network, run.train.uncond_reference) == (
        "runs/ae_cpu_v4", "student", "empty")


def test_an_unknown_config_names_the_known_ones():
    with pytest.raises(FileNotFoundError, match=r"config 'nope' not found: .*ae_cpu, ae_cpu_bal"):
        resolve_config_path("nope")


def test_stop_at_step_ends_a_run_without_moving_its_schedule():
    from mlct.train.ae import lr_at, stop_step

    full = load_config(AERunConfig, "ae_cpu", {"train.max_steps": 24000}).train
    stopped = load_config(
        AERunConfig, "ae_cpu", {"train.max_steps": 24000, "train.stop_at_step": 22781}
    ).train
    assert (stop_step(full), stop_step(stopped)) == (24000, 22781)
    assert lr_at(20000, stopped) == lr_at(20000, full)


def test_a_command_config_takes_its_fields_from_the_parsed_arguments():
    import argparse
    import dataclasses

    from mlct.config import config_from_args

    @dataclasses.dataclass(frozen=True)
    class Bench:
        data: str = "data/x"
        samples: int = 20
        runs: tuple = ()

    args = argparse.Namespace(data="data/mine", samples=5, run=["a=runs/a"], threads=2)
    assert config_from_args(Bench, args, runs=("a",)) == Bench("data/mine", 5, ("a",))
    assert config_from_args(Bench, argparse.Namespace(samples=3)) == Bench(samples=3)
    assert config_from_args(Bench, args, samples=7).samples == 7
