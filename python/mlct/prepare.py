"""`mlct prepare-data`: BVH clips -> a HumanML3D-layout corpus.

Steps per clip: read BVH -> FK -> 20 fps -> 22 SMPL joints (metres, Y up) -> cut into windows of
at most 196 feature frames -> canonicalise each window -> 263-d features; optionally the
left/right mirror as HumanML3D does ("M" prefix, labels swapped). Files that cannot be used are
skipped with a one-line reason and listed in report.json. The corpus is built in a temporary
folder beside the output and moved into place only when complete, so a failed or killed run
never corrupts an existing corpus, and a rerun gives the same files.

Length rule: windows shorter than 1 s (20 feature frames) are dropped, since the product
generates 1 to 9.8 s; HumanML3D's own 2 s minimum would drop 15% of the Bandai clips (most
waving and hand-raising clips are 1.5-2 s).
"""

from __future__ import annotations

import csv
import json
import os
import random
import shutil
import tarfile
import tempfile
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mlct.bvh import BVHError, bvh_to_joints
from mlct.captions import MIRROR_ACTIONS, captions_for, pos_tokens
from mlct.features import canonicalize, joints_to_features, mean_std
from mlct.skeleton import FPS, MAX_FRAMES, SMPL22

MIN_FRAMES = 20  # 1 s at 20 fps, in feature frames
SPLIT_PATTERN = ["train"] * 8 + ["val", "test"]  # 80/10/10, dealt out within each (action, style)


@dataclass(frozen=True)
class ClipLabel:
    path: str
    clip_id: str
    action: str
    style: str
    captions: tuple[str, ...] = ()  # given captions (label files may carry their own)


def bandai_labels(files: list[Path]) -> list[ClipLabel]:
    """Labels from Bandai's file names: dataset-N_{content}_{style}_{id}.bvh."""
    out = []
    for f in files:
        parts = f.stem.split("_")
        if len(parts) != 4:
            continue
        out.append(ClipLabel(str(f), f.stem, parts[1], parts[2]))
    return out


def csv_labels(folder: Path, label_file: Path) -> list[ClipLabel]:
    """A label file with columns file,action,style (and optionally caption; repeat rows for more)."""
    rows: dict[str, ClipLabel] = {}
    with open(label_file, newline="") as fh:
        for row in csv.DictReader(fh):
            path = folder / row["file"]
            prev = rows.get(row["file"])
            caps = (prev.captions if prev else ()) + ((row["caption"],) if row.get("caption") else ())
            rows[row["file"]] = ClipLabel(
                str(path),
                Path(row["file"]).stem,
                row.get("action", "unknown"),
                row.get("style", "normal"),
                caps,
            )
    return list(rows.values())


def find_clips(source: Path, work: Path, label_file: Path | None) -> list[ClipLabel]:
    if source.is_file() and source.name.endswith((".tar.xz", ".tar.gz", ".tar", ".tgz")):
        extract = work / "extracted"
        with tarfile.open(source) as tar:
            members = [m for m in tar.getmembers() if m.name.endswith(".bvh") and m.isfile()]
            for m in tqdm(members, desc="extract", unit="file"):
                m.name = os.path.basename(m.name)
                tar.extract(m, extract, filter="data")
        source = extract
    if not source.is_dir():
        raise FileNotFoundError(f"{source}: not a folder of BVH files or a .tar.xz archive")
    if label_file:
        return csv_labels(source, label_file)
    files = sorted(source.rglob("*.bvh"))
    labels = bandai_labels(files)
    if not labels:
        raise FileNotFoundError(
            f"{source}: no BVH files named like dataset-N_action_style_id.bvh; "
            "pass --labels labels.csv (columns file,action,style[,caption])"
        )
    return labels


def split_clips(labels: list[ClipLabel], seed: int) -> dict[str, str]:
    """clip_id -> split, stratified over (action, style), fixed by the seed."""
    rng = random.Random(seed)
    groups: dict[tuple[str, str], list[str]] = {}
    for lab in labels:
        groups.setdefault((lab.action, lab.style), []).append(lab.clip_id)
    out, k = {}, 0
    for key in sorted(groups):
        ids = sorted(groups[key])
        rng.shuffle(ids)
        for cid in ids:
            out[cid] = SPLIT_PATTERN[k % len(SPLIT_PATTERN)]
            k += 1
    return out


def give_every_action_a_training_clip(clip_action: dict[str, str], splits: dict[str, str]) -> list[str]:
    """An action whose converted clips all landed in val/test could never be learned (Bandai's
    only converted kick clip was dealt to val): move one of them to train, from val first so
    that the test split stays as dealt. Changes `splits` in place; returns the clips moved."""
    by_action: dict[str, list[str]] = {}
    for clip, action in sorted(clip_action.items()):
        by_action.setdefault(action, []).append(clip)
    moved = []
    for clips in by_action.values():
        if any(splits[c] == "train" for c in clips):
            continue
        for source in ("val", "test"):
            pick = [c for c in clips if splits[c] == source]
            if pick:
                splits[pick[0]] = "train"
                moved.append(pick[0])
                break
    return moved


def _windows(joints: np.ndarray) -> list[np.ndarray]:
    """Cut (T, J, 3) joints into windows of at most MAX_FRAMES+1 joint frames (MAX_FRAMES features)."""
    step = MAX_FRAMES + 1
    out = []
    for start in range(0, len(joints), step):
        w = joints[start : start + step]
        if len(w) - 1 >= MIN_FRAMES:
            out.append(w)
    return out


