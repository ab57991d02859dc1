"""Contact-aware clean-up of generated joints (pure numpy, float64, deterministic).

Input and output: joints (T, 22, 3) in metres, SMPL order, Y up, floor at y = 0 (the contract's
motion format). Steps, in order (docs/CLEANUP.md says why each is there and how it was measured):
1. jitter: each joint's band above ~5 Hz (the residual of a Savitzky-Golay fit, window 5, cubic)
   is scaled down to the level real motion has for that joint; slower content, where waves,
   punches and steps live, passes untouched.
2. fitted skeleton: every bone takes its median length over the motion; joints are re-placed
   along their parent->joint direction, so the motion is expressible by rotations alone.
3. lift: the body is raised per frame so no joint is below the floor, the lift smoothed so it
   does not pop.
4. following the feet: contacts are detected from the joints (height above the floor and above
   the foot's own stance height, with hysteresis, a loose speed bound and a minimum length); the
   whole body is moved in the floor plane against the stance feet's slide (smoothed), so the path
   follows the steps and the legs keep their pose.
5. planting: on the followed motion, while in contact the ankle is held where the contact began
   by two-bone leg IK, blended in and out (what following left of the slide).
6. bone lengths re-imposed and the lift applied once more, so the guarantees hold at the end.

web/src/motion/cleanup.ts is the TypeScript twin; tests/vectors/cleanup.json holds both to 1e-6 m.
`python -m mlct_export.make_vectors` (and `mlct export`) rewrites the vectors from the shipped models.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

# SMPL22 (mlct.data.skeleton); repeated here so the algorithm needs numpy only, as its TS twin.
PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
LEGS = ((1, 4, 7, 10), (2, 5, 8, 11))  # (hip, knee, ankle, toe), left then right
HIPS = (1, 2)  # l_hip, r_hip: the body's left axis, for a leg with no bend to keep
NUM_JOINTS = len(PARENTS)
UP = np.array([0.0, 1.0, 0.0])

# Savitzky-Golay, window 5, cubic (Savitzky & Golay 1964): the least-squares cubic through 5 frames
# evaluated at the centre (last row) and, for the first two frames, at frames 0 and 1 of the first
# window (scipy's mode="interp"); the last two frames use those rows on the time-reversed window.
SAVGOL = np.array(
    [
        [69.0, 4.0, -6.0, 4.0, -1.0],
        [4.0, 54.0, 24.0, -16.0, 4.0],
        [-6.0, 24.0, 34.0, 24.0, -6.0],
    ]
) / 70.0


@dataclass(frozen=True)
class CleanupConfig:
    fps: float = 20.0
    # per joint, the median over real training motions of the RMS (m) of the band above the
    # Savitzky-Golay fit, left and right averaged (`mlct bench physics` measures it again)
    jitter_rms_m: tuple[float, ...] = (
        0.000096, 0.000107, 0.000107, 0.000093, 0.000204, 0.000204, 0.000102, 0.000051,
        0.000051, 0.000112, 0.000035, 0.000035, 0.000113, 0.000113, 0.000113, 0.000113,
        0.000124, 0.000124, 0.000326, 0.000326, 0.000490, 0.000490,
    )
    lift_window: int = 4  # frames each side: the lift is a running max then a box average
    stance_percentile: float = 10.0  # the foot's stance ankle height: this percentile of its heights
    stance_max_m: float = 0.12  # no stance higher than this (a motion in the air has none)
    enter_height_m: float = 0.025  # above the stance height, to start a contact
    exit_height_m: float = 0.05  # above the stance height, to end one (hysteresis)
    enter_speed_m_s: float = 0.8  # horizontal ankle speed to start a contact
    exit_speed_m_s: float = 1.2  # and to end one
    min_contact_frames: int = 3
    blend_frames: int = 3  # frames of blend in before and out after a contact
    soft_reach_m: float = 0.05  # a planted leg straightens smoothly over its last 5 cm of reach
    follow_share: float = 1.0  # share of the stance feet's slide the whole body moves back by
    follow_window: int = 2  # frames each side: the box average of that per-frame move (no jerk)

    def as_dict(self) -> dict:
        return asdict(self)


DEFAULT = CleanupConfig()


# ---------------------------------------------------------------- 1. jitter
def savgol(x: np.ndarray, rows: np.ndarray = SAVGOL) -> np.ndarray:
    """Savitzky-Golay (cubic) along axis 0: cubic motion passes unchanged, ends included.
    Motions shorter than the window are returned as they are."""
    t = len(x)
    half = len(rows) - 1
    if t < rows.shape[1]:
        return x.copy()
    out = np.zeros_like(x)
    for k, c in enumerate(rows[half]):
        out[half : t - half] += c * x[k : k + t - 2 * half]
    for row in range(half):
        head, tail = np.zeros_like(x[0]), np.zeros_like(x[0])
        for k, c in enumerate(rows[row]):
            head += c * x[k]
            tail += c * x[t - 1 - k]
        out[row], out[t - 1 - row] = head, tail
    return out


def remove_jitter(joints: np.ndarray, config: CleanupConfig = DEFAULT) -> np.ndarray:
    smooth = savgol(joints)
    high = joints - smooth
    rms = np.sqrt(np.mean(high**2, axis=(0, 2)))  # (J,)
    reference = np.asarray(config.jitter_rms_m, dtype=np.float64)
    keep = np.where(rms > reference, reference / np.where(rms > 0, rms, 1.0), 1.0)
    return smooth + keep[None, :, None] * high


# ---------------------------------------------------------------- 2. fitted skeleton
def bone_lengths(joints: np.ndarray) -> np.ndarray:
    """(J,) median length of each joint's bone over the motion (root: 0)."""
    lengths = np.zeros(NUM_JOINTS)
    for j, p in enumerate(PARENTS):
        if p >= 0:
            lengths[j] = float(np.median(np.linalg.norm(joints[:, j] - joints[:, p], axis=-1)))
    return lengths


