"""The motion recogniser: which action (and style) a motion performs, from its joints alone.

A metric, never a training signal: fitted on the real training clips (and their mirrors) only, so a
generated motion it recognises looks like real motions of that label. A motion becomes one vector of
hand-made features in the body's own frame: the root's path (velocities in the first frame's
heading, speed, turn rate, height), the pose (each joint relative to the pelvis: mean, spread,
extremes and the mean of each third), each joint's mean and peak speed, the rhythm of the wrists and
ankles (swings per second, the share of motion between 0.8 and 4 Hz); then a classifier
(make_classifier; chosen on the validation split, bench/recogniser.md).
"""

from __future__ import annotations

import hashlib
import pickle
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mlct.data.skeleton import FPS, SMPL22
from mlct.eval.labels import SWING_PROMINENCE_M

FORMAT = "mlct-recogniser-1"
# Where Bandai's two recordings name one movement twice: dataset-1's "bye" is a one-hand wave by
# other performers (dataset-2's wave-left-hand / wave-right-hand), its "dash" a run. Real test
# motions of bye and dash are recognised as those (bench/recogniser.md), so a motion asked as bye
# or dash that is recognised as one of these performs it; the reverse is not accepted (a wave asked
# for one hand is not performed by a bye of either hand).
SAME_MOVEMENT: dict[str, tuple[str, ...]] = {"bye": ("wave-left-hand", "wave-right-hand"), "dash": ("run",)}


def performs(asked: str, recognised: str) -> bool:
    """Whether a motion recognised as `recognised` performs the action `asked` (SAME_MOVEMENT)."""
    return recognised == asked or recognised in SAME_MOVEMENT.get(asked, ())
RHYTHM_BAND_HZ = (0.8, 4.0)
_J = SMPL22.num_joints
_R_HIP, _L_HIP, _R_SHOULDER, _L_SHOULDER = SMPL22.face_joints
_RHYTHM_JOINTS = tuple(SMPL22.index(n) for n in ("l_wrist", "r_wrist", "l_ankle", "r_ankle"))


def headings(joints: np.ndarray) -> np.ndarray:
    """(T,) heading angle of the body per frame: the horizontal normal of the hips and shoulders
    lines (HumanML3D's face_joints), as atan2(x, z)."""
    across = (joints[:, _L_HIP] - joints[:, _R_HIP]) + (joints[:, _L_SHOULDER] - joints[:, _R_SHOULDER])
    # forward = across x up (the character's left is +X when it faces +Z): (-across_z, 0, across_x)
    return np.arctan2(-across[:, 2], across[:, 0])


