"""The motion recogniser (mlct.eval.recogniser) and the pairs bench's arithmetic (mlct.eval.pairs_bench)."""

from __future__ import annotations

import numpy as np
import pytest

from mlct.data.skeleton import SMPL22, SMPL22_TPOSE
from mlct.eval import pairs_bench as P
from mlct.eval.recogniser import Recogniser, fit, headings, motion_descriptor, random_windows

L_WRIST, R_WRIST = SMPL22.index("l_wrist"), SMPL22.index("r_wrist")


def _rest() -> np.ndarray:
    """A T-pose's joints (metres), pelvis at 0.9 m, facing +Z."""
    pos = np.zeros((22, 3))
    for j, p in enumerate(SMPL22.parents):
        if p >= 0:
            pos[j] = pos[p] + 0.15 * np.array(SMPL22_TPOSE[j], float)
    return pos + np.array([0.0, 0.9, 0.0])


def _motion(kind: str, frames: int = 80, rng: np.random.Generator | None = None) -> np.ndarray:
    """Toy motions: 'walk' moves the root forward; 'wave-left' / 'wave-right' swing one wrist up
    and down at 2 Hz on the spot."""
    rng = rng or np.random.default_rng(0)
    t = np.arange(frames) / 20.0
    j = np.repeat(_rest()[None], frames, 0) + rng.normal(0, 0.002, (frames, 22, 3))
    if kind == "walk":
        j[:, :, 2] += 1.2 * t[:, None]
    else:
        w = L_WRIST if kind == "wave-left" else R_WRIST
        j[:, w, 1] += 0.15 * np.sin(2 * np.pi * 2 * t) + 0.3
    return j


