"""mlct.inference.cleanup: the guarantees (fitted skeleton, floor, planted feet), the IK, jitter removal that
keeps the action, edge cases, and the shared vectors that web/src/motion/cleanup.ts replays."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mlct.inference import cleanup as C

VECTORS = Path(__file__).resolve().parents[1] / "vectors" / "cleanup.json"
FPS = 20.0


def rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def standing_pose() -> np.ndarray:
    """(22, 3) a person standing with bent knees: ankles 8 cm up, toes 2 cm up."""
    p = np.zeros((22, 3))
    p[0] = (0.0, 0.80, 0.0)
    for side, x in ((0, 0.07), (1, -0.07)):
        hip, knee, ankle, toe = C.LEGS[side]
        p[hip] = (x, 0.80, 0.0)
        p[knee] = (x, 0.44, 0.20)
        p[ankle] = (x, 0.08, 0.0)
        p[toe] = (x, 0.02, 0.12)
    spine = {3: 0.95, 6: 1.05, 9: 1.15, 12: 1.35, 15: 1.45}
    for j, y in spine.items():
        p[j] = (0.0, y, 0.0)
    for x, collar, shoulder, elbow, wrist in ((1, 13, 16, 18, 20), (-1, 14, 17, 19, 21)):
        p[collar] = (0.08 * x, 1.30, 0.0)
        p[shoulder] = (0.18 * x, 1.30, 0.0)
        p[elbow] = (0.18 * x, 1.03, 0.0)
        p[wrist] = (0.18 * x, 0.78, 0.0)
    return p


def arm_swing(frames: int, hz: float = 1.5, amplitude: float = 0.6) -> np.ndarray:
    """(T, 22, 3) standing still, the right arm swinging about the shoulder: already clean."""
    pose = standing_pose()
    out = np.repeat(pose[None], frames, axis=0)
    shoulder = pose[17]
    for t in range(frames):
        r = rot_x(amplitude * np.sin(2 * np.pi * hz * t / FPS))
        for j in (19, 21):
            out[t, j] = shoulder + r @ (pose[j] - shoulder)
    return out


def sliding_stance(frames: int = 40, speed: float = 0.1) -> np.ndarray:
    """(T, 22, 3) the standing pose gliding along +x: both feet slide at `speed` m/s."""
    drift = np.arange(frames)[:, None] * np.array([speed / FPS, 0.0, 0.0])
    return standing_pose()[None] + drift[:, None, :]


def bone_spread(joints: np.ndarray) -> np.ndarray:
    lengths = np.linalg.norm(joints[:, 1:] - joints[:, list(C.PARENTS[1:])], axis=-1)
    return lengths.max(0) - lengths.min(0)


def load_vector() -> dict:
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def vector_case(name: str) -> np.ndarray:
    case = next(c for c in load_vector()["cases"] if c["name"] == name)
    return np.asarray(case["joints"], dtype=np.float64).reshape(case["frames"], 22, 3)


# ---------------------------------------------------------------- guarantees
@pytest.mark.parametrize("name", ["walk", "run", "wave", "kick"])
def test_generated_motions_get_constant_bones_and_no_joint_below_the_floor(name: str) -> None:
    raw = vector_case(name)
    out = C.cleanup(raw)
    assert bone_spread(raw).max() > 0.005  # the decoder's bones do change length
    assert bone_spread(out).max() < 1e-9
    assert out[..., 1].min() >= 0.0


def test_kick_goes_below_the_floor_before_and_not_after() -> None:
    raw = vector_case("kick")
    assert raw[..., 1].min() < -0.005
    assert C.cleanup(raw)[..., 1].min() == 0.0


def test_lift_is_smooth_and_enough() -> None:
    need = np.zeros(30)
    need[15] = 0.02  # one frame 2 cm under the floor
    joints = np.repeat(standing_pose()[None], 30, axis=0)
    joints[:, :, 1] -= 0.08 + need[:, None]  # ankles on the floor, frame 15 below it
    up = C.floor_lift(joints)
    lowest = joints[:, :, 1].min(1)
    assert np.all(lowest + up >= -1e-15)
    assert np.abs(np.diff(up)).max() <= 0.02 / (2 * C.DEFAULT.lift_window + 1) + 1e-12  # no pop


def test_a_sliding_stance_is_planted() -> None:
    raw = sliding_stance()
    out, contacts = C.cleanup_with_contacts(raw)
    assert contacts.all()  # a plain velocity threshold (HumanML3D's 0.002 m^2/frame) also holds here
    for _, _, ankle, toe in C.LEGS:
        assert np.linalg.norm(out[:, ankle, [0, 2]] - out[0, ankle, [0, 2]], axis=-1).max() < 1e-3
        assert np.linalg.norm(out[:, toe, [0, 2]] - out[0, toe, [0, 2]], axis=-1).max() < 1e-3
    # the body glided over feet that never stepped: it is held over them, its pose kept
    assert np.abs(out[:, 0, [0, 2]] - out[0, 0, [0, 2]]).max() < 1e-12
    np.testing.assert_allclose(out - out[:, :1], raw - raw[:, :1], atol=1e-9)


def walker(frames: int = 40, body_speed: float = 0.6) -> np.ndarray:
    """(T, 22, 3) the standing pose carried along +x at body_speed m/s while its left foot is
    planted for frames 5-29 (it slides at the body's speed, as a generated stance foot that the
    body outruns) and its right foot is lifted 30 cm (swing)."""
    out = sliding_stance(frames, body_speed)
    hip, knee, ankle, toe = C.LEGS[1]
    out[:, [knee, ankle, toe], 1] += 0.30
    left = C.LEGS[0]
    out[:5, list(left[1:]), 1] += 0.30
    out[30:, list(left[1:]), 1] += 0.30
    return out


def test_following_moves_the_body_back_by_the_stance_slide_and_keeps_the_pose() -> None:
    raw = walker()
    out = C.follow_feet(raw)
    np.testing.assert_allclose(out - out[:, :1], raw - raw[:, :1], atol=1e-12)  # the pose, every frame
    np.testing.assert_array_equal(out[:, :, 1], raw[:, :, 1])
    offsets = C.follow_offsets(raw)
    step = 0.6 / FPS
    # inside the stance, away from the smoothing's reach, the body stands still ...
    travel = out[10:25, 0, 0] - out[10, 0, 0]
    assert np.abs(travel).max() < 1e-12
    # ... and over the whole stance it is held back by what the foot slid (24 steps)
    assert offsets[-1, 0] == pytest.approx(-24 * step, abs=1e-12)
    assert np.abs(offsets[:, 1]).max() == 0.0
    # the move is spread over the box (2 * 2 + 1 frames), never a jump
    assert np.abs(np.diff(offsets[:, 0])).max() <= step + 1e-12


def test_following_is_off_with_share_zero_and_leaves_swing_motion_alone() -> None:
    from dataclasses import replace

    raw = walker()
    np.testing.assert_array_equal(C.follow_feet(raw, replace(C.DEFAULT, follow_share=0.0)), raw)
    airborne = raw + np.array([0.0, 1.0, 0.0])
    np.testing.assert_array_equal(C.follow_offsets(airborne), np.zeros((len(raw), 2)))
    np.testing.assert_array_equal(C.follow_offsets(raw[:1]), np.zeros((1, 2)))


def test_a_fast_sliding_foot_is_still_planted() -> None:
    """At 0.75 m/s a stance foot skates by the skating ratio's rule (> 0.5 m/s) and is near the
    edge of HumanML3D's velocity rule (0.002 m^2 per frame, 0.89 m/s); height decides here."""
    raw = sliding_stance(frames=12, speed=0.75)
    _, contacts = C.cleanup_with_contacts(raw)
    assert contacts.all()


