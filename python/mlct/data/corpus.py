"""The one loader for HumanML3D-layout directories: ours, HumanML3D (22 joints, 263-d) and
KIT-ML (21 joints, 251-d).

Layout: new_joint_vecs/<id>.npy (T, F) features, new_joints/<id>.npy (T+1, J, 3) joints (optional),
texts/<id>.txt lines `caption#tokens#start#end` (start/end in seconds; 0.0 0.0 = whole motion),
Mean.npy, Std.npy, {train,val,test}.txt. Like HumanML3D's loader, a caption with a time range
becomes its own sub-motion.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mlct.data.skeleton import FPS, MAX_FRAMES, SkeletonLayout, layout_for_features

SPLITS = ("train", "val", "test")


@dataclass
class MotionRecord:
    name: str
    features: np.ndarray  # (T, F) un-normalised
    captions: list[str]
    joints: np.ndarray | None = None  # (T+1, J, 3) when the corpus has new_joints/
    meta: dict = field(default_factory=dict)

    @property
    def length(self) -> int:
        return int(self.features.shape[0])


def load_stats(root: str | Path) -> tuple[np.ndarray, np.ndarray]:
    root = Path(root)
    for name in ("Mean.npy", "Std.npy"):
        if not (root / name).exists():
            raise FileNotFoundError(f"{root / name} is missing: is {root} a HumanML3D-layout corpus? "
                                    "(build one with `mlct prepare-data`)")
    return np.load(root / "Mean.npy").astype(np.float32), np.load(root / "Std.npy").astype(np.float32)


def corpus_layout(root: str | Path) -> SkeletonLayout:
    mean, _ = load_stats(root)
    return layout_for_features(int(mean.shape[-1]))


def parse_text_file(path: Path) -> list[tuple[str, float, float]]:
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        parts = line.strip().split("#")
        caption = parts[0].strip()
        start = float(parts[2]) if len(parts) > 2 and parts[2] not in ("", "nan") else 0.0
        end = float(parts[3]) if len(parts) > 3 and parts[3] not in ("", "nan") else 0.0
        out.append((caption, start, end))
    return out


def load_split(root: str | Path, split: str, min_frames: int = 20, max_frames: int = MAX_FRAMES,
               with_joints: bool = False, fps: float = FPS) -> list[MotionRecord]:
    """Records of one split. Motions shorter than min_frames are dropped and longer ones are
    cut to max_frames (HumanML3D's loader drops < 40 and >= 200; we keep 1 s clips)."""
    root = Path(root)
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    split_file = root / f"{split}.txt"
    if not split_file.exists():
        raise FileNotFoundError(f"{split_file} is missing")
    ids = [s.strip() for s in split_file.read_text().splitlines() if s.strip()]
    records: list[MotionRecord] = []
    for mid in ids:
        vec_path = root / "new_joint_vecs" / f"{mid}.npy"
        text_path = root / "texts" / f"{mid}.txt"
        if not vec_path.exists() or not text_path.exists():
            continue  # HumanML3D's split files list a few ids without files
        feats = np.load(vec_path).astype(np.float32)
        joints = None
        if with_joints and (root / "new_joints" / f"{mid}.npy").exists():
            joints = np.load(root / "new_joints" / f"{mid}.npy").astype(np.float32)
        whole, parts = [], {}
        for caption, start, end in parse_text_file(text_path):
            if start == 0.0 and end == 0.0:
                whole.append(caption)
            else:
                parts.setdefault((start, end), []).append(caption)
        if whole and len(feats) >= min_frames:
            records.append(MotionRecord(mid, feats[:max_frames], whole,
                                        None if joints is None else joints[: max_frames + 1]))
        for (start, end), caps in parts.items():
            a, b = int(start * fps), int(end * fps)
            sub = feats[a:b]
            if len(sub) >= min_frames:
                sj = None if joints is None else joints[a : b + 1][: max_frames + 1]
                records.append(MotionRecord(f"{mid}@{start:.1f}-{end:.1f}", sub[:max_frames], caps, sj))
    if not records:
        raise ValueError(f"no usable motions in {root} split {split}")
    return records


class MotionTextDataset:
    """Torch-style dataset of (normalised features, caption, length), one item per motion; the
    caption is drawn at random per access, as HumanML3D's loader does."""

    def __init__(self, records: list[MotionRecord], mean: np.ndarray, std: np.ndarray, seed: int = 0):
        self.records = records
        self.mean, self.std = mean, std
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, i: int) -> tuple[np.ndarray, str, int]:
        r = self.records[i]
        caption = r.captions[int(self.rng.integers(len(r.captions)))]
        return (r.features - self.mean) / self.std, caption, r.length


