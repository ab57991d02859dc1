"""Physical plausibility measures on constructed motions."""

import numpy as np
import pytest

from mlct.eval import physics


def standing(frames: int = 40) -> np.ndarray:
    """A still pose: every joint 1 m up except the four foot joints resting on the floor."""
    joints = np.zeros((frames, 22, 3), dtype=np.float32)
    joints[..., 1] = 1.0
    joints[:, list(physics.GROUND_JOINTS), 1] = 0.0
    return joints


def test_still_pose_has_no_jerk_skating_or_penetration():
    result = physics.plausibility(standing())
    assert result == physics.Plausibility(0.0, 0.0, 0.0, 0.0)


def test_sliding_foot_skates():
    joints = standing()
    joints[:, 10, 0] = np.arange(len(joints)) * 0.05  # 0.05 m per frame = 1 m/s on the floor
    assert physics.skating_ratio(joints) > 0.8


def test_slow_or_lifted_foot_does_not_skate():
    slow = standing()
    slow[:, 10, 0] = np.arange(len(slow)) * 0.01  # 0.2 m/s, under the 0.5 m/s threshold
    lifted = standing()
    lifted[:, 10, 0] = np.arange(len(lifted)) * 0.05
    lifted[:, 10, 1] = 0.2  # swinging foot, 20 cm up
    assert physics.skating_ratio(slow) == 0.0
    assert physics.skating_ratio(lifted) == 0.0


def test_foot_below_floor_penetrates():
    joints = standing(10)
    joints[:5, 11, 1] = -0.03
    depth, ratio = physics.floor_penetration(joints)
    assert depth == pytest.approx(0.015)
    assert ratio == 0.5


def test_constant_velocity_has_zero_jerk_and_cubic_has_known_jerk():
    t = np.arange(30) / physics.FPS
    moving = standing(30).astype(np.float64)
    moving[..., 2] += t[:, None] * 1.5
    assert physics.mean_jerk(moving) == pytest.approx(0.0, abs=1e-6)
    cubic = standing(30).astype(np.float64)
    cubic[..., 0] += t[:, None] ** 3  # x = t^3: jerk 6 m/s^3 on every joint
    assert physics.mean_jerk(cubic) == pytest.approx(6.0, rel=1e-6)


def test_mean_plausibility_weighs_motions_equally():
    joints = standing(10)
    joints[:, 11, 1] = -0.02
    result = physics.mean_plausibility([standing(100), joints])
    assert result.penetration_m == pytest.approx(0.01)
    assert result.penetration_ratio == pytest.approx(0.5)


def test_rejects_wrong_shape():
    with pytest.raises(ValueError, match="T, 22, 3"):
        physics.plausibility(np.zeros((10, 21, 3)))
