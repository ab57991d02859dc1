"""What the benches share of the action labels: the labels of the prepared corpus, each label's
canonical prompt ("a person <label's first phrasing>") and typical length (the median length of its
training motions), and the wrist swing count, the check that needs no learned recogniser (Bandai's
real waves swing 6-8 times, its hand raises twice)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mlct.data.captions import ACTIONS

SWING_PROMINENCE_M = 0.05  # a swing: a peak of a wrist coordinate standing 5 cm above its valleys


def corpus_labels(data: Path, kind: str, required: bool = True) -> dict[str, str]:
    """Motion name -> its `kind` label ("action" or "style"), for the motions that have one, from the
    labels.json of `mlct prepare-data`; without that file a one-line error, or {} when not required."""
    from mlct.data.corpus import read_labels

    labels = read_labels(data, kind)
    if labels is None and required:
        raise FileNotFoundError(
            f"{data / 'labels.json'} is missing: the bench needs the labels of `mlct prepare-data`"
        )
    return {k: v for k, v in (labels or {}).items() if v is not None}


def action_prompt(action: str) -> str:
    return f"a person {ACTIONS[action][0]}"


def typical_frames(records: list, label_of: dict[str, str], action: str) -> int:
    """The median length of a label's training motions, inside the generator's allowed range."""
    from mlct.data.skeleton import FPS
    from mlct.inference.generate import SECONDS_RANGE

    n = float(np.median([r.length for r in records if label_of[r.name] == action]))
    lo, hi = (int(np.ceil(SECONDS_RANGE[0] * FPS)), int(SECONDS_RANGE[1] * FPS))
    return int(np.clip(round(n), lo, hi))


def wrist_swings(joints: np.ndarray, prominence_m: float = SWING_PROMINENCE_M) -> int:
    """How many times a wrist swings in (T, 22, 3) joints: peaks (prominence >= 5 cm) of either
    wrist's x, y or z relative to the pelvis, the largest count of the six."""
    from scipy.signal import find_peaks

    from mlct.data.skeleton import SMPL22

    wrists = [SMPL22.index("l_wrist"), SMPL22.index("r_wrist")]
    rel = joints[:, wrists] - joints[:, None, 0]
    return max(len(find_peaks(rel[:, w, c], prominence=prominence_m)[0]) for w in range(2) for c in range(3))


def feature_swings(features: np.ndarray) -> int:
    """wrist_swings of (T, F) un-normalised 22-joint HumanML3D-layout features."""
    from mlct.data.features import features_to_joints

    return wrist_swings(features_to_joints(features, 22))