def test_an_airborne_motion_has_no_contact_and_stays_up() -> None:
    raw = sliding_stance() + np.array([0.0, 1.0, 0.0])
    out, contacts = C.cleanup_with_contacts(raw)
    assert not contacts.any()
    np.testing.assert_allclose(out, raw, atol=1e-12)


def test_an_already_clean_motion_changes_little() -> None:
    raw = arm_swing(60)
    out = C.cleanup(raw)
    assert np.abs(out - raw).max() < 1e-3


# ---------------------------------------------------------------- jitter
def test_jitter_is_removed_and_the_swing_kept() -> None:
    from mlct.eval.physics import mean_jerk

    clean = arm_swing(80)
    rng = np.random.default_rng(0)
    noisy = clean + rng.normal(0.0, 0.004, clean.shape)  # 4 mm per joint and frame
    out = C.remove_jitter(noisy)
    assert mean_jerk(noisy) > 10 * mean_jerk(clean)
    assert mean_jerk(out) < 0.4 * mean_jerk(noisy)
    # white noise below ~5 Hz looks like motion and stays: about 70% of its RMS, the rest goes
    assert np.sqrt(np.mean((out - clean) ** 2)) < 0.75 * np.sqrt(np.mean((noisy - clean) ** 2))
    wrist_z = out[:, 21, 2]
    assert np.ptp(wrist_z) == pytest.approx(np.ptp(clean[:, 21, 2]), rel=0.02)  # the swing stays