def pad_batch(items: list[tuple[np.ndarray, str, int]], max_frames: int = MAX_FRAMES):
    """Stack variable-length motions into (B, max_frames, F) with a (B, max_frames) validity mask."""
    import torch

    feats = np.zeros((len(items), max_frames, items[0][0].shape[-1]), dtype=np.float32)
    mask = np.zeros((len(items), max_frames), dtype=bool)
    for k, (f, _, n) in enumerate(items):
        feats[k, :n] = f[:max_frames]
        mask[k, :n] = True
    return (torch.from_numpy(feats), torch.from_numpy(mask), [c for _, c, _ in items],
            torch.tensor([min(n, max_frames) for *_, n in items]))


def read_labels(data_dir: str | Path, field: str) -> dict[str, str | None] | None:
    """motion id -> its `field` (e.g. "action") from `mlct prepare-data`'s labels.json; None for a
    corpus without one (HumanML3D, KIT)."""
    path = Path(data_dir) / "labels.json"
    if not path.exists():
        return None
    return {r["id"]: r.get(field) for r in json.loads(path.read_text())}


def label_groups(data_dir: str | Path, ids: list[str], field: str, hint: str = "") -> np.ndarray:
    """Group index per motion from `mlct prepare-data`'s labels.json (e.g. field = "action")."""
    path = Path(data_dir) / "labels.json"
    labels = read_labels(data_dir, field)
    if labels is None:
        raise FileNotFoundError(
            f"train.balance_by={field!r} needs {path} (written by `mlct prepare-data`); "
            f"HumanML3D and KIT have no labels{': ' + hint if hint else ''}"
        )
    missing = [i for i in ids if labels.get(i) is None]
    if missing:
        raise ValueError(f"{len(missing)} motions have no {field!r} in {path}, e.g. {missing[0]}")
    names = sorted({labels[i] for i in ids})
    where = {n: k for k, n in enumerate(names)}
    return np.array([where[labels[i]] for i in ids])


def label_filter(data_dir: str | Path, ids: list[str], conditions: tuple[str, ...]) -> np.ndarray:
    """Which motions match `conditions`, "field=pattern" strings over labels.json (fnmatch
    patterns, e.g. "action=wave-*"): the conditions on one field are alternatives, those on
    different fields must all hold. ("action=wave-*", "style=normal", "style=elderly") is a
    normal or elderly wave."""
    from fnmatch import fnmatchcase

    by_field: dict[str, list[str]] = {}
    for c in conditions:
        field, sep, pattern = c.partition("=")
        if not sep or not field or not pattern:
            raise ValueError(f"train.oversample: {c!r} is not field=pattern, e.g. action=wave-*")
        by_field.setdefault(field, []).append(pattern)
    keep = np.ones(len(ids), bool)
    for field, patterns in by_field.items():
        labels = read_labels(data_dir, field)
        if labels is None:
            raise FileNotFoundError(
                f"train.oversample needs {Path(data_dir) / 'labels.json'} (written by `mlct prepare-data`)"
            )
        keep &= np.array([any(fnmatchcase(labels.get(i) or "", p) for p in patterns) for i in ids])
    if not keep.any():
        raise ValueError(f"train.oversample: no training motion matches {list(conditions)}")
    return keep


def oversampled_weights(base: np.ndarray | None, chosen: np.ndarray, share: float) -> np.ndarray:
    """Sampling probabilities in which the `chosen` motions get `share` of all draws together
    (each in proportion to its `base` weight, uniform when None) and the rest 1 - share."""
    w = np.full(len(chosen), 1.0 / len(chosen)) if base is None else np.asarray(base, np.float64)
    out = np.where(chosen, share * w / w[chosen].sum(), 0.0)
    if (~chosen).any():
        out = np.where(chosen, out, (1 - share) * w / w[~chosen].sum())
    return out / out.sum()


def group_balance_weights(group: np.ndarray, power: float) -> np.ndarray:
    """Sampling probability per motion: its group's size ** -power, normalised (0 = uniform,
    1 = every group equally often)."""
    w = np.bincount(group)[group].astype(np.float64) ** -power
    return w / w.sum()
