"""The Gradio app, launched in this process on a free port and driven with gradio_client."""

from __future__ import annotations

import html
import os
import re
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pygltflib as gltf
import pytest
from gradio_client import Client
from gradio_client.exceptions import AppError
from test_onnx_pipeline import REAL_MODELS, build_fixture_models

from mlct.apps.gradio_app import MAX_PROMPT_CHARS, RequestFiles, build_app
from mlct.data.bvh import read_bvh_positions
from mlct.data.skeleton import SMPL22
from mlct.inference.onnx_pipeline import OnnxPipeline
from mlct.motion_io import read_npy

FILE_NAME = re.compile(r"^mlct_seed\d+_nfe\d+\.(bvh|glb|npy)$")
# gradio's queue analytics (not our code) trips pandas 3 deprecation warnings on every event
pytestmark = [
    pytest.mark.filterwarnings("ignore:.*no_silent_downcasting"),
    pytest.mark.filterwarnings("ignore:The copy keyword is deprecated"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve(models_dir: Path, files: RequestFiles) -> Iterator[str]:
    demo = build_app(OnnxPipeline(models_dir, threads=1), files=files)
    port = _free_port()
    demo.launch(
        server_name="127.0.0.1", server_port=port, prevent_thread_lock=True, quiet=True, ssr_mode=False
    )
    try:
        yield f"http://127.0.0.1:{port}/"
    finally:
        demo.close()
        files.close()


@pytest.fixture(scope="module")
def request_files() -> RequestFiles:
    return RequestFiles()


@pytest.fixture(scope="module")
def app_url(tmp_path_factory: pytest.TempPathFactory, request_files: RequestFiles) -> Iterator[str]:
    yield from _serve(build_fixture_models(tmp_path_factory.mktemp("models")), request_files)


@pytest.fixture(scope="module")
def client(app_url: str, tmp_path_factory: pytest.TempPathFactory) -> Client:
    return Client(
        app_url, verbose=False, analytics_enabled=False, download_files=tmp_path_factory.mktemp("dl")
    )


def _generate(
    client: Client,
    prompt: str = "a person walks forward",
    nfe: float = 2,
    omega: float = 4.0,
    seconds: float = 3.0,
    seed: float = 0,
    clean: bool = True,
    plan: str = "",
) -> tuple:
    return client.predict(prompt, nfe, omega, seconds, seed, clean, plan, api_name="/generate")


def _check_outputs(outputs: tuple, frames: int, nfe: int) -> np.ndarray:
    preview, (bvh, glb, npy), latency, summary, understood = outputs
    assert understood.startswith("**Understood as")
    assert preview.endswith(".glb") and Path(preview).read_bytes() == Path(glb).read_bytes()
    assert all(FILE_NAME.match(Path(p).name) for p in (bvh, glb, npy))
    joints = read_npy(npy)
    assert joints.shape == (frames, 22, 3)
    positions, names, fps = read_bvh_positions(bvh)
    assert positions.shape[:2] == (frames, len(names)) and fps == pytest.approx(20.0)
    mine = positions[:, [names.index(n) for n in SMPL22.joint_names]]  # the branch joints aside
    np.testing.assert_allclose(mine[:, 0], joints[:, 0], atol=1e-5)  # root is exact
    assert "spine3_to_l_collar" in names  # cleaned: rotation-only, so every joint is exact
    assert np.linalg.norm(mine - joints, axis=-1).max() < 1e-5
    doc = gltf.GLTF2.load_binary(glb)
    assert doc.accessors[doc.animations[0].samplers[0].input].count == frames
    stages = [row[0] for row in latency["data"]]
    assert stages[:2] == ["text encoder", "cluster"] and stages[-4:-1] == ["decoder", "total", "clean-up"]
    assert stages[2:-4] == [f"denoiser step {k + 1}" for k in range(nfe)]
    assert stages[-1].startswith("files") and all(row[1] >= 0 for row in latency["data"])
    assert f"{frames} frames" in summary
    return joints


def test_a_request_returns_valid_files(client: Client) -> None:
    _check_outputs(_generate(client, seconds=3.0, nfe=2), frames=60, nfe=2)
    _check_outputs(_generate(client, seconds=9.8, nfe=8), frames=196, nfe=8)


def test_cleanup_off_returns_the_raw_joints_the_clean_up_turns_into_the_default(client: Client) -> None:
    from mlct.inference.cleanup import cleanup

    raw_out = _generate(client, seconds=2.0, clean=False)
    raw = read_npy(raw_out[1][2])
    assert "clean-up" not in [row[0] for row in raw_out[2]["data"]]
    assert raw_out[3].endswith("Raw joints (clean-up off).")
    cleaned = read_npy(_generate(client, seconds=2.0)[1][2])
    np.testing.assert_allclose(cleaned, cleanup(raw), atol=1e-5)
    assert not np.allclose(cleaned, raw, atol=1e-3)


def test_a_timeline_box_joins_its_segments(client: Client) -> None:
    preview, (bvh, glb, npy), latency, summary, _ = _generate(
        client, prompt="ignored", seconds=9.8, plan="a person walks forward | 1.5\n\na person waves | 2\n"
    )
    assert read_npy(npy).shape == (70, 22, 3)  # 1.5 s + 2 s at 20 fps
    doc = gltf.GLTF2.load_binary(glb)
    assert doc.accessors[doc.animations[0].samplers[0].input].count == 70
    stages = [row[0] for row in latency["data"]]
    assert stages == ["segment 1", "segment 2", "join", "clean-up", "total", "files (BVH, GLB, .npy)"]
    assert "70 frames (3.50 s)" in summary and "A timeline of 2 segments." in summary


@pytest.mark.parametrize(
    ("plan", "message"),
    [
        ("a person walks 3", "Timeline line 1: 'a person walks 3' is not `prompt | seconds`"),
        ("a | 0.5", "Timeline: segment 1 ('a'): seconds must be in [1.0, 9.8], got 0.5"),
        ("a | 9\n" * 7, "the timeline lasts 63 s; at most 60 s"),
    ],
)
def test_bad_timelines_return_the_error_text(client: Client, plan: str, message: str) -> None:
    with pytest.raises(AppError, match=re.escape(html.escape(message, quote=False))):
        _generate(client, plan=plan)


def test_empty_prompt_is_reported_as_unconditional(client: Client) -> None:
    *_, summary, understood = _generate(client, prompt="", seconds=1.0)
    assert "unconditional" in summary and "unconditional" in understood


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"nfe": 9}, "nfe must be an integer from 1 to 8, got 9"),
        ({"nfe": 2.5}, "nfe must be an integer from 1 to 8"),
        ({"omega": 8.5}, "omega must be a number from 0 to 8"),
        ({"seconds": 0.5}, "seconds must be a number from 1 to 9.8"),
        ({"seed": -1}, "seed must be an integer from 0 to 4294967295"),
        ({"seed": 7.5}, "seed must be an integer from 0 to 4294967295, got 7.5"),
        ({"omega": "<b>4</b>"}, "omega must be a number from 0 to 8, got '&lt;b&gt;4&lt;/b&gt;'"),  # escaped
        ({"prompt": "walk and turn " * 60}, "at most 128 are allowed"),
        ({"prompt": "x" * (MAX_PROMPT_CHARS + 1)}, f"at most {MAX_PROMPT_CHARS} are allowed"),
    ],
)
def test_bad_inputs_return_the_error_text(client: Client, overrides: dict, message: str) -> None:
    with pytest.raises(AppError, match=re.escape(message)):
        _generate(client, **overrides)