def _turn(j: np.ndarray, angle: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    x, z = j[..., 0], j[..., 2]
    out = j.copy()
    out[..., 0], out[..., 2] = c * x + s * z + shift[0], -s * x + c * z + shift[1]
    return out


def test_descriptor_is_the_same_wherever_and_whichever_way_the_motion_goes():
    j = _motion("wave-left")
    moved = _turn(j, 1.1, (3.0, -2.0))
    np.testing.assert_allclose(motion_descriptor(moved), motion_descriptor(j), atol=1e-4)
    assert abs(float(headings(j).mean())) < 0.05  # a T-pose facing +Z has heading 0
    # left and right are the body's own: the mirror-image wave differs
    assert np.abs(motion_descriptor(_motion("wave-right")) - motion_descriptor(j)).max() > 0.05


def test_descriptor_refuses_other_shapes_in_one_line():
    with pytest.raises(ValueError, match=r"reads \(T >= 2, 22, 3\) joints, got shape \(10, 21, 3\)"):
        motion_descriptor(np.zeros((10, 21, 3)))


def test_random_windows_are_long_enough_and_inside_the_motion():
    rng = np.random.default_rng(0)
    motions = [np.arange(n * 66, dtype=float).reshape(n, 22, 3) for n in (40, 120)]
    win, labels = random_windows(motions, ["a", "b"], rng, 20)
    assert labels == ["a"] * 20 + ["b"] * 20
    for w, m in zip(win, [motions[0]] * 20 + [motions[1]] * 20, strict=True):
        assert max(30, len(m) // 2) <= len(w) <= len(m)
        start = int(w[0, 0, 0]) // 66
        np.testing.assert_array_equal(w, m[start : start + len(w)])


@pytest.fixture(scope="module")
def toy_recogniser() -> Recogniser:
    rng = np.random.default_rng(1)
    kinds = ["walk", "wave-left", "wave-right"] * 8
    motions = [_motion(k, int(rng.integers(50, 100)), rng) for k in kinds]
    styles = ["normal" if i % 2 else "tired" for i in range(len(kinds))]
    return fit(motions, kinds, styles, seed=0, kind="extra-trees")


def test_fitted_recogniser_tells_the_actions_apart_even_the_hand(toy_recogniser):
    rng = np.random.default_rng(7)
    kinds = ["walk", "wave-left", "wave-right"] * 3
    got, styles = toy_recogniser.predict([_motion(k, 70, rng) for k in kinds])
    assert list(got) == kinds
    assert set(styles) <= {"normal", "tired"}
    assert toy_recogniser.actions == ["walk", "wave-left", "wave-right"]


def test_recogniser_file_round_trip_and_damage(toy_recogniser, tmp_path):
    path = tmp_path / "rec.pkl"
    toy_recogniser.save(path)
    again = Recogniser.load(path)
    probe = [_motion("wave-right"), _motion("walk")]
    assert list(again.predict(probe)[0]) == list(toy_recogniser.predict(probe)[0])
    blob = bytearray(path.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    path.write_bytes(bytes(blob))
    with pytest.raises(ValueError, match="does not match rec.sha256 .damaged.: fit it again"):
        Recogniser.load(path)
    with pytest.raises(FileNotFoundError, match="missing: fit it with `mlct bench recogniser`"):
        Recogniser.load(tmp_path / "none.pkl")


def test_wilson_interval_matches_the_formula():
    lo, hi = P.wilson(8, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)
    assert P.wilson(0, 0) == (0.0, 1.0)


def test_summary_counts_pairs_actions_the_common_set_and_what_misses_became():
    pairs = [("walk", "normal"), ("walk", "tired"), ("kick", "normal")]
    got = [["walk"] * 4, ["walk", "walk", "run", "walk"], ["punch"] * 3 + ["kick"]]
    s = P.summarise(pairs, got, {"walk": 200, "kick": 1}, common_clips=10)
    assert s["pairs"]["walk/tired"]["share"] == 0.75
    assert s["actions"]["walk"]["share"] == 7 / 8
    assert s["actions"]["kick"] == s["actions"]["kick"] | {"share": 0.25, "recognised_instead": {"punch": 3}}
    assert s["overall"]["share"] == 8 / 12 and s["overall"]["n"] == 12
    assert s["common"]["share"] == 7 / 8 and s["common"]["worst_action"] == "walk"
    lo, hi = s["overall"]["ci"]
    assert lo <= 8 / 12 <= hi


def test_settings_are_the_two_sweeps_each_once_and_variety_is_zero_for_equal_seeds():
    cfg = P.PairsBenchConfig(nfes=(1, 2, 4), omegas=(0.0, 4.0), nfe=2, omega=4.0)
    assert P.settings_of(cfg) == [(1, 4.0), (2, 4.0), (4, 4.0), (2, 0.0)]
    same = np.ones((3, 5, 4, 8))
    assert P.latent_variety(same) == 0.0
    two = np.stack([np.zeros((5, 4, 8)), np.ones((5, 4, 8))])
    assert P.latent_variety(two) == pytest.approx(1.0)


def test_rare_actions_get_more_windows_and_single_clips_are_held_out_by_window():
    from mlct.eval.recogniser import windows_per_motion
    from mlct.eval.recogniser_bench import RealMotions, holdout_groups

    assert windows_per_motion(["kick"] * 4 + ["walk"] * 400, 300) == [60] * 4 + [2] * 400
    assert windows_per_motion(["call"] * 12, 300) == [25] * 12
    z = np.zeros((30, 22, 3))
    real = RealMotions(
        [z] * 7,
        ["kick", "kick", "kick", "kick", "call", "call", "walk"],
        ["normal"] * 7,
        ["k1", "k1", "k1", "k1", "c1", "c2", "w1"],
        [0, 0, 1, 1, 0, 0, 0],  # a window and its mirror share an index
    )
    assert holdout_groups(real, ["kick", "call"]) == [[4], [5], [0, 1], [2, 3]]


def test_a_bye_recognised_as_a_one_hand_wave_performs_it_but_not_the_reverse():
    from mlct.eval.recogniser import performs

    assert performs("bye", "wave-right-hand") and performs("bye", "bye") and performs("dash", "run")
    assert not performs("wave-right-hand", "bye") and not performs("run", "dash")
    assert not performs("bye", "wave-both-hands")
