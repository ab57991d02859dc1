"""Every shipped configuration builds through its stage's dataclass, and the recipes whose runs
are quoted in bench/ stay what those runs were trained with."""

from __future__ import annotations

from dataclasses import dataclass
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



@dataclass(frozen=True)
class _Options:
    out: Path = Path("bench/x")
    seeds: int = 4
    omegas: tuple[float, ...] = (0.0, 4.0)
    limit: int | None = None
    add: bool = False
    command: str = ""


def test_a_config_dataclass_gives_its_command_its_typed_options():
    import argparse

    from mlct.config import add_config_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_config_arguments(parser, _Options, helps={"seeds": "seeds 0..N-1"}, skip=("command",))
    assert parser.parse_args([]) == argparse.Namespace(out=Path("bench/x"), seeds=4, omegas=[0.0, 4.0],
                                                       limit=None, add=False)
    args = parser.parse_args(["--out", "o", "--seeds", "2", "--omegas", "1", "8", "--limit", "32", "--add"])
    assert config_from_args(_Options, args) == _Options(Path("o"), 2, (1.0, 8.0), 32, True)
    assert next(a for a in parser._actions if a.dest == "seeds").help == "seeds 0..N-1"
    with pytest.raises(SystemExit):
        parser.parse_args(["--command", "x"])  # skipped fields are no option