def impose_lengths(joints: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Each joint re-placed at its bone's length along its parent->joint direction (parents first).
    A bone of zero length keeps its joint on the parent."""
    out = joints.copy()
    for j, p in enumerate(PARENTS):
        if p < 0:
            continue
        bone = joints[:, j] - joints[:, p]
        norm = np.linalg.norm(bone, axis=-1, keepdims=True)
        unit = np.where(norm > 0, bone / np.where(norm > 0, norm, 1.0), 0.0)
        out[:, j] = out[:, p] + lengths[j] * unit
    return out


# ---------------------------------------------------------------- 3. lift
def _window_max(x: np.ndarray, w: int) -> np.ndarray:
    t = len(x)
    return np.array([x[max(0, i - w) : min(t, i + w + 1)].max() for i in range(t)])


def _window_mean(x: np.ndarray, w: int) -> np.ndarray:
    t = len(x)
    return np.array([x[max(0, i - w) : min(t, i + w + 1)].mean() for i in range(t)])


def floor_lift(joints: np.ndarray, config: CleanupConfig = DEFAULT) -> np.ndarray:
    """(T,) metres to raise each frame: the box average of a running max of the needed lift, both
    over the same window, so every frame gets at least what it needs and the lift has no steps."""
    need = np.maximum(-joints[:, :, 1].min(axis=1), 0.0)
    if not need.any():
        return need
    return _window_mean(_window_max(need, config.lift_window), config.lift_window)


def lift(joints: np.ndarray, config: CleanupConfig = DEFAULT) -> np.ndarray:
    out = joints.copy()
    # after the lift only rounding (y + -y = -1e-17) leaves a joint below the floor: set it on it
    out[:, :, 1] = np.maximum(out[:, :, 1] + floor_lift(joints, config)[:, None], 0.0)
    return out


# ---------------------------------------------------------------- 4. contacts and planting
def horizontal_speed(track: np.ndarray, fps: float) -> np.ndarray:
    """(T,) m/s of a (T, 3) track in the floor plane: central differences, one-sided at the ends."""
    t = len(track)
    if t < 2:
        return np.zeros(t)
    flat = track[:, [0, 2]]
    step = np.empty_like(flat)
    step[1:-1] = (flat[2:] - flat[:-2]) / 2.0
    step[0] = flat[1] - flat[0]
    step[-1] = flat[-1] - flat[-2]
    return np.linalg.norm(step, axis=-1) * fps


def stance_height(ankle_y: np.ndarray, config: CleanupConfig = DEFAULT) -> float:
    return min(float(np.percentile(ankle_y, config.stance_percentile)), config.stance_max_m)


def detect_contacts(
    ankle: np.ndarray, config: CleanupConfig = DEFAULT, given: np.ndarray | None = None
) -> np.ndarray:
    """(T,) bool: the ankle is in contact. A sliding foot is fast, so a plain speed threshold calls
    it airborne; height above the floor and above the foot's own stance decides, speed only bounds.
    `given` (T,) int8: where it is 0 or 1 it replaces what was detected (-1: detect), before runs
    shorter than min_contact_frames are dropped (a timeline's windows, mlct.inference.timeline)."""
    height = ankle[:, 1] - stance_height(ankle[:, 1], config)
    speed = horizontal_speed(ankle, config.fps)
    contact = np.zeros(len(ankle), dtype=bool)
    on = False
    for t in range(len(ankle)):
        if on:
            on = height[t] <= config.exit_height_m and speed[t] <= config.exit_speed_m_s
        else:
            on = height[t] <= config.enter_height_m and speed[t] <= config.enter_speed_m_s
        contact[t] = on
    if given is not None:
        contact = np.where(given >= 0, given > 0, contact)
    return drop_short(contact, config.min_contact_frames)


def contact_runs(contact: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of every run of True."""
    edges = np.diff(np.concatenate([[0], contact.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def drop_short(contact: np.ndarray, min_frames: int) -> np.ndarray:
    out = contact.copy()
    for start, end in contact_runs(contact):
        if end - start < min_frames:
            out[start:end] = False
    return out


def smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def plant_targets(ankle: np.ndarray, contact: np.ndarray, config: CleanupConfig = DEFAULT) -> np.ndarray:
    """(T, 3) where the ankle should be: in the floor plane, its position at the start of a contact
    during the contact, blended towards it over blend_frames before and after, the original elsewhere;
    its height stays the original's (the heel rises before the toe leaves; the lift keeps the floor)."""
    t_count = len(ankle)
    locks = [(start, end, ankle[start].copy()) for start, end in contact_runs(contact)]
    target = ankle.copy()
    for t in range(t_count):
        best_w, best_lock = 0.0, None
        for start, end, lock in locks:
            d = start - t if t < start else t - (end - 1) if t >= end else 0
            w = smoothstep(1.0 - d / (config.blend_frames + 1)) if d > 0 else 1.0
            if w > best_w:  # the nearest contact wins; on a tie the earlier one
                best_w, best_lock = w, lock
        if best_lock is not None:
            target[t, [0, 2]] = ankle[t, [0, 2]] + best_w * (best_lock[[0, 2]] - ankle[t, [0, 2]])
    return target


def soft_reach(
    hip: np.ndarray, ankle: np.ndarray, target: np.ndarray, reach: float, soft: float
) -> np.ndarray:
    """The target pulled towards the hip so that the leg approaches full extension smoothly
    (exponentially over its last `soft` metres, Nicholas's soft IK) instead of snapping straight,
    where the knee's speed has a singularity. Only reach beyond the original pose's is softened:
    a target as far as the original ankle is left alone."""
    offset = target - hip
    dist = float(np.linalg.norm(offset))
    start = min(max(reach - soft, float(np.linalg.norm(ankle - hip))), reach)
    span = reach - start
    if dist <= start or span <= 0.0:
        return target
    return hip + offset * ((start + span * (1.0 - np.exp(-(dist - start) / span))) / dist)


def _unit(v: np.ndarray) -> tuple[np.ndarray, float]:
    n = float(np.linalg.norm(v))
    return (v / n if n > 0 else np.zeros(3)), n


def two_bone_ik(
    hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray, left: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(knee, ankle) with the thigh and shin lengths of (hip, knee, ankle) kept, the ankle on the
    target when it is reachable, else the leg fully extended (or folded) towards it. The knee stays
    on the side of the hip->target axis it was on; a straight leg bends forward (left x up)."""
    l1 = float(np.linalg.norm(knee - hip))
    l2 = float(np.linalg.norm(ankle - knee))
    axis, dist = _unit(target - hip)
    if dist == 0.0:
        axis, _ = _unit(ankle - hip)
    dist = min(max(dist, abs(l1 - l2)), l1 + l2)
    pole = (knee - hip) - float(np.dot(knee - hip, axis)) * axis
    pole, pole_norm = _unit(pole)
    if pole_norm < 1e-9:
        forward = np.cross(left, UP)
        pole, _ = _unit(forward - float(np.dot(forward, axis)) * axis)
    along = (l1 * l1 - l2 * l2 + dist * dist) / (2.0 * dist) if dist > 0 else 0.0
    across = np.sqrt(max(l1 * l1 - along * along, 0.0))
    return hip + along * axis + across * pole, hip + dist * axis


def follow_offsets(
    joints: np.ndarray, config: CleanupConfig = DEFAULT, given: np.ndarray | None = None
) -> np.ndarray:
    """(T, 2) metres (x, z) to move each frame so the stance ankles stop sliding: each frame moves
    back by the mean step of the ankles in contact at both of its ends, smoothed and summed over
    time. A body that travels further than its steps is held back by what its feet slid."""
    t_count = len(joints)
    offsets = np.zeros((t_count, 2))
    if t_count < 2 or config.follow_share == 0.0:
        return offsets
    slide, stance = np.zeros((t_count - 1, 2)), np.zeros(t_count - 1)
    for side, (_, _, ankle, _) in enumerate(LEGS):
        contact = detect_contacts(joints[:, ankle], config, None if given is None else given[:, side])
        both = (contact[1:] & contact[:-1]).astype(np.float64)
        slide += both[:, None] * np.diff(joints[:, ankle][:, [0, 2]], axis=0)
        stance += both
    step = -slide / np.maximum(stance, 1.0)[:, None]
    step = np.stack([_window_mean(step[:, k], config.follow_window) for k in range(2)], axis=1)
    offsets[1:] = np.cumsum(config.follow_share * step, axis=0)
    return offsets


def follow_feet(
    joints: np.ndarray, config: CleanupConfig = DEFAULT, given: np.ndarray | None = None
) -> np.ndarray:
    """The whole body moved in the floor plane by follow_offsets: the pose is untouched, so the
    legs are not stretched to hold a foot the body has travelled away from."""
    out = joints.copy()
    offsets = follow_offsets(joints, config, given)
    out[:, :, 0] += offsets[:, None, 0]
    out[:, :, 2] += offsets[:, None, 1]
    return out


def plant_feet(
    joints: np.ndarray, config: CleanupConfig = DEFAULT, given: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(joints, contacts (T, 2) bool): each leg pulled by IK to its plant targets; the toe keeps
    its offset from the ankle."""
    out = joints.copy()
    contacts = np.zeros((len(joints), len(LEGS)), dtype=bool)
    for side, (hip, knee, ankle, toe) in enumerate(LEGS):
        contact = detect_contacts(joints[:, ankle], config, None if given is None else given[:, side])
        contacts[:, side] = contact
        if not contact.any():
            continue
        target = plant_targets(joints[:, ankle], contact, config)
        for t in range(len(joints)):
            h = joints[t, hip]
            thigh, shin = joints[t, knee] - h, joints[t, ankle] - joints[t, knee]
            reach = float(np.linalg.norm(thigh) + np.linalg.norm(shin))
            goal = soft_reach(h, joints[t, ankle], target[t], reach, config.soft_reach_m)
            left = joints[t, HIPS[0]] - joints[t, HIPS[1]]
            k, a = two_bone_ik(h, joints[t, knee], joints[t, ankle], goal, left)
            out[t, knee], out[t, ankle] = k, a
            out[t, toe] = a + (joints[t, toe] - joints[t, ankle])
    return out, contacts


# ---------------------------------------------------------------- the whole
def check_joints(joints: np.ndarray) -> np.ndarray:
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[1:] != (NUM_JOINTS, 3) or len(j) == 0:
        raise ValueError(f"clean-up wants joints (T>=1, {NUM_JOINTS}, 3), got {j.shape}")
    if not np.isfinite(j).all():
        raise ValueError("clean-up: the joints hold NaN or infinite values")
    return j


def check_given(given: np.ndarray | None, frames: int) -> np.ndarray | None:
    if given is None:
        return None
    g = np.asarray(given)
    if g.shape != (frames, len(LEGS)) or not np.isin(g, (-1, 0, 1)).all():
        raise ValueError(
            f"clean-up: given contacts must be ({frames}, {len(LEGS)}) of -1, 0 or 1, got {g.shape}"
        )
    return g.astype(np.int8)


def cleanup_with_contacts(
    joints: np.ndarray, config: CleanupConfig = DEFAULT, given: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """((T, 22, 3) float64 cleaned joints, (T, 2) bool planted ankles, left and right).
    `given` (T, 2) int8, left and right: 0 or 1 where the contact is known (a timeline's windows),
    -1 where it is to be detected; None detects everywhere."""
    j = remove_jitter(check_joints(joints), config)
    given = check_given(given, len(j))
    lengths = bone_lengths(j)
    j = follow_feet(lift(impose_lengths(j, lengths), config), config, given)
    j, contacts = plant_feet(j, config, given)
    return lift(impose_lengths(j, lengths), config), contacts


def cleanup(
    joints: np.ndarray, config: CleanupConfig = DEFAULT, given: np.ndarray | None = None
) -> np.ndarray:
    """(T, 22, 3) float64: the clean-up of docs/CLEANUP.md (`given`: cleanup_with_contacts')."""
    return cleanup_with_contacts(joints, config, given)[0]


# ---------------------------------------------------------------- shared test vectors
VECTOR_PROMPTS = (  # (case, prompt): real generated motions, 3 s, NFE 2, omega 4, seed 0
    ("walk", "a person walks forward"),
    ("run", "a person runs forward"),
    ("wave", "a person waves the right hand"),
    ("kick", "a person kicks"),
)
VECTOR_SECONDS = 3.0
INPUT_DECIMALS = 5  # inputs rounded so that both languages read the same float64 values
OUTPUT_DECIMALS = 9


def vector_cases(generated: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The generated motions plus edge cases built from them: one frame, a motion entirely in
    the air (1 m up), and a standing pose drifting at 0.2 m/s (both feet planted, sliding)."""
    cases = dict(generated)
    walk, wave = generated["walk"], generated["wave"]
    cases["one_frame"] = walk[:1]
    cases["in_air"] = walk + np.array([0.0, 1.0, 0.0])
    drift = np.arange(24)[:, None, None] * np.array([0.2 / DEFAULT.fps, 0.0, 0.0])
    cases["both_planted"] = np.repeat(wave[:1], 24, axis=0) + drift
    return {name: np.round(j.astype(np.float64), INPUT_DECIMALS) for name, j in cases.items()}


def vector_payload(cases: dict[str, np.ndarray], config: CleanupConfig = DEFAULT) -> dict:
    out = {"config": config.as_dict(), "tolerance_m": 1e-6, "cases": []}
    for name, joints in cases.items():
        cleaned, contacts = cleanup_with_contacts(joints, config)
        out["cases"].append(
            {
                "name": name,
                "frames": len(joints),
                "joints": joints.reshape(-1).tolist(),
                "cleaned": np.round(cleaned, OUTPUT_DECIMALS).reshape(-1).tolist(),
                "contacts": contacts.T.astype(int).tolist(),
            }
        )
    return out
