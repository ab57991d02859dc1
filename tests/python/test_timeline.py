"""The timeline: the join's maths (mlct.inference.timeline) against its shared vector and on
synthetic walks, the timeline files (mlct.apps.timeline_spec), and `mlct generate --timeline` /
`--no-cleanup` on the shipped models."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from mlct import SHIPPED_MODELS_DIR
from mlct.apps.timeline_spec import parse_timeline
from mlct.cli import main
from mlct.inference.cleanup import cleanup, cleanup_with_contacts
from mlct.inference.onnx_pipeline import OnnxPipeline
from mlct.inference.timeline import (
    CONTACT_GROW_FRAMES,
    Segment,
    generation_seconds,
    heading,
    join_segments,
    transition_frames,
    window_contacts,
)

VECTOR = json.loads((Path(__file__).parents[1] / "vectors" / "timeline.json").read_text())
MANIFEST = json.loads((SHIPPED_MODELS_DIR / "manifest.json").read_text())


def walker(frames: int, speed: float, turn: float = 0.0) -> np.ndarray:
    """A figure walking along +z at speed m/frame, hips and shoulders along x, turned by `turn`."""
    out = np.zeros((frames, 22, 3))
    side = np.zeros(22)
    side[[1, 16]], side[[2, 17]] = 0.2, -0.2
    out[..., 0] = side * np.cos(turn)
    out[..., 1] = 0.9 + np.arange(22) * 0.01
    out[..., 2] = -side * np.sin(turn) + np.arange(frames)[:, None] * speed
    return out


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["generate", *argv])
    return code, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------------------- the join
def test_vector_is_what_the_join_computes() -> None:
    parts = [np.array(s["joints"]).reshape(s["frames"], 22, 3) for s in VECTOR["segments"]]
    joined, starts = join_segments(parts, VECTOR["window"])
    assert starts == VECTOR["joined"]["starts"]
    np.testing.assert_allclose(joined.reshape(-1), VECTOR["joined"]["joints"], atol=1e-9)
    given = window_contacts(parts, starts, VECTOR["window"])
    np.testing.assert_array_equal(given.T, VECTOR["joined"]["window_contacts"])
    cleaned = cleanup(joined, given=given)
    np.testing.assert_allclose(cleaned.reshape(-1), VECTOR["joined"]["cleaned"], atol=1e-9)


def test_window_contacts_are_either_segments_widened_inside_the_windows_only() -> None:
    parts = [np.array(s["joints"]).reshape(s["frames"], 22, 3) for s in VECTOR["segments"]]
    window = VECTOR["window"]
    _, starts = join_segments(parts, window)
    given = window_contacts(parts, starts, window)
    inside = np.zeros(len(given), bool)
    for s in starts[1:]:
        inside[s : s + window] = True
    assert (given[~inside] == -1).all() and set(np.unique(given[inside])) <= {0, 1}
    # a foot planted in the window where the outgoing or the incoming segment alone plants it, and
    # CONTACT_GROW_FRAMES either side of those frames (within the window)
    from mlct.inference.cleanup import LEGS, detect_contacts

    grow, told_frames = CONTACT_GROW_FRAMES, 0
    for side, leg in enumerate(LEGS):
        own = [detect_contacts(p[:, leg[2]]) for p in parts]
        for k in range(1, len(parts)):
            s, tail = starts[k], starts[k] - starts[k - 1]
            told = own[k - 1][tail : tail + window] | own[k][:window]
            near = [told[max(0, t - grow) : t + grow + 1].any() for t in range(window)]
            np.testing.assert_array_equal(given[s : s + window, side], np.array(near, dtype=np.int8))
            told_frames += int(told.sum())
    assert (given == 1).sum() > told_frames  # the vector's windows do grow
    assert window_contacts(parts[:1], [0], window).min() == -1  # one segment: nothing to tell


def test_given_contacts_plant_a_foot_the_detection_calls_sliding() -> None:
    """A standing body drifting at 1 m/s slides its feet too fast to be detected as planted; told
    they are planted, the clean-up holds them and moves the body instead."""
    glide = np.array(next(c for c in json.loads(
        (Path(__file__).parents[1] / "vectors" / "cleanup.json").read_text())["cases"]
        if c["name"] == "both_planted")["joints"]).reshape(-1, 22, 3)
    fast = glide[:1] + np.arange(len(glide))[:, None, None] * np.array([0.05, 0.0, 0.0])
    _, detected = cleanup_with_contacts(fast)
    assert not detected.any()
    told = np.ones((len(fast), 2), np.int8)
    cleaned, planted = cleanup_with_contacts(fast, given=told)
    assert planted.all()
    assert np.ptp(cleaned[:, [7, 8], 0], axis=0).max() < 1e-6  # both ankles held in x
    with pytest.raises(ValueError, match=r"clean-up: given contacts must be \(24, 2\) of -1, 0 or 1"):
        cleanup(fast, given=np.zeros((3, 2), np.int8))


def test_join_length_and_first_segment_kept() -> None:
    a, b = walker(30, 0.05), walker(25, 0.05)
    joined, starts = join_segments([a, b], 10)
    assert joined.shape == (45, 22, 3) and starts == [0, 20]
    np.testing.assert_array_equal(joined[:20], a[:20])


def test_a_straight_walk_continues_at_constant_speed() -> None:
    joined, _ = join_segments([walker(30, 0.05), walker(30, 0.05)], 10)
    np.testing.assert_allclose(np.diff(joined[:, 0, 2]), 0.05, atol=1e-12)
    np.testing.assert_allclose(joined[:, 0, 0], 0.0, atol=1e-12)


def test_heading_continues_across_a_turned_segment() -> None:
    turned = walker(30, 0.0, np.pi / 2)
    assert heading(turned[0]) == pytest.approx(np.pi / 2)
    joined, _ = join_segments([walker(30, 0.05), turned], 10)
    assert heading(joined[-1]) == pytest.approx(heading(joined[0]), abs=1e-12)


def test_velocity_blend_has_a_smaller_root_bump_than_a_position_blend() -> None:
    """Slow to fast: crossfaded positions overshoot the step of either segment, velocities do not."""
    parts = [walker(40, 0.01), walker(40, 0.08)]
    steps = {
        mode: np.linalg.norm(np.diff(join_segments(parts, 10, mode)[0][:, 0], axis=0), axis=-1)
        for mode in ("velocity", "position")
    }
    assert steps["velocity"].max() == pytest.approx(0.08, abs=1e-12)
    assert steps["position"].max() > 0.09


def test_plan_generates_a_window_more_except_the_last() -> None:
    assert transition_frames() == 15
    segments = [Segment("a", 2.0), Segment("b", 9.8), Segment("c", 9.0), Segment("d", 3.0)]
    assert generation_seconds(segments) == [2.75, 9.8, 9.75, 3.0]


# ---------------------------------------------------------------------------- timeline files
def test_text_yaml_and_json_spell_the_same_timeline() -> None:
    text = "# plan\na person walks | 3\n\na person | waves | 2.5\n"
    yaml_text = "- {prompt: a person walks, seconds: 3}\n- {prompt: a person | waves, seconds: 2.5}\n"
    json_text = json.dumps(
        [{"prompt": "a person walks", "seconds": 3}, {"prompt": "a person | waves", "seconds": 2.5}]
    )
    expected = [Segment("a person walks", 3.0), Segment("a person | waves", 2.5)]
    for source in (text, yaml_text, json_text):
        assert parse_timeline(source, "plan") == expected
    own = parse_timeline('[{"prompt": "x", "seconds": 2, "seed": 4, "nfe": 1, "omega": 3}]', "p")
    assert own == [Segment("x", 2.0, 4, 1, 3.0)]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "a person walks 3\n",
            "plan line 1: 'a person walks 3' is not `prompt | seconds`; write one "
            "`prompt | seconds` per line, e.g. `a person walks forward | 4`",
        ),
        ("a | 0.5\n", "plan: segment 1 ('a'): seconds must be in [1.0, 9.8], got 0.5"),
        ("a | 9\n" * 7, "plan: the timeline lasts 63 s; at most 60 s: shorten or drop a segment"),
        ("# nothing\n", "plan: the timeline has no segments; give at least one `prompt | seconds`"),
        (
            '[{"prompt": "a"}]',
            "plan item 1: each item needs prompt and seconds, e.g. {prompt: a person waves, seconds: 3}",
        ),
        (
            '[{"prompt": "a", "seconds": 2, "speed": 1}]',
            "plan item 1: unknown key 'speed'; the keys are prompt, seconds, seed, nfe, omega",
        ),
        ('[{"prompt": "a", "seconds": 2, "seed": 1.5}]', "plan item 1: seed must be a whole number, got 1.5"),
        (
            "[{",
            "plan: not valid JSON (Expecting property name enclosed in double quotes at line 1); "
            "fix it or use YAML",
        ),
    ],
)
def test_bad_timelines_are_one_line_errors(text: str, message: str) -> None:
    with pytest.raises(ValueError) as caught:
        parse_timeline(text, "plan")
    assert str(caught.value) == message


# ---------------------------------------------------------------------------- the CLI
@pytest.fixture(scope="module")
def pipeline() -> OnnxPipeline:
    return OnnxPipeline(SHIPPED_MODELS_DIR)


def test_cli_timeline_writes_the_cleaned_joined_motion(tmp_path: Path, pipeline: OnnxPipeline) -> None:
    plan = tmp_path / "plan.yaml"
    plan.write_text(
        "- {prompt: a person walks forward, seconds: 2, seed: 3}\n- {prompt: a person waves, seconds: 1.5}\n"
    )
    code, stdout, stderr = run_cli(
        "--timeline",
        str(plan),
        "--nfe",
        "1",
        "--seed",
        "9",
        "--out",
        str(tmp_path / "t.npy"),
        "--out",
        str(tmp_path / "t.glb"),
    )
    assert (code, stderr) == (0, "")
    omega = MANIFEST["controls"]["omega"]["default"]
    parts = [
        pipeline.generate("a person walks forward", 1, omega, 2.75, 3).joints,
        pipeline.generate("a person waves", 1, omega, 1.5, 9).joints,
    ]
    joined, starts = join_segments(parts, transition_frames())
    expected = cleanup(joined, given=window_contacts(parts, starts, transition_frames())).astype(np.float32)
    np.testing.assert_array_equal(np.load(tmp_path / "t.npy"), expected)
    assert stdout.splitlines()[0].startswith(
        "generated a timeline of 2 segments, 70 frames (3.5 s) from models "
    )
    assert "; cleaned up in " in stdout.splitlines()[0]
    document = pygltflib.GLTF2().load(str(tmp_path / "t.glb"))
    assert document.accessors[document.animations[0].samplers[0].input].count == 70


def test_rendered_titles_mark_raw_joints() -> None:
    from mlct.apps.generate_cli import raw_marked

    assert raw_marked("a person kicks", True) == "a person kicks"
    assert raw_marked("a person kicks", False) == "a person kicks (raw, no clean-up)"


def test_cli_no_cleanup_writes_the_raw_joints(tmp_path: Path, pipeline: OnnxPipeline) -> None:
    code, stdout, stderr = run_cli(
        "a person kicks",
        "--seconds",
        "1.5",
        "--nfe",
        "1",
        "--seed",
        "2",
        "--no-cleanup",
        "--out",
        str(tmp_path / "r.npy"),
    )
    assert (code, stderr) == (0, "")
    summary = next(line for line in stdout.splitlines() if line.startswith("generated "))
    assert summary.endswith("; raw joints, no clean-up (--no-cleanup)")
    omega = MANIFEST["controls"]["omega"]["default"]
    expected = pipeline.generate("a person kicks", 1, omega, 1.5, 2).joints
    np.testing.assert_array_equal(np.load(tmp_path / "r.npy"), expected)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--out", "x.npy"], 'give a prompt (e.g. "a person waves"; "" = unconditional) or --timeline FILE'),
        (
            ["walk", "--timeline", "p.txt", "--out", "x.npy"],
            "--timeline takes no prompt: each segment names "
            "its prompt and seconds, and timelines run the ONNX models",
        ),
        (
            ["--timeline", "p.txt", "--seconds", "3", "--out", "x.npy"],
            "--timeline takes no --seconds: each "
            "segment names its prompt and seconds, and timelines run the ONNX models",
        ),
    ],
)
def test_cli_refuses_a_mixed_request(tmp_path: Path, argv: list[str], message: str) -> None:
    code, stdout, stderr = run_cli(*argv)
    assert (code, stdout) == (2, "")
    assert stderr == f"mlct generate: error: {message}\n"


def test_cli_names_a_missing_or_bad_timeline_file(tmp_path: Path) -> None:
    missing = tmp_path / "none.txt"
    code, _, stderr = run_cli("--timeline", str(missing), "--out", str(tmp_path / "x.npy"))
    assert stderr == (
        f"mlct generate: error: --timeline {missing}: no such file; "
        "give a JSON, YAML or `prompt | seconds` text file\n"
    )
    bad = tmp_path / "bad.txt"
    bad.write_text("a person walks | 30\n")
    code, _, stderr = run_cli("--timeline", str(bad), "--out", str(tmp_path / "x.npy"))
    assert (
        stderr == f"mlct generate: error: {bad}: segment 1 ('a person walks'): "
        "seconds must be in [1.0, 9.8], got 30\n"
    )
    assert not (tmp_path / "x.npy").exists()


# ---------------------------------------------------------------------------- the bench's measures
def test_bench_measures_see_a_jump_only_where_there_is_one() -> None:
    from mlct.apps.timeline_bench import join_rows, root_jump, root_step

    walk = walker(60, 0.05)
    assert np.abs(root_jump(walk)).max() == pytest.approx(0.0, abs=1e-12)
    assert root_step(walk)[:-1] == pytest.approx(0.05)  # the step is the speed, not a jump
    speeding = walk.copy()
    speeding[:, :, 2] = (0.001 * np.arange(60) ** 2)[:, None]  # constant acceleration: no jump either
    assert np.abs(root_jump(speeding)).max() == pytest.approx(0.0, abs=1e-12)
    jumped = walk.copy()
    jumped[30:, :, 0] += 0.1  # a 10 cm sideways teleport at frame 30
    assert root_jump(jumped).max() == pytest.approx(0.1, abs=1e-9)
    (row,) = join_rows(jumped, [0, 25], 10, 20.0)
    assert row["root_window"] == pytest.approx(0.1, abs=1e-9) and row["root_within"] == pytest.approx(
        0.0, abs=1e-9
    )
    assert row["jerk_within"] == pytest.approx(0.0, abs=1e-9) and row["jerk_window"] > 0


def test_bench_timeline_cli_writes_its_tables(tmp_path: Path) -> None:
    plan = tmp_path / "plan.txt"
    plan.write_text("a person walks forward | 1.5\na person waves the right hand | 1.2\n")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(
            ["bench", "timeline", "--timeline", str(plan), "--threads", "1", "--out", str(tmp_path / "t")]
        )
    assert (code, err.getvalue()) == (0, "")
    result = json.loads((tmp_path / "t.json").read_text())
    assert result["segments"] == [
        ["a person walks forward", 1.5, 0],
        ["a person waves the right hand", 1.2, 1],
    ]
    assert result["held_out"] == {}  # only the default six are checked against other timelines
    shipped = result["variants"]["velocity 0.75 s, window contacts (shipped)"]
    assert shipped["frames"] == 54 and shipped["window_contacts"] is True
    assert "velocity 1 s, window contacts" in result["variants"]  # 1.2 s still holds a 1 s window
    (row,) = shipped["cleaned"]["joins"]
    assert {"jerk_ratio", "skating_window", "step_window", "root_window"} <= set(row)
    text = (tmp_path / "t.md").read_text()
    first, _, text = text.partition("\n\n")  # the shared header, then the bench's own text
    assert first.startswith("> command `mlct bench timeline --timeline ") and result["header"]["load"] >= 0
    assert text.startswith("# Timeline joins\n\n`mlct bench timeline` on ")
    assert "## Verdict" in text and "| root step, cm | root jump, cm |" in text
