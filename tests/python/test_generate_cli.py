"""`mlct generate` on the shipped ONNX models: every output format, the same joints as
OnnxPipeline, controls from the manifest, and one-line errors that lose nothing."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from PIL import Image

from mlct import SHIPPED_MODELS_DIR
from mlct.apps.generate_cli import MODELS_HINT, MP4_BACKENDS
from mlct.cli import main
from mlct.data.bvh import read_bvh, read_bvh_positions
from mlct.inference.cleanup import cleanup
from mlct.inference.onnx_pipeline import OnnxPipeline
from mlct.inference.timeline import Segment

PROMPT = "a person waves the right hand"
SECONDS = 2.5
NFE, OMEGA, SEED = 2, 3.5, 7
MANIFEST = json.loads((SHIPPED_MODELS_DIR / "manifest.json").read_text())
FPS = MANIFEST["motion"]["fps"]
JOINT_NAMES = MANIFEST["motion"]["joint_names"]
UNCONDITIONAL_LINE = "empty prompt: generating an unconditional motion"


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["generate", *argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def pipeline() -> OnnxPipeline:
    return OnnxPipeline(SHIPPED_MODELS_DIR)


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> tuple[Path, str]:
    """One CLI run writing every format from the same generation."""
    folder = tmp_path_factory.mktemp("generate")
    outs = [f"--out={folder / f'wave{ext}'}" for ext in (".npy", ".bvh", ".glb", ".gif")]
    if any(importlib.util.find_spec(m) for m in MP4_BACKENDS):
        outs.append(f"--out={folder / 'wave.mp4'}")
    code, stdout, stderr = run_cli(
        PROMPT,
        "--seconds",
        str(SECONDS),
        "--nfe",
        str(NFE),
        "--omega",
        str(OMEGA),
        "--seed",
        str(SEED),
        *outs,
    )
    assert (code, stderr) == (0, ""), stderr
    return folder, stdout


def frames() -> int:
    return round(SECONDS * FPS)


def cleaned(joints: np.ndarray) -> np.ndarray:
    """What the CLI writes by default: the clean-up's joints, stored as float32."""
    return cleanup(joints).astype(np.float32)


def copy_models(tmp_path: Path) -> Path:
    return Path(shutil.copytree(SHIPPED_MODELS_DIR, tmp_path / "models"))


def assert_one_line_error(code: int, stderr: str, expected: str) -> None:
    assert code == 2
    assert stderr == f"mlct generate: error: {expected}\n"


# ---------------------------------------------------------------------------- understanding
def test_prints_what_the_model_understood_and_warns_of_a_far_prompt(
    tmp_path: Path, pipeline: OnnxPipeline
) -> None:
    code, stdout, stderr = run_cli("a boxer throws fast jabs", "--nfe", "1", "--out", str(tmp_path / "b.npy"))
    u = pipeline.understand(pipeline.embed("a boxer throws fast jabs"))
    assert (code, stderr) == (0, "")
    assert stdout.splitlines()[0] == (
        f"understood as: punch ({u.actions[0][1]:.2f}), style {u.style[0]} ({u.style[1]:.2f})"
    )
    far_prompt = "the stock market fell today"
    code, stdout, stderr = run_cli(far_prompt, "--nfe", "1", "--out", str(tmp_path / "f.npy"))
    far = pipeline.understand(pipeline.embed(far_prompt))
    assert code == 0 and not far.known
    assert stdout.splitlines()[0].startswith(f"understood as: {far.action} (")
    assert stderr.splitlines() == [
        f"warning: the prompt is far from everything the model knows (similarity {far.similarity:.2f}, "
        f"known from {pipeline.labels.known_from:.2f}); it makes the closest known: {far.action}, "
        f"{far.style[0]}. Known actions: {', '.join(pipeline.labels.actions)}"
    ]
    code, stdout, stderr = run_cli("", "--nfe", "1", "--seconds", "1", "--out", str(tmp_path / "u.npy"))
    assert code == 0 and "understood as" not in stdout and stderr == ""


