from __future__ import annotations

import numpy as np

from mlct.data.bvh import bvh_to_joints
from mlct.data.features import (
    canonicalize,
    feature_groups,
    features_to_joints,
    heading_forward,
    joints_to_features,
    mean_std,
)
from mlct.data.skeleton import SMPL22, SMPL22_TPOSE


def test_round_trip_under_1mm_on_real_clips(real_bvh_files):
    for f in real_bvh_files:
        j = canonicalize(bvh_to_joints(f))
        feats = joints_to_features(j)
        assert feats.shape == (len(j) - 1, 263)
        back = features_to_joints(feats)
        assert np.abs(back - j[:-1]).max() < 1e-3, f.name


def test_canonical_frame(real_bvh_files):
    for f in real_bvh_files:
        j = canonicalize(bvh_to_joints(f))
        np.testing.assert_allclose(j[0, 0, [0, 2]], 0, atol=1e-9)  # root at the x/z origin
        feet = j[:, [SMPL22.feet_left[0], SMPL22.feet_left[1], SMPL22.feet_right[0], SMPL22.feet_right[1]], 1]
        assert 0 <= feet.min() < 0.02  # lowest foot on the floor
        fwd = heading_forward(j)[0]
        assert np.degrees(np.arccos(np.clip(fwd @ [0, 0, 1], -1, 1))) < 1e-6  # facing +Z


def _circle_walk(frames: int = 120, radius: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """A rigid T-pose carried along a circle, always facing along the path (a known turning path)."""
    rest = SMPL22.rest_pose(np.full(22, 0.2), SMPL22_TPOSE)
    rest[:, 1] += 1.0 - rest[:, 1].min()
    theta = np.linspace(0, np.pi, frames)  # half a turn to the left
    path = np.stack([radius * (1 - np.cos(theta)), np.zeros(frames), radius * np.sin(theta)], -1)
    out = np.empty((frames, 22, 3))
    for k, th in enumerate(theta):
        c, s = np.cos(th), np.sin(th)  # yaw so that +Z turns onto the path's tangent
        rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        out[k] = rest @ rot.T + path[k]
    return out, path


def test_recover_from_ric_reproduces_a_turning_path():
    joints, path = _circle_walk()
    j = canonicalize(joints)
    back = features_to_joints(joints_to_features(j))
    assert np.abs(back - j[:-1]).max() < 1e-4
    # the recovered root path is the semicircle up to a rigid motion: same pairwise distances
    rec = back[:, 0, [0, 2]]
    true = path[:-1, [0, 2]]
    d_rec = np.linalg.norm(rec[:, None] - rec[None], axis=-1)
    d_true = np.linalg.norm(true[:, None] - true[None], axis=-1)
    assert np.abs(d_rec - d_true).max() < 1e-4
    np.testing.assert_allclose(d_rec[0, -1], d_true[0, -1], atol=1e-4)  # ~2 r across
    # the yaw velocity integrates to about half a turn (the heading is smoothed, so the ends lag)
    total = 2 * joints_to_features(j)[:, 0].sum()
    assert np.pi - 0.6 < abs(total) <= np.pi + 1e-6  # negative: HumanML3D counts a left turn as negative yaw


def test_feature_layout_and_foot_contacts():
    joints, _ = _circle_walk()
    feats = joints_to_features(canonicalize(joints))
    groups = feature_groups(22)
    assert [g.stop - g.start for g in groups] == [1, 2, 1, 63, 126, 66, 4]
    # a rigid body gliding at ~5 cm/frame never has a foot contact
    assert feats[:, -4:].max() == 0
    still = np.repeat(canonicalize(joints)[:1], 10, axis=0)
    assert joints_to_features(still)[:, -4:].min() == 1


def test_mean_std_averages_groups():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((500, 263)) * np.linspace(0.1, 3, 263)
    mean, std = mean_std(x)
    for g in feature_groups(22):
        assert np.allclose(std[g], std[g][0])
    np.testing.assert_allclose(mean, x.mean(0), atol=1e-5)


def test_quaternions_are_w_x_y_z():
    from mlct.data.features import quat_wxyz_to_matrix

    half = np.pi / 4  # 90 degrees about +Y takes +Z to +X
    m = quat_wxyz_to_matrix(np.array([np.cos(half), 0.0, np.sin(half), 0.0]))
    np.testing.assert_allclose(m @ [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(quat_wxyz_to_matrix(np.array([1.0, 0, 0, 0])), np.eye(3))


def test_the_shortest_arc_uses_the_same_quaternions():
    from mlct.motion_io.skeleton_fit import shortest_arc

    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    b = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.6, 0.0, 0.8]])
    r = shortest_arc(a, b)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", r, a), b, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