def test_savgol_passes_cubics_ends_included_and_matches_scipy() -> None:
    from scipy.signal import savgol_filter

    t = np.arange(20, dtype=np.float64)
    cubic = (1e-3 * (t - 7) ** 3 - 0.02 * t + 1.0)[:, None, None] * np.ones((1, 2, 3))
    np.testing.assert_allclose(C.savgol(cubic), cubic, atol=1e-12)
    noise = np.random.default_rng(1).normal(size=(30, 22, 3))
    np.testing.assert_allclose(C.savgol(noise), savgol_filter(noise, 5, 3, axis=0, mode="interp"), atol=1e-12)
    np.testing.assert_array_equal(C.savgol(noise[:4]), noise[:4])  # shorter than the window


# ---------------------------------------------------------------- IK
def test_ik_reaches_a_reachable_target_exactly() -> None:
    hip, knee, ankle = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.55, 0.05]), np.array([0.0, 0.1, 0.0])
    target = np.array([0.1, 0.2, 0.2])
    k, a = C.two_bone_ik(hip, knee, ankle, target, np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(a, target, atol=1e-12)
    assert np.linalg.norm(k - hip) == pytest.approx(np.linalg.norm(knee - hip), abs=1e-12)
    assert np.linalg.norm(a - k) == pytest.approx(np.linalg.norm(ankle - knee), abs=1e-12)
    # the knee stays in its bend plane (hip, target, old knee), on the old knee's side
    normal = np.cross(target - hip, knee - hip)
    assert abs(np.dot(k - hip, normal)) < 1e-12
    side = np.cross(target - hip, normal)
    assert np.dot(k - hip, side) * np.dot(knee - hip, side) > 0


def test_ik_extends_fully_towards_a_far_target() -> None:
    hip, knee, ankle = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.55, 0.05]), np.array([0.0, 0.1, 0.0])
    reach = np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee)
    k, a = C.two_bone_ik(hip, knee, ankle, np.array([0.0, -2.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(a, hip - np.array([0.0, reach, 0.0]), atol=1e-12)
    np.testing.assert_allclose(k, hip - np.array([0.0, np.linalg.norm(knee - hip), 0.0]), atol=1e-12)


def test_ik_bends_a_straight_leg_forward() -> None:
    hip, knee, ankle = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.55, 0.0]), np.array([0.0, 0.1, 0.0])
    k, a = C.two_bone_ik(hip, knee, ankle, np.array([0.0, 0.3, 0.0]), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(a, [0.0, 0.3, 0.0], atol=1e-12)
    assert k[2] > 0.1 and abs(k[0]) < 1e-12  # +Z is forward when the left is +X


def test_soft_reach_leaves_the_original_pose_alone() -> None:
    hip, ankle = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.25, 0.0])
    assert np.array_equal(C.soft_reach(hip, ankle, ankle, 0.8, 0.05), ankle)
    far = C.soft_reach(hip, ankle, np.array([0.0, -1.0, 0.0]), 0.8, 0.05)
    assert 0.75 < np.linalg.norm(far - hip) < 0.8


# ---------------------------------------------------------------- edges and errors
def test_one_frame() -> None:
    raw = standing_pose()[None] - np.array([0.0, 0.1, 0.0])
    out = C.cleanup(raw)
    assert out.shape == (1, 22, 3)
    assert out[..., 1].min() == pytest.approx(0.0, abs=1e-15)


def test_bad_joints_are_refused_in_one_line() -> None:
    with pytest.raises(ValueError, match=r"^clean-up wants joints \(T>=1, 22, 3\), got \(5, 21, 3\)$"):
        C.cleanup(np.zeros((5, 21, 3)))
    with pytest.raises(ValueError, match=r"^clean-up wants joints \(T>=1, 22, 3\), got \(0, 22, 3\)$"):
        C.cleanup(np.zeros((0, 22, 3)))
    bad = sliding_stance()
    bad[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="^clean-up: the joints hold NaN or infinite values$"):
        C.cleanup(bad)


