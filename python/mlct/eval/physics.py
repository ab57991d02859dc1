"""Physical plausibility of joint trajectories (pure numpy).

Input: joints (T, 22, 3) in metres, SMPL joint order, Y up, floor at y = 0, 20 fps (the contract's
motion format). Three measures, applied alike to real and generated motions:
- foot skating ratio: the definition of Guided Motion Diffusion (Karunratanakul et al. 2023), used
  by OmniControl/MaskControl: a frame skates when a foot joint (l_foot, r_foot) is within 5 cm of
  the floor in two adjacent frames while its horizontal speed, both instantaneous and averaged over
  a centred 5-frame window, exceeds 0.5 m/s.
- floor penetration: depth of the lowest foot joint below the floor, mean over frames, plus the
  fraction of frames where any foot joint is below it (PhysDiff's "Penetrate", on joints not mesh).
- jitter: mean norm of the third finite difference of positions (jerk, m/s^3) over joints and frames.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mlct.data.skeleton import FPS

# SMPL order: 7 l_ankle, 8 r_ankle, 10 l_foot, 11 r_foot.
FOOT_JOINTS = (10, 11)
GROUND_JOINTS = (7, 8, 10, 11)
SKATE_HEIGHT_M = 0.05
SKATE_SPEED_M_S = 0.5
SKATE_WINDOW = 5  # frames, centred moving average (odd)


@dataclass(frozen=True)
class Plausibility:
    skating_ratio: float  # fraction of frame transitions with a skating foot
    penetration_m: float  # mean depth of the lowest foot joint below y = 0
    penetration_ratio: float  # fraction of frames with a foot joint below y = 0
    jerk_m_s3: float  # mean |d^3 x / dt^3| over joints and frames

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _check(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (22, 3):
        raise ValueError(f"expected joints (T, 22, 3), got {joints.shape}")
    return joints


def _centred_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Moving average along the last axis with zero padding (scipy uniform_filter1d, mode='constant')."""
    kernel = np.ones(window) / window
    return np.apply_along_axis(lambda row: np.convolve(row, kernel, mode="same"), -1, values)


def skating_ratio(joints: np.ndarray, fps: float = float(FPS)) -> float:
    joints = _check(joints)
    if len(joints) < 2:
        return 0.0
    feet = joints[:, FOOT_JOINTS].transpose(1, 0, 2)  # (2, T, 3)
    speed = np.linalg.norm(np.diff(feet[..., [0, 2]], axis=1), axis=-1) * fps  # (2, T-1) m/s
    average_speed = _centred_mean(speed, SKATE_WINDOW)
    low = feet[..., 1] < SKATE_HEIGHT_M  # (2, T)
    contact = low[:, :-1] & low[:, 1:]
    skating = contact & (speed > SKATE_SPEED_M_S) & (average_speed > SKATE_SPEED_M_S)
    return float(skating.any(0).mean())


def floor_penetration(joints: np.ndarray) -> tuple[float, float]:
    """(mean depth in metres, fraction of frames) of foot joints below the floor."""
    lowest = _check(joints)[:, GROUND_JOINTS, 1].min(1)  # (T,)
    depth = np.maximum(-lowest, 0.0)
    return float(depth.mean()), float((depth > 0).mean())


def mean_jerk(joints: np.ndarray, fps: float = float(FPS)) -> float:
    joints = _check(joints)
    if len(joints) < 4:
        return 0.0
    jerk = np.diff(joints, n=3, axis=0) * fps**3  # (T-3, 22, 3)
    return float(np.linalg.norm(jerk, axis=-1).mean())


def plausibility(joints: np.ndarray, fps: float = float(FPS)) -> Plausibility:
    depth, ratio = floor_penetration(joints)
    return Plausibility(skating_ratio(joints, fps), depth, ratio, mean_jerk(joints, fps))


def mean_plausibility(motions: list[np.ndarray], fps: float = float(FPS)) -> Plausibility:
    """Per-motion measures averaged over motions (each motion weighs the same, whatever its length)."""
    if not motions:
        raise ValueError("mean_plausibility needs at least one motion")
    rows = np.array([list(plausibility(m, fps).as_dict().values()) for m in motions])
    return Plausibility(*(float(v) for v in rows.mean(0)))