def _mirror(joints: np.ndarray) -> np.ndarray:
    m = joints[:, SMPL22.mirror_permutation()].copy()
    m[..., 0] *= -1
    return m


def process_clip(lab: ClipLabel, mirror: bool, caption_count: int, seed: int) -> dict:
    """Worker: one clip -> its windows, or the reason it was skipped."""
    try:
        joints = bvh_to_joints(lab.path)
    except (BVHError, OSError, KeyError) as e:
        return {"clip": lab.clip_id, "error": str(e).splitlines()[0] if str(e) else type(e).__name__}
    wins = _windows(joints)
    if not wins:
        return {
            "clip": lab.clip_id,
            "error": f"too short: {len(joints) - 1} frames at {FPS} fps (< {MIN_FRAMES}, 1 s)",
        }
    items = []
    variants = [(False, lab.action)] + (
        [(True, MIRROR_ACTIONS.get(lab.action, lab.action))] if mirror else []
    )
    for w_idx, w in enumerate(wins):
        for mirrored, action in variants:
            j = canonicalize(_mirror(w) if mirrored else w)
            feats = joints_to_features(j)
            mid = ("M" if mirrored else "") + f"{lab.clip_id}_{w_idx:02d}"
            caps = (
                list(lab.captions)
                if lab.captions and not mirrored
                else captions_for(mid, action, lab.style, caption_count, seed)
            )
            items.append(
                {
                    "id": mid,
                    "joints": j.astype(np.float32),
                    "features": feats,
                    "captions": caps,
                    "action": action,
                    "style": lab.style,
                    "mirrored": mirrored,
                    "window": w_idx,
                }
            )
    return {"clip": lab.clip_id, "items": items}


def prepare(
    source: Path,
    out: Path,
    label_file: Path | None = None,
    seed: int = 0,
    mirror: bool = True,
    caption_count: int = 3,
    workers: int = 2,
    limit: int | None = None,
) -> dict:
    out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.building-", dir=out.parent))
    try:
        labels = find_clips(source, work, label_file)
        if limit:
            labels = labels[:limit]
        splits = split_clips(labels, seed)
        for sub in ("new_joints", "new_joint_vecs", "texts"):
            (work / sub).mkdir()
        skipped, records = [], []
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = pool.map(
                process_clip,
                labels,
                [mirror] * len(labels),
                [caption_count] * len(labels),
                [seed] * len(labels),
                chunksize=8,
            )
            for res in tqdm(futures, total=len(labels), desc="convert", unit="clip"):
                if "error" in res:
                    skipped.append({"clip": res["clip"], "reason": res["error"]})
                    tqdm.write(f"skipped {res['clip']}: {res['error']}")
                    continue
                for it in res["items"]:
                    np.save(work / "new_joints" / f"{it['id']}.npy", it["joints"])
                    np.save(work / "new_joint_vecs" / f"{it['id']}.npy", it["features"])
                    lines = [f"{c}#{pos_tokens(c)}#0.0#0.0" for c in it["captions"]]
                    (work / "texts" / f"{it['id']}.txt").write_text("\n".join(lines) + "\n")
                    records.append(
                        {k: it[k] for k in ("id", "action", "style", "mirrored", "window")}
                        | {
                            "clip": res["clip"],
                            "split": splits[res["clip"]],
                            "frames": int(len(it["features"])),
                        }
                    )
        moved = give_every_action_a_training_clip({r["clip"]: r["action"] for r in records}, splits)
        for r in records:
            r["split"] = splits[r["clip"]]
        for clip in moved:
            tqdm.write(f"moved {clip} to train: no other clip of its action is in the train split")
        records.sort(key=lambda r: r["id"])
        for split in ("train", "val", "test"):
            ids = [r["id"] for r in records if r["split"] == split]
            (work / f"{split}.txt").write_text("\n".join(ids) + "\n")
        (work / "all.txt").write_text("\n".join(r["id"] for r in records) + "\n")
        train_feats = np.concatenate(
            [np.load(work / "new_joint_vecs" / f"{r['id']}.npy") for r in records if r["split"] == "train"]
        )
        mean, std = mean_std(train_feats)  # train split only: test never informs anything
        np.save(work / "Mean.npy", mean)
        np.save(work / "Std.npy", std)
        originals = [r for r in records if not r["mirrored"]]
        frames = sum(r["frames"] for r in originals)
        report = {
            "source": str(source),
            "seed": seed,
            "mirror": mirror,
            "fps": FPS,
            "max_frames": MAX_FRAMES,
            "min_frames": MIN_FRAMES,
            "clips_found": len(labels),
            "clips_converted": len({r["clip"] for r in records}),
            "clips_skipped": len(skipped),
            "moved_to_train": moved,
            "windows": len(originals),
            "windows_with_mirrors": len(records),
            "frames": frames,
            "hours": round(frames / FPS / 3600, 3),
            "split_clips": dict(Counter(splits[c] for c in {r["clip"] for r in records})),
            "split_windows": dict(Counter(r["split"] for r in records)),
            "per_action": dict(sorted(Counter(r["action"] for r in originals).items())),
            "per_style": dict(sorted(Counter(r["style"] for r in originals).items())),
            "skipped": skipped,
        }
        (work / "report.json").write_text(json.dumps(report, indent=2))
        (work / "labels.json").write_text(json.dumps(records, indent=1))
        shutil.rmtree(work / "extracted", ignore_errors=True)
        # swap into place: the old corpus survives until the new one is complete
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            work.rename(out)
            shutil.rmtree(old)
        else:
            work.rename(out)
        return report
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