# ---------------------------------------------------------------------------- plans
def test_a_prompt_of_several_parts_is_generated_as_its_planned_timeline(
    tmp_path: Path, pipeline: OnnxPipeline
) -> None:
    from mlct.apps.timeline_run import generate_timeline

    prompt = "a person walks forward for 3 seconds and then waves for 2 seconds"
    code, stdout, stderr = run_cli(prompt, "--nfe", "1", "--seed", "3", "--out", str(tmp_path / "p.npy"))
    assert (code, stderr) == (0, "")
    assert stdout.splitlines()[0] == "planned: a person walks forward (3 s) / waves (2 s)"
    want = generate_timeline(pipeline, [Segment("a person walks forward", 3.0), Segment("waves", 2.0)],
                             {"nfe": 1, "omega": None, "seed": 3})  # fmt: skip
    np.testing.assert_allclose(np.load(tmp_path / "p.npy"), want.joints.astype(np.float32), atol=1e-6)
    code, stdout, _ = run_cli(prompt, "--no-plan", "--nfe", "1", "--out", str(tmp_path / "one.npy"))
    assert code == 0 and stdout.startswith("understood as: ")
    code, _, stderr = run_cli(prompt, "--seconds", "4", "--out", str(tmp_path / "s.npy"))
    assert_one_line_error(code, stderr, (
        'the prompt plans 2 segments, each with its own seconds: say them in the prompt ("for 3 seconds") '
        "or give --no-plan to generate it as one"
    ))  # fmt: skip
    assert not (tmp_path / "s.npy").exists()


def test_an_action_outside_the_vocabulary_and_a_layer_left_out_are_named(tmp_path: Path) -> None:
    code, _, stderr = run_cli("a person jumps forward", "--nfe", "1", "--out", str(tmp_path / "j.npy"))
    assert code == 0
    assert stderr.splitlines()[0] == (
        'warning: not in the model\'s vocabulary: jump ("a person jumps forward"); '
        "it makes the nearest known action instead: walk"
    )
    layered = "a man walks while waving the right hand"
    code, _, stderr = run_cli(layered, "--nfe", "1", "--out", str(tmp_path / "l.npy"))
    assert code == 0
    assert stderr.splitlines()[0] == (
        'warning: "waving the right hand" (wave-right-hand on the right arm) at the same time as a '
        "locomotion is not composed yet: only the locomotion is generated"
    )


# ---------------------------------------------------------------------------- formats
def test_every_format_is_reported_as_written(outputs: tuple[Path, str]) -> None:
    folder, stdout = outputs
    lines = stdout.splitlines()
    assert re.fullmatch(r"understood as: wave-right-hand \(0\.\d\d\), style [a-z-]+ \(0\.\d\d\)", lines[0])
    assert lines[1].startswith(f"generated {frames()} frames ({SECONDS:.1f} s) from models ")
    assert lines[1].endswith(" ms (--no-cleanup for the raw joints)") and "; cleaned up in " in lines[1]
    written = [Path(line.removeprefix("wrote ")) for line in lines[2:]]
    assert sorted(p.name for p in written) == sorted(p.name for p in folder.iterdir())
    assert UNCONDITIONAL_LINE not in stdout


def test_npy_holds_the_joints(outputs: tuple[Path, str]) -> None:
    joints = np.load(outputs[0] / "wave.npy", allow_pickle=False)
    assert joints.shape == (frames(), 22, 3) and joints.dtype == np.float32
    assert np.all(np.isfinite(joints))


def test_cli_joints_equal_the_pipeline_for_the_same_controls(
    outputs: tuple[Path, str], pipeline: OnnxPipeline
) -> None:
    expected = pipeline.generate(PROMPT, NFE, OMEGA, SECONDS, SEED).joints
    np.testing.assert_array_equal(np.load(outputs[0] / "wave.npy"), cleaned(expected))


