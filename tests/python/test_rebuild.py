"""`mlct rebuild`: the shipped chain is complete and in order, finished steps are skipped, a killed
training step is resumed, and failures say which step and what to do."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import torch

from mlct.config import load_config
from mlct.models.runs import AERunConfig, CTRunConfig
from mlct.train.loop import save_checkpoint
from mlct.train.rebuild import DEFAULT_CHAIN, copy_run, is_done, load_chain, rebuild


def test_the_shipped_chain_builds_the_shipped_run_in_order():
    chain = load_chain(DEFAULT_CHAIN)
    assert [s.command for s in chain][0] == "prepare-data"
    assert chain[-1].command == "export" and chain[-1].run == "runs/ct_cpu_v7_ae6"
    outs = [s.out for s in chain if s.out]
    # every run a step reads (init_from, ae_run, copy_from, encode --run) is made by an earlier step
    made: set[str] = set()
    for step in chain:
        needs = {step.copy_from, step.run} - {""}
        if step.command == "train-ae":
            needs.add(load_config(AERunConfig, step.config, dict(step.overrides)).train.init_from)
        if step.command == "train-ct":
            run = load_config(CTRunConfig, step.config, dict(step.overrides))
            needs |= {run.ae_run, run.train.init_from}
        assert needs - {""} <= made, f"{step.name} needs {needs - made} before it is made"
        made |= {step.out} - {""}
    assert "runs/ct_cpu_v7_ae6" in outs
    # the training budgets are steps, not minutes: the same steps on any machine
    targets = {s.name: s.target_step() for s in chain if s.command in ("train-ae", "train-ct")}
    assert targets["ae_cpu_v3"] == 22781 and targets["ct_cpu_v5"] == 7279
    assert targets["ct_cpu_v7_ae6 (ct_cpu_v7 decoded by ae_cpu_v6, zero steps)"] == 0
    for s in chain:
        if s.command == "train-ae":
            assert load_config(AERunConfig, s.config, dict(s.overrides)).train.max_minutes == 0
        if s.command == "train-ct":
            assert load_config(CTRunConfig, s.config, dict(s.overrides)).train.max_minutes == 0


def test_a_dry_run_plans_every_step_and_the_corpus_needs_a_source(tmp_path, capsys):
    chain = load_chain(DEFAULT_CHAIN)
    with pytest.raises(ValueError, match="step 'corpus' needs the dataset: pass --source"):
        rebuild(chain, None, tmp_path, dry_run=True)
    outcome = rebuild(chain, "Bandai-Namco-Research-Motiondataset", tmp_path, dry_run=True)
    assert [state for _, state in outcome] == ["planned"] * len(chain)
    printed = capsys.readouterr().out
    assert ("[1/15] corpus: mlct prepare-data --source Bandai-Namco-Research-Motiondataset "
            "--out data/bandai-hml") in printed
    assert ("mlct train-ae --config ae_cpu --out runs/ae_cpu_v4 --set train.max_steps=40000 "
            "train.stop_at_step=34674 train.max_minutes=0 train.threads=1") in printed


def _checkpoint(path, step):
    path.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(path, {"step": step, "model": {"w": torch.zeros(1)}})


def test_finished_steps_are_skipped_and_a_stopped_one_is_not(tmp_path):
    chain = load_chain(DEFAULT_CHAIN)
    (tmp_path / "data/bandai-hml").mkdir(parents=True)
    (tmp_path / "data/bandai-hml/report.json").write_text("{}")
    _checkpoint(tmp_path / "runs/ae_cpu_v3/last.pt", 1800)
    assert is_done(chain[0], tmp_path) and is_done(chain[1], tmp_path)
    assert not is_done(chain[2], tmp_path)  # killed at 1,800 of 22,781: it resumes
    outcome = rebuild(chain, None, tmp_path, until=chain[2].name, dry_run=True)
    assert outcome == [("corpus", "done"), (chain[1].name, "done"), (chain[2].name, "planned")]
    encode = next(s for s in chain if s.command == "encode")
    _checkpoint(tmp_path / "runs/ae_cpu_v4/last.pt", 34674)
    assert not is_done(encode, tmp_path)
    np.savez(tmp_path / "runs/ae_cpu_v4/latents.npz", latents=np.zeros(1))
    assert is_done(encode, tmp_path)


def test_a_continued_run_is_copied_whole_but_without_its_latents(tmp_path):
    _checkpoint(tmp_path / "a/last.pt", 5)
    (tmp_path / "a/latents.npz").write_bytes(b"x")
    copy_run(tmp_path / "a", tmp_path / "b")
    assert (tmp_path / "b/last.pt").exists() and not (tmp_path / "b/latents.npz").exists()
    with pytest.raises(FileNotFoundError, match=r"nothing/last.pt is missing: the step that trains"):
        copy_run(tmp_path / "nothing", tmp_path / "c")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("steps: []", "expected a mapping with a non-empty list `steps:`"),
        ("steps: [{name: x, command: train}]", "step 1: command must be one of prepare-data, train-ae"),
        ("steps: [{name: x, command: train-ae, out: r}]", r"step 1 \(train-ae\): missing config"),
        ("steps: [{name: x, command: export, run: r, when: now}]", r"step 1: unknown key\(s\) \['when'\]"),
        ("steps: [{", "not valid YAML"),
    ],
)
def test_a_bad_chain_file_says_what_is_wrong(tmp_path, text, message):
    path = tmp_path / "chain.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load_chain(path)


def test_a_failing_step_names_itself_and_how_to_resume(tmp_path):
    path = tmp_path / "chain.yaml"
    path.write_text("steps: [{name: stage one, command: train-ae, config: no_such_config, out: runs/x}]")
    chain = load_chain(path)
    with pytest.raises(RuntimeError, match=r"'stage one' failed \(exit 2\); .* `mlct rebuild` again"):
        rebuild(chain, None, tmp_path, mlct=[sys.executable, "-m", "mlct.cli"])


def test_reading_an_export_back_is_a_step_with_its_own_arguments_and_result(tmp_path):
    chain_file = tmp_path / "chain.yaml"
    good = "  - {name: back, command: runs-from-models, run: runs/models_v7, out: runs/v7_from_models}\n"
    chain_file.write_text("steps:\n" + good + "  - {name: half, command: runs-from-models, out: runs/x}\n")
    with pytest.raises(ValueError, match=r"step 2 \(runs-from-models\): missing run"):
        load_chain(chain_file)
    chain_file.write_text("steps:\n" + good)
    back = load_chain(chain_file)[0]
    want = ["runs-from-models", "--models", "runs/models_v7", "--out", "runs/v7_from_models"]
    assert back.argv(None) == want
    assert not is_done(back, tmp_path)
    _checkpoint(tmp_path / "runs/v7_from_models/ct/last.pt", 0)
    assert is_done(back, tmp_path)