def test_cleanup_is_deterministic_and_leaves_its_input() -> None:
    raw = vector_case("run")
    copy = raw.copy()
    assert np.array_equal(C.cleanup(raw), C.cleanup(raw))
    assert np.array_equal(raw, copy)


# ---------------------------------------------------------------- shared vectors
def test_vectors_hold_the_current_algorithm() -> None:
    vector = load_vector()
    assert vector["config"] == json.loads(json.dumps(C.DEFAULT.as_dict()))
    assert [c["name"] for c in vector["cases"]] == [
        "walk", "run", "wave", "kick", "one_frame", "in_air", "both_planted",
    ]
    for case in vector["cases"]:
        joints = np.asarray(case["joints"]).reshape(case["frames"], 22, 3)
        cleaned, contacts = C.cleanup_with_contacts(joints)
        expected = np.asarray(case["cleaned"]).reshape(cleaned.shape)
        assert np.abs(cleaned - expected).max() < 1e-8, case["name"]
        assert contacts.T.astype(int).tolist() == case["contacts"], case["name"]


def test_vector_edge_cases_are_built_from_the_generated_motions() -> None:
    walk = vector_case("walk")
    np.testing.assert_array_equal(vector_case("one_frame"), walk[:1])
    np.testing.assert_allclose(vector_case("in_air"), walk + np.array([0.0, 1.0, 0.0]), atol=1e-5)
    cases = {c["name"]: c for c in load_vector()["cases"]}
    assert cases["in_air"]["contacts"] == [[0] * 60, [0] * 60]
    assert cases["both_planted"]["contacts"] == [[1] * 24, [1] * 24]


# ---------------------------------------------------------------- the physics bench's measures
def test_bench_measures_bone_spread_and_swings() -> None:
    from mlct.eval.physics_bench import bone_spread_mm, wrist_swings

    raw = arm_swing(80)  # 4 s at 1.5 Hz: six swings, and the wrist rises at both ends of each
    assert wrist_swings(raw) == 12
    assert wrist_swings(C.cleanup(raw)) == 12
    stretched = raw.copy()
    stretched[40, 21] += (stretched[40, 21] - stretched[40, 19]) * 0.1  # forearm 10% longer once
    spread = bone_spread_mm(stretched)
    assert spread[21 - 1] == pytest.approx(0.1 * np.linalg.norm(raw[0, 21] - raw[0, 19]) * 1e3)
    assert np.delete(spread, 21 - 1).max() < 1e-9


def test_bench_targets_compare_cleaned_generated_motion_with_real() -> None:
    from mlct.eval.physics_bench import targets

    def summary(skating: float, depth: float, share: float, jerk: float, spread: float) -> dict:
        return {"skating_ratio": skating, "penetration_m": depth, "penetration_ratio": share,
                "jerk_m_s3": jerk, "bone_spread_mm_max": spread}

    payload = {
        "sets": {"real": {"raw": summary(0.1, 0.0, 0.0, 60.0, 0.0)},
                 "generated": {"cleaned": summary(0.13, 0.0005, 0.01, 70.0, 0.5)}},
        "quality": {"status": "ok", "relative_change": {"fid": 0.2, "r_precision_top1": -0.01,
                                                        "r_precision_top3": 0.0}},
        "browser_timing": {"chromium": {"warm": {"median_ms": 1.5},
                                        "after_warm_up": {"first_call_ms": [2.5]}}},
    }
    met = {t["target"].split(" ")[0]: t["met"] for t in targets(payload)}
    assert met == {"skating": False, "penetration": True, "jerk": True, "every": True, "fid": False,
                   "r_precision_top1": True, "r_precision_top3": True, "browser": False}
    browser = [t for t in targets(payload) if t["target"].startswith("browser")]
    assert [(t["value"], t["met"]) for t in browser] == [(1.5, True), (2.5, False)]  # warm; a page's first
    # quality is one-sided: a clean-up that lowers FID meets it, one that drops R-precision 6% does not
    payload["quality"]["relative_change"] = {"fid": -0.08, "r_precision_top1": -0.06,
                                             "r_precision_top3": 0.07}
    met = {t["target"].split(" ")[0]: (t["met"], t["value"]) for t in targets(payload)}
    assert met["fid"] == (True, -0.08)
    assert met["r_precision_top1"] == (False, 0.06)
    assert met["r_precision_top3"] == (True, -0.07)