def test_bvh_parses_and_follows_the_same_joints(outputs: tuple[Path, str]) -> None:
    folder = outputs[0]
    clip = read_bvh(folder / "wave.bvh")
    assert clip.num_frames == frames()
    assert clip.fps == pytest.approx(FPS)
    branches = ["pelvis_to_l_hip", "pelvis_to_r_hip", "spine3_to_l_collar", "spine3_to_r_collar"]
    assert sorted(j.name for j in clip.joints) == sorted(JOINT_NAMES + branches)
    # cleaned (the default): fixed bones, rotations alone below the root
    assert [len(j.channels) for j in clip.joints] == [6] + [3] * (len(clip.joints) - 1)
    positions, names, _ = read_bvh_positions(folder / "wave.bvh")
    joints = np.load(folder / "wave.npy")
    positions = positions[:, [names.index(n) for n in JOINT_NAMES]]
    assert np.linalg.norm(positions - joints, axis=-1).max() < 1e-5  # exact to the file's precision


def test_glb_parses_with_one_animation_over_the_frames(outputs: tuple[Path, str]) -> None:
    document = pygltflib.GLTF2().load(str(outputs[0] / "wave.glb"))
    assert [n.name for n in document.nodes[: len(JOINT_NAMES)]] == JOINT_NAMES
    assert len(document.animations) == 1 and len(document.skins) == 1
    times = document.accessors[document.animations[0].samplers[0].input]
    assert times.count == frames()
    assert times.max[0] == pytest.approx((frames() - 1) / FPS)


def test_gif_is_an_animated_gif_with_a_strip(outputs: tuple[Path, str]) -> None:
    folder = outputs[0]
    with Image.open(folder / "wave.gif") as gif:
        assert gif.format == "GIF" and gif.is_animated
        assert gif.n_frames == len(range(0, frames(), 2))  # every other frame
    with Image.open(folder / "wave.png") as strip:
        assert strip.format == "PNG" and strip.width > strip.height


def test_mp4_is_an_mp4_container(outputs: tuple[Path, str]) -> None:
    path = outputs[0] / "wave.mp4"
    if not path.exists():
        pytest.skip("no MP4 backend for imageio installed")
    assert path.read_bytes()[4:8] == b"ftyp"


# ---------------------------------------------------------------------------- controls
def test_defaults_and_ranges_come_from_the_manifest(tmp_path: Path, pipeline: OnnxPipeline) -> None:
    models = copy_models(tmp_path)
    manifest = json.loads((models / "manifest.json").read_text())
    controls = manifest["controls"]
    controls["nfe"] |= {"max": 3, "default": 1}
    controls["seconds"]["default"] = 1.5
    controls["seed"]["default"] = 11
    (models / "manifest.json").write_text(json.dumps(manifest))

    code, _, stderr = run_cli(
        "a person walks forward", "--models", str(models), "--out", str(tmp_path / "a.npy")
    )
    assert (code, stderr) == (0, "")
    expected = pipeline.generate("a person walks forward", 1, controls["omega"]["default"], 1.5, 11).joints
    np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), cleaned(expected))

    code, _, stderr = run_cli("x", "--models", str(models), "--nfe", "4", "--out", str(tmp_path / "b.npy"))
    assert_one_line_error(code, stderr, "nfe must be an integer from 1 to 3, got 4")
    assert not (tmp_path / "b.npy").exists()


@pytest.mark.parametrize(
    ("flag", "value", "name"),
    [
        ("--nfe", "0", "nfe"),
        ("--omega", "8.5", "omega"),
        ("--seconds", "12", "seconds"),
        ("--seed", "-1", "seed"),
    ],
)
def test_out_of_range_controls_give_the_pipelines_message(
    tmp_path: Path, pipeline: OnnxPipeline, flag: str, value: str, name: str
) -> None:
    code, stdout, stderr = run_cli(PROMPT, flag, value, "--out", str(tmp_path / "w.npy"))
    limits = MANIFEST["controls"][name]
    if name in ("nfe", "seed"):
        message = f"{name} must be an integer from {limits['min']} to {limits['max']}, got {int(value)}"
    else:
        message = f"{name} must be a number from {limits['min']:g} to {limits['max']:g}, got {float(value)}"
    assert_one_line_error(code, stderr, message)
    assert stdout == "" and list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- prompts
