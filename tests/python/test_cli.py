"""The one CLI: the product's subcommands and one bench front, and an OS error is one line, not a
traceback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from mlct.cli import build_parser, main
from mlct.eval.benches import BENCHES, BY_NAME

SUBCOMMANDS = [
    "generate", "plan", "app", "render", "prepare-data", "skeleton-template", "train-ae", "encode",
    "train-ct", "train-evaluator", "export", "label-table", "runs-from-models", "rebuild", "bench",
]  # fmt: skip
MOST_SUBCOMMANDS = 15


def test_every_subcommand_is_registered_in_help_order_and_they_are_few():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert list(sub.choices) == SUBCOMMANDS
    assert len(sub.choices) <= MOST_SUBCOMMANDS


def test_every_bench_is_a_subcommand_of_the_front_and_listed_on_one_line(capsys):
    assert main(["bench", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == [b.name for b in BENCHES]
    bench = next(a for a in build_parser()._actions if a.dest == "command").choices["bench"]
    names = next(a for a in bench._actions if a.dest == "bench")
    assert list(names.choices) == list(BY_NAME)
    for b in BENCHES:
        if b.module is not None:
            module = b.load()
            assert callable(module.add_arguments) and callable(module.run_args), b.name


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bench"], "mlct bench: error: name a benchmark: quality, hard, "),
        (["bench", "web"], "mlct bench: error: bench web is not run by mlct: run `npm run bench:web`"),
    ],
)
def test_a_bench_the_front_cannot_run_is_one_line_naming_what_to_run(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(message) and "\n" not in err


def test_an_os_error_is_one_line(tmp_path, capsys):
    motion = tmp_path / "walk.npy"
    np.save(motion, np.zeros((10, 22, 3), np.float32))
    (tmp_path / "taken").write_text("a file, not a folder")
    assert main(["render", str(motion), "--out", str(tmp_path / "taken" / "walk.gif")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mlct render: error: [Errno 17] File exists:") and "\n" not in err


def test_a_subcommand_module_that_fails_to_import_stops_the_cli():
    # sys.modules[name] = None makes `import name` raise ImportError, as a broken module would
    code = (
        "import sys; sys.modules['mlct.eval.physics_bench'] = None; "
        "from mlct.cli import main; main(['--help'])"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert "Error: import of mlct.eval.physics_bench halted; None in sys.modules" in done.stderr
    assert "usage: mlct" not in done.stdout


def test_the_run_benches_read_name_equals_dir_into_their_configs():
    from pathlib import Path

    from mlct.eval.styles import config_with_runs

    parse = build_parser().parse_args
    config = config_with_runs(parse(["bench", "styles", "--run", "v7=runs/ct_cpu_v7"]))
    assert config.runs == (("v7", Path("runs/ct_cpu_v7")),) and config.ae_runs == ()
    args = parse(["bench", "styles", "--ae-run", "ae=runs/ae_cpu_v6", "--action", "bow"])
    config = config_with_runs(args)
    assert config.ae_runs == (("ae", Path("runs/ae_cpu_v6")),) and config.actions == ("bow",)
    with pytest.raises(ValueError, match="^wants NAME=DIR"):
        config_with_runs(parse(["bench", "styles", "--run", "no-equals-sign"]))