def test_twenty_concurrent_requests_all_complete(client: Client) -> None:
    jobs = [
        client.submit("a person dances", 1, 4.0, 1.0 + 0.1 * k, k, api_name="/generate") for k in range(20)
    ]
    results = [job.result(timeout=120) for job in jobs]
    for k, outputs in enumerate(results):
        joints = _check_outputs(outputs, frames=20 + 2 * k, nfe=1)
        assert np.all(np.isfinite(joints))
    assert len({Path(r[1][2]).read_bytes() for r in results}) == 20  # 20 seeds, 20 different motions


def test_request_folders_live_under_one_root_and_are_swept(request_files: RequestFiles) -> None:
    old = request_files.new_folder()
    (old / "x.bvh").write_text("x")
    stale = time.time() - request_files.ttl_s - 5
    os.utime(old, (stale, stale))
    fresh = request_files.new_folder()  # each request sweeps folders older than the TTL
    assert not old.exists() and fresh.is_dir() and fresh.parent == request_files.root


def test_closing_removes_the_root() -> None:
    files = RequestFiles()
    files.new_folder()
    files.close()
    assert not files.root.exists()


def test_real_models_serve_a_request(tmp_path: Path) -> None:
    if not (REAL_MODELS / "manifest.json").is_file():
        pytest.skip("public/models has no exported models yet")
    for url in _serve(REAL_MODELS, RequestFiles()):
        real = Client(url, verbose=False, analytics_enabled=False, download_files=tmp_path)
        _check_outputs(_generate(real, seconds=4.0, nfe=2), frames=80, nfe=2)


def test_beside_the_prompt_says_what_the_model_understood(tmp_path: Path) -> None:
    """The handler on the shipped models (no server): the nearest actions and style of each prompt,
    and for a far prompt the notice naming the closest known pair."""
    from mlct.apps.gradio_app import make_handler

    if not (REAL_MODELS / "manifest.json").is_file():
        pytest.skip("public/models has no exported models yet")
    pipeline = OnnxPipeline(REAL_MODELS, threads=1)
    files = RequestFiles()
    try:
        handler = make_handler(pipeline, files)
        *_, understood = handler("a boxer throws fast jabs", 1, 4.0, 1.0, 0)
        u = pipeline.understand(pipeline.embed("a boxer throws fast jabs"))
        lines = understood.splitlines()
        assert lines[0] == "**Understood as**" and u.known
        assert re.fullmatch(rf"- punch `[█░]{{10}}` {u.actions[0][1]:.2f}", lines[2])
        assert len([line for line in lines if line.startswith("- ")]) == 4  # three actions and the style
        assert lines[5].startswith(f"- style: {u.style[0].replace('-', ' ')} ")
        assert "far from" not in understood
        *_, understood = handler("the stock market fell today", 1, 4.0, 1.0, 0)
        far = pipeline.understand(pipeline.embed("the stock market fell today"))
        assert not far.known
        closest = f"{far.action.replace('-', ' ')}, {far.style[0].replace('-', ' ')}"
        assert f"far from everything the model knows (similarity {far.similarity:.2f})" in understood
        assert f"It makes the closest known: **{closest}**" in understood
    finally:
        files.close()