@pytest.mark.parametrize("prompt", ["", "  \t\n", "\x00", "\u200b\u2060\ufeff", " \x00\u200d "])
def test_blank_prompts_generate_an_unconditional_motion(
    tmp_path: Path, pipeline: OnnxPipeline, prompt: str
) -> None:
    code, stdout, stderr = run_cli(prompt, "--nfe", "1", "--seconds", "1", "--out", str(tmp_path / "u.npy"))
    assert (code, stderr) == (0, "")
    assert stdout.splitlines()[0] == UNCONDITIONAL_LINE
    seed, omega = MANIFEST["controls"]["seed"]["default"], MANIFEST["controls"]["omega"]["default"]
    expected = pipeline.generate("", 1, omega, 1.0, seed).joints
    np.testing.assert_array_equal(np.load(tmp_path / "u.npy"), cleaned(expected))


# ---------------------------------------------------------------------------- errors
def test_unknown_extension_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    good, bad = tmp_path / "w.npy", tmp_path / "w.abc"
    code, stdout, stderr = run_cli(PROMPT, "--out", str(good), "--out", str(bad))
    assert_one_line_error(
        code, stderr, f"--out {bad}: unknown extension '.abc'; use one of .bvh, .glb, .fbx, .npy, .gif, .mp4"
    )
    assert stdout == "" and not good.exists()


def test_missing_models_folder_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere"
    code, _, stderr = run_cli(PROMPT, "--models", str(missing), "--out", str(tmp_path / "w.npy"))
    assert_one_line_error(
        code,
        stderr,
        f"{missing / 'manifest.json'}: missing (the export writes it with the .onnx files); {MODELS_HINT}",
    )


def test_deleted_model_file_is_named(tmp_path: Path) -> None:
    models = copy_models(tmp_path)
    name = MANIFEST["models"]["denoiser"]["file"]
    (models / name).unlink()
    code, _, stderr = run_cli(PROMPT, "--models", str(models), "--out", str(tmp_path / "w.npy"))
    assert_one_line_error(
        code, stderr, f"{models / name}: missing (models.denoiser.file in manifest.json); {MODELS_HINT}"
    )
    assert not (tmp_path / "w.npy").exists()


def test_truncated_model_file_is_named(tmp_path: Path) -> None:
    models = copy_models(tmp_path)
    entry = MANIFEST["models"]["decoder"]
    path = models / entry["file"]
    path.write_bytes(path.read_bytes()[:1000])
    code, _, stderr = run_cli(PROMPT, "--models", str(models), "--out", str(tmp_path / "w.npy"))
    assert_one_line_error(
        code,
        stderr,
        f"{path}: 1000 bytes, manifest says {entry['bytes']} (truncated or replaced?); {MODELS_HINT}",
    )


def test_missing_run_is_named(tmp_path: Path) -> None:
    run = tmp_path / "runs" / "ct_missing"
    code, _, stderr = run_cli(PROMPT, "--run", str(run), "--out", str(tmp_path / "w.npy"))
    assert_one_line_error(
        code,
        stderr,
        f"--run {run}: no such run folder; give a stage-2 run from `mlct train-ct`, "
        f"or leave --run out to use the ONNX models in {SHIPPED_MODELS_DIR}",
    )


def test_run_without_a_checkpoint_is_named(tmp_path: Path) -> None:
    run = tmp_path / "ct_untrained"
    run.mkdir()
    code, _, stderr = run_cli(PROMPT, "--run", str(run), "--out", str(tmp_path / "w.npy"))
    assert_one_line_error(
        code, stderr, f"{run / 'last.pt'} is missing: train it with `mlct train-ct --out {run}`"
    )