def _rotate_to_heading(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Express (T, ..., 3) world vectors in a frame whose +Z is the heading of each frame."""
    c, s = np.cos(angle), np.sin(angle)
    shape = (-1,) + (1,) * (v.ndim - 2)
    c, s = c.reshape(shape), s.reshape(shape)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([c * x - s * z, y, s * x + c * z], axis=-1)


def _swings(x: np.ndarray) -> int:
    from scipy.signal import find_peaks

    return len(find_peaks(x, prominence=SWING_PROMINENCE_M)[0])


def _band_share(x: np.ndarray, fps: float) -> float:
    """The share of a signal's variance between RHYTHM_BAND_HZ (0 for a still one)."""
    x = x - x.mean()
    if len(x) < 8:
        return 0.0
    power = np.abs(np.fft.rfft(x * np.hanning(len(x)))) ** 2
    freq = np.fft.rfftfreq(len(x), 1.0 / fps)
    total = power[1:].sum()
    if total <= 1e-12:
        return 0.0
    band = (freq >= RHYTHM_BAND_HZ[0]) & (freq <= RHYTHM_BAND_HZ[1])
    return float(power[band].sum() / total)


def motion_descriptor(joints: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(T, 22, 3) joint positions in metres, Y up -> the descriptor vector (float32)."""
    j = np.asarray(joints, np.float64)
    if j.ndim != 3 or j.shape[1:] != (_J, 3) or len(j) < 2:
        raise ValueError(f"the recogniser reads (T >= 2, {_J}, 3) joints, got shape {j.shape}")
    t = len(j)
    seconds = (t - 1) / fps
    head = np.unwrap(headings(j))
    root = j[:, 0]
    # the root's path in the first frame's heading, as rates: a benchmark chooses the length of a
    # motion (each label's typical one), so no feature may count how long it lasts
    path = _rotate_to_heading(root - root[0], np.full(t, head[0]))
    step = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1) * fps  # m/s
    root_feats = [
        path[-1, 2] / seconds, path[-1, 0] / seconds, step.mean(), step.max(), step.std(),
        (head[-1] - head[0]) / seconds, np.abs(np.diff(head)).sum() / seconds,
        root[:, 1].mean(), root[:, 1].max() - root[:, 1].min(), root[:, 1].std(),
    ]
    # the pose in the body's frame: every joint but the pelvis, relative to it
    local = _rotate_to_heading(j[:, 1:] - root[:, None], head)  # (T, 21, 3)
    flat = local.reshape(t, -1)
    thirds = [part.mean(0) for part in np.array_split(flat, 3)] if t >= 3 else [flat.mean(0)] * 3
    speed = np.linalg.norm(np.diff(local, axis=0), axis=-1) * fps  # (T-1, 21)
    rhythm = []
    for k in _RHYTHM_JOINTS:
        rel = local[:, k - 1]
        rhythm += [max(_swings(rel[:, c]) for c in range(3)) / seconds]  # swings per second
        rhythm += [_band_share(rel[:, c], fps) for c in range(3)]
    parts = [
        np.array(root_feats),
        flat.mean(0), flat.std(0), flat.min(0), flat.max(0), *thirds,
        speed.mean(0), speed.max(0),
        np.array(rhythm, float),
    ]
    return np.concatenate(parts).astype(np.float32)


def descriptors(motions: list[np.ndarray], fps: float = FPS) -> np.ndarray:
    from tqdm import tqdm

    many = len(motions) > 500  # a bar for the corpus, not for a batch of generated motions
    return np.stack([motion_descriptor(m, fps) for m in tqdm(motions, desc="descriptors", unit="motion",
                                                             disable=not many, leave=False)])


def random_windows(
    motions: list[np.ndarray], labels: list[str], rng: np.random.Generator, per_motion: int,
    min_frames: int = int(1.5 * FPS), min_share: float = 0.5,
) -> tuple[list[np.ndarray], list[str]]:
    """Random contiguous windows of each motion (at least min_share of it and min_frames long):
    the recogniser must also know a label from part of a motion (generated motions are cut to a
    length the user asks for)."""
    out, out_labels = [], []
    for m, lab in zip(motions, labels, strict=True):
        n = len(m)
        lo = min(n, max(min_frames, int(np.ceil(min_share * n))))
        for _ in range(per_motion):
            w = int(rng.integers(lo, n + 1))
            s = int(rng.integers(0, n - w + 1))
            out.append(m[s : s + w])
            out_labels.append(lab)
    return out, out_labels


CLASSIFIERS = ("extra-trees", "small-network")


def make_classifier(kind: str, seed: int):
    from sklearn.ensemble import ExtraTreesClassifier
    from sklearn.neural_network import MLPClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if kind == "extra-trees":
        return ExtraTreesClassifier(
            n_estimators=300, max_features="sqrt", class_weight="balanced", n_jobs=2, random_state=seed
        )
    if kind == "small-network":  # one hidden layer over standardised descriptors
        return make_pipeline(StandardScaler(), MLPClassifier(
            (256,), alpha=1e-3, max_iter=300, early_stopping=True, random_state=seed))
    raise ValueError(f"unknown recogniser classifier {kind!r}; choose one of {', '.join(CLASSIFIERS)}")


@dataclass
class Recogniser:
    """Action and style classifiers over motion descriptors, with what they were fitted on."""

    action_model: object
    style_model: object | None
    fitted_on: dict = field(default_factory=dict)  # corpus, clip counts, seed: for the report

    @property
    def actions(self) -> list[str]:
        return [str(a) for a in self.action_model.classes_]  # type: ignore[attr-defined]

    def predict(self, motions: list[np.ndarray], fps: float = FPS) -> tuple[np.ndarray, np.ndarray]:
        """(action, style) per motion of (T, 22, 3) joints."""
        if not motions:
            return np.array([], dtype=object), np.array([], dtype=object)
        x = descriptors(motions, fps)
        styles = self.style_model.predict(x) if self.style_model is not None else np.full(len(x), "")
        return self.action_model.predict(x), styles  # type: ignore[attr-defined]

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        blob = pickle.dumps({"format": FORMAT, "action": self.action_model, "style": self.style_model,
                             "fitted_on": self.fitted_on})
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(blob)
        tmp.replace(path)
        path.with_suffix(".sha256").write_text(hashlib.sha256(blob).hexdigest() + "\n")

    @classmethod
    def load(cls, path: Path) -> Recogniser:
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: fit it with `mlct bench recogniser`")
        blob = path.read_bytes()
        sha = path.with_suffix(".sha256")
        if sha.exists() and sha.read_text().strip() != hashlib.sha256(blob).hexdigest():
            raise ValueError(f"{path} does not match {sha.name} (damaged): fit it again with "
                             "`mlct bench recogniser`")
        try:
            d = pickle.loads(blob)  # our own file, written by save() above
        except Exception as e:
            raise ValueError(f"{path} is not a recogniser file ({type(e).__name__}): fit it again with "
                             "`mlct bench recogniser`") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ValueError(f"{path} is not a {FORMAT} file: fit it again with `mlct bench recogniser`")
        return cls(d["action"], d["style"], d.get("fitted_on", {}))


def windows_per_motion(actions: list[str], target: int) -> list[int]:
    """Random windows to add per motion, so that every action has about `target` of them: a rare
    action (kick: one clip, four motions with the mirrors) gets many windows of its few motions, a
    common one two of each (between 2 and 60)."""
    counts = Counter(actions)
    return [int(np.clip(np.ceil(target / counts[a]), 2, 60)) for a in actions]


@dataclass
class TrainingSet:
    """Descriptors of real motions and of random windows of them, with their labels and, per row,
    the motion it came from (a hold-out drops a motion's windows with it)."""

    x: np.ndarray
    actions: np.ndarray
    styles: np.ndarray
    source: np.ndarray


def training_set(
    motions: list[np.ndarray], actions: list[str], styles: list[str], seed: int = 0, window_target: int = 300
) -> TrainingSet:
    rng = np.random.default_rng(seed)
    rows, act, sty, src = list(motions), list(actions), list(styles), list(range(len(motions)))
    for i, k in enumerate(windows_per_motion(actions, window_target)):
        w, _ = random_windows([motions[i]], [actions[i]], rng, k)
        rows += w
        act += [actions[i]] * k
        sty += [styles[i]] * k
        src += [i] * k
    return TrainingSet(descriptors(rows), np.array(act), np.array(sty), np.array(src))


def fit_set(data: TrainingSet, seed: int = 0, kind: str = "small-network", styles: bool = True,
            fitted_on: dict | None = None) -> Recogniser:
    """The action (and style) classifier on a training set; styles=False leaves the style model
    out (None), for hold-out refits that only ask for actions."""
    action_model = make_classifier(kind, seed).fit(data.x, data.actions)
    style_model = make_classifier(kind, seed).fit(data.x, data.styles) if styles else None
    return Recogniser(action_model, style_model,
                      dict(fitted_on or {}) | {"kind": kind, "seed": seed, "descriptors": len(data.x)})


def fit(motions: list[np.ndarray], actions: list[str], styles: list[str], seed: int = 0,
        kind: str = "small-network", window_target: int = 300, fitted_on: dict | None = None) -> Recogniser:
    """Fit on real motions and random windows of them (windows_per_motion)."""
    return fit_set(training_set(motions, actions, styles, seed, window_target), seed, kind, True, fitted_on)
