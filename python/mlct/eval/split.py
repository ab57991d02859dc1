"""Read one split of a HumanML3D-layout directory for evaluation.

Layout: new_joint_vecs/<id>.npy (T, 263), new_joints/<id>.npy (T, 22, 3), texts/<id>.txt with
lines `caption#tokens#start#end`, Mean.npy, Std.npy, {train,val,test}.txt (one id per line).
The evaluator reads the directory itself so that it depends on the file layout (the contract)
and not on the training loader's cropping or caching choices.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class EvalRecord:
    name: str
    features: np.ndarray  # (T, F) float32, un-normalised
    joints: np.ndarray | None  # (T, 22, 3) metres, or None when new_joints/ lacks the clip
    captions: tuple[str, ...]


def read_captions(path: Path) -> tuple[str, ...]:
    captions = []
    for line in path.read_text(encoding="utf-8").splitlines():
        caption = line.split("#", 1)[0].strip()
        if caption:
            captions.append(caption)
    return tuple(captions)


def read_split(root: str | Path, split: str, min_frames: int = 1) -> list[EvalRecord]:
    """Records of `split` that have features and at least one caption, in the split file's order."""
    root = Path(root)
    split_file = root / f"{split}.txt"
    if not split_file.exists():
        raise FileNotFoundError(f"{split_file} not found: is {root} a HumanML3D-layout directory?")
    records = []
    for name in split_file.read_text().split():
        feature_path = root / "new_joint_vecs" / f"{name}.npy"
        text_path = root / "texts" / f"{name}.txt"
        if not feature_path.exists() or not text_path.exists():
            continue
        features = np.load(feature_path).astype(np.float32)
        captions = read_captions(text_path)
        if len(features) < min_frames or not captions:
            continue
        joint_path = root / "new_joints" / f"{name}.npy"
        joints = np.load(joint_path).astype(np.float32) if joint_path.exists() else None
        records.append(EvalRecord(name, features, joints, captions))
    return records


def read_stats(root: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(mean, std) (F,) float32 of the dataset's features; zero std is replaced by 1."""
    root = Path(root)
    mean = np.load(root / "Mean.npy").astype(np.float32)
    std = np.load(root / "Std.npy").astype(np.float32)
    return mean, np.where(std > 1e-8, std, 1.0).astype(np.float32)
