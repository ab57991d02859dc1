"""`mlct prepare-data`: BVH clips -> a HumanML3D-layout corpus.

Sources: a folder (searched recursively for .bvh), a .tar.xz/.tar.gz/.tgz/.tar/.zip archive of
one, or Bandai Namco's public repository as cloned (its dataset/*/data/*.bvh). Labels come from
Bandai's file names (dataset-N_{action}_{style}_{id}.bvh) or a CSV, file,action,style[,caption]
(docs/OWN_DATA.md). Skeletons: each file is matched against the shipped mappings (skeletons/),
or one mapping file is given for all (`--skeleton`, e.g. written by `mlct skeleton-template`).

Steps per clip: read BVH -> FK -> 20 fps -> 22 SMPL joints (metres, Y up) -> cut into windows of
at most 196 feature frames -> canonicalise each window -> 263-d features; optionally the
left/right mirror as HumanML3D does ("M" prefix, labels and captions' left/right swapped). Every
input problem that stops the run (source, label file, mapping, phrasings, output folder) is
found before any conversion and reported in one line; files that cannot be used are skipped
with a one-line reason and listed in report.json. The corpus is built in a temporary folder
beside the output and moved into place only when complete, so a failed or killed run never
corrupts an existing corpus, and a rerun gives the same files.

Length rule: windows shorter than 1 s (20 feature frames) are dropped, since the product
generates 1 to 9.8 s; HumanML3D's own 2 s minimum would drop 15% of the Bandai clips (most
waving and hand-raising clips are 1.5-2 s).
"""

from __future__ import annotations

import csv
import io
import json
import lzma
import random
import re
import shutil
import tarfile
import tempfile
import zipfile
import zlib
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mlct.data.bvh import BVHError, SkeletonMap, convert_bvh
from mlct.data.captions import (
    BUILTIN,
    MissingPhrasings,
    Phrasings,
    captions_for,
    mirror_action,
    pos_tokens,
    read_phrasings,
    swap_left_right,
)
from mlct.data.features import canonicalize, joints_to_features, mean_std
from mlct.data.skeleton import FPS, MAX_FRAMES, SMPL22

MIN_FRAMES = 20  # 1 s at 20 fps, in feature frames
SPLIT_PATTERN = ["train"] * 8 + ["val", "test"]  # 80/10/10, dealt out within each (action, style)
BANDAI_REPOSITORY = "https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset"
# where `prepare-data` looks when no --source is given (relative to the working directory)
DEFAULT_SOURCES = (
    Path("data/Bandai-Namco-Research-Motiondataset"),
    Path("data/bandai-namco-motion-bvh.tar.xz"),
)
ARCHIVES = (".tar.xz", ".tar.gz", ".tgz", ".tar", ".zip")
LABEL_COLUMNS = ("file", "action", "style")  # and optionally caption
HEADER = "file,action,style[,caption]"
SHOWN_REASONS = 3  # reasons quoted when no clip converts


@dataclass(frozen=True)
class ClipLabel:
    path: str
    clip_id: str
    action: str
    style: str
    captions: tuple[str, ...] = ()  # given captions (label files may carry their own)
    file: str = ""  # the path as the user knows it, for messages


def default_source() -> Path:
    for candidate in DEFAULT_SOURCES:
        if candidate.exists():
            return candidate
    raise FileNotFoundError(
        f"no --source given and no Bandai data at {DEFAULT_SOURCES[0]} or {DEFAULT_SOURCES[1]}: clone "
        f"{BANDAI_REPOSITORY} into {DEFAULT_SOURCES[0]}, or pass --source with a folder of BVH files "
        "or an archive of them (.tar.xz, .tar.gz, .zip)"
    )


def _skipped_path(rel: Path) -> bool:
    """Hidden folders (.git) and the resource forks macOS puts in archives hold no motion."""
    return any(part.startswith(".") or part == "__MACOSX" for part in rel.parts)


def list_bvh(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix.lower() == ".bvh" and p.is_file()
                  and not _skipped_path(p.relative_to(folder)))


def _extract(source: Path, dest: Path) -> None:
    """The .bvh members of an archive, keeping their folders (names may repeat across folders)."""
    try:
        if source.name.lower().endswith(".zip"):
            with zipfile.ZipFile(source) as zf:
                members = [m for m in zf.infolist() if m.filename.lower().endswith(".bvh") and not m.is_dir()]
                for m in tqdm(members, desc="extract", unit="file"):
                    zf.extract(m, dest)  # zipfile drops absolute and '..' parts of member names
            return
        with tarfile.open(source, _tar_mode(source.name)) as tar:
            members = [m for m in tar.getmembers() if m.name.lower().endswith(".bvh") and m.isfile()]
            for m in tqdm(members, desc="extract", unit="file"):
                tar.extract(m, dest, filter="data")
    except (tarfile.TarError, zipfile.BadZipFile, EOFError, lzma.LZMAError, zlib.error, OSError) as e:
        why = str(e).splitlines()[0].rstrip(":") if str(e) else type(e).__name__
        raise ValueError(
            f"{source}: cannot read the archive ({why}); check the download, or unpack it and pass the folder"
        ) from None


def _tar_mode(name: str) -> str:
    """By the name, so that a damaged archive gets its own compressor's error."""
    name = name.lower()
    return "r:xz" if name.endswith(".xz") else "r:gz" if name.endswith((".gz", ".tgz")) else "r:"


def open_source(source: Path, work: Path) -> Path:
    """The folder to search for BVH files: `source` itself, or an archive unpacked into `work`."""
    if not source.exists():
        raise FileNotFoundError(
            f"{source}: no such folder or archive; --source takes a folder of BVH files (searched "
            f"recursively), a {'/'.join(ARCHIVES)} archive, or a clone of {BANDAI_REPOSITORY}"
        )
    if source.is_dir():
        return source
    if not source.name.lower().endswith(ARCHIVES):
        raise ValueError(
            f"{source}: not a folder or an archive ({', '.join(ARCHIVES)}); pass a folder of BVH files or an "
            "archive of them"
        )
    dest = work / "extracted"
    _extract(source, dest)
    return dest


def bandai_labels(files: list[Path], root: Path) -> tuple[list[ClipLabel], list[str]]:
    """Labels from Bandai's file names, dataset-N_{content}_{style}_{id}.bvh; and the files
    not named so."""
    out, other = [], []
    for f in files:
        rel = f.relative_to(root).as_posix()
        parts = f.stem.split("_")
        if len(parts) != 4 or not all(parts) or not re.fullmatch(r"dataset-\d+", parts[0]):
            other.append(rel)
            continue
        out.append(ClipLabel(str(f), f.stem, parts[1], parts[2], file=rel))
    return out, other


def _read_label_rows(label_file: Path) -> list[tuple[int, dict[str, str]]]:
    """(line number, row) for every non-blank row; one-line errors for the file's faults."""
    try:
        text = label_file.read_text(encoding="utf-8-sig")  # -sig: spreadsheets write a BOM
    except FileNotFoundError:
        raise FileNotFoundError(f"{label_file}: no such label file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{label_file}: not UTF-8 text; save it as CSV UTF-8") from None
    reader = csv.reader(io.StringIO(text))
    try:
        header = next((r for r in reader if any(c.strip() for c in r)), None)
        if header is None:
            raise ValueError(f"{label_file}: empty; its first line must be the header {HEADER}")
        cols = [c.strip().lower() for c in header]
        missing = [c for c in LABEL_COLUMNS if c not in cols]
        if missing:
            semicolons = "; save it comma-separated" if len(header) == 1 and ";" in header[0] else ""
            raise ValueError(
                f"{label_file}: missing column(s) {', '.join(missing)}; the header must be {HEADER} "
                f"(it is {','.join(header)}){semicolons}"
            )
        unknown = [c for c in cols if c not in (*LABEL_COLUMNS, "caption")]
        repeated = sorted({c for c in cols if cols.count(c) > 1})
        if unknown or repeated:
            raise ValueError(
                f"{label_file}: {'unknown' if unknown else 'repeated'} column(s) "
                f"{', '.join(unknown or repeated)}; the header must be {HEADER}"
            )
        rows = []
        for row in reader:
            if not any(c.strip() for c in row):
                continue
            line = reader.line_num
            if len(row) != len(cols):
                raise ValueError(
                    f"{label_file} line {line}: {len(row)} fields where the header has {len(cols)} "
                    f"({','.join(cols)}); put a caption that holds commas in double quotes"
                )
            rows.append((line, {c: v.strip() for c, v in zip(cols, row, strict=True)}))
    except csv.Error as e:
        raise ValueError(f"{label_file} line {reader.line_num}: {e}") from None
    return rows


def _check_row(label_file: Path, line: int, row: dict[str, str]) -> None:
    for c in LABEL_COLUMNS:
        if not row[c]:
            raise ValueError(f"{label_file} line {line}: empty {c}")
    cap = row.get("caption", "")
    if "#" in cap or "\n" in cap or "\r" in cap:
        raise ValueError(
            f"{label_file} line {line}: the caption holds '#' or a line break, which the HumanML3D "
            "text files cannot; reword it"
        )


class _FileIndex:
    """Finds a label file's entry among the source's BVH files: by path, else by unique name."""

    def __init__(self, root: Path, files: list[Path], shown_as: Path):
        self.shown_as = shown_as
        self.by_path = {f.relative_to(root).as_posix(): f for f in files}
        self.by_name: dict[str, list[Path]] = {}
        for f in files:
            self.by_name.setdefault(f.name, []).append(f)
            self.by_name.setdefault(f.stem, []).append(f)

    def find(self, entry: str, where: str) -> Path:
        key = entry.replace("\\", "/").removeprefix("./")
        for k in (key, f"{key}.bvh"):
            if k in self.by_path:
                return self.by_path[k]
        hits = self.by_name.get(Path(key).name, [])
        if len(hits) == 1:
            return hits[0]
        if hits:
            raise ValueError(f"{where}: {entry} matches {len(hits)} files under {self.shown_as}; give its "
                             "path relative to --source")
        raise ValueError(f"{where}: no file {entry} under {self.shown_as} (paths are relative to --source)")


def csv_labels(
    root: Path, label_file: Path, files: list[Path], shown_as: Path | None = None
) -> tuple[list[ClipLabel], list[str]]:
    """A label file with columns file,action,style (and optionally caption; repeat a file's row
    for more captions); and the BVH files it does not list."""
    index = _FileIndex(root, files, shown_as or root)
    labels: dict[Path, ClipLabel] = {}
    first_line: dict[Path, int] = {}
    for line, row in _read_label_rows(label_file):
        where = f"{label_file} line {line}"
        _check_row(label_file, line, row)
        path = index.find(row["file"], where)
        caption = (row["caption"],) if row.get("caption") else ()
        prev = labels.get(path)
        if prev and (prev.action, prev.style) != (row["action"], row["style"]):
            raise ValueError(
                f"{where}: {row['file']} is {row['action']}/{row['style']} here but "
                f"{prev.action}/{prev.style} on line {first_line[path]}; repeat a file only to add captions"
            )
        first_line.setdefault(path, line)
        labels[path] = ClipLabel(
            str(path),
            path.stem,
            row["action"],
            row["style"],
            (prev.captions if prev else ()) + caption,
            path.relative_to(root).as_posix(),
        )
    listed = set(labels)
    return list(labels.values()), [f.relative_to(root).as_posix() for f in files if f not in listed]


def _check_unique_ids(labels: list[ClipLabel]) -> None:
    seen: dict[str, ClipLabel] = {}
    for lab in labels:
        if lab.clip_id in seen:
            raise ValueError(
                f"two clips would share the id {lab.clip_id}: {seen[lab.clip_id].file} and {lab.file}; "
                "rename one (motion ids are file names without the folder)"
            )
        seen[lab.clip_id] = lab


def find_clips(source: Path, work: Path, label_file: Path | None) -> tuple[list[ClipLabel], list[str]]:
    """The labelled clips of `source`, and the BVH files left out (unlabelled)."""
    root = open_source(source, work)
    files = list_bvh(root)
    if not files:
        raise FileNotFoundError(
            f"{source}: no .bvh files in it (searched every subfolder); pass --source with the folder "
            "or archive that holds the clips"
        )
    if label_file:
        labels, left_out = csv_labels(root, label_file, files, source)
        if not labels:
            raise ValueError(f"{label_file}: lists no clips; add rows {HEADER}")
    else:
        labels, left_out = bandai_labels(files, root)
        if not labels:
            raise FileNotFoundError(
                f"{source}: no BVH files named like dataset-N_action_style_id.bvh; "
                f"pass --labels labels.csv (columns {HEADER})"
            )
    _check_unique_ids(labels)
    return labels, left_out


def check_captions(labels: list[ClipLabel], phrasings: Phrasings, label_file: Path | None) -> None:
    """Every clip without a given caption needs phrasings for its action and style: say which
    is missing, for which file, and both ways to fix it, before any work is done."""
    give = (
        f"give it a caption in {label_file}"
        if label_file
        else f"give it captions in a label file (--labels labels.csv, columns {HEADER})"
    )
    for lab in labels:
        if lab.captions:
            continue
        for kind, name in (("action", lab.action), ("style", lab.style)):
            if name not in (phrasings.actions if kind == "action" else phrasings.styles):
                raise MissingPhrasings(
                    f"{lab.file}: {kind} {name!r} has no phrasings and the clip no caption: {give}, "
                    f"or write phrasings for {name!r} under '{kind}s' in a file passed with --phrasings "
                    "(see docs/OWN_DATA.md)"
                )


def check_out(out: Path) -> None:
    """Only a folder made by prepare-data (or an empty one) may be replaced."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: is a file; --out must name a folder for the corpus")
    if out.is_dir() and any(out.iterdir()) and not (out / "report.json").is_file():
        raise ValueError(
            f"{out}: exists and is not a corpus made by mlct prepare-data (it has no report.json); "
            "pass another --out, or empty it first"
        )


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


def _window_captions(
    lab: ClipLabel, mid: str, mirrored: bool, count: int, seed: int, phrasings: Phrasings
) -> list[str]:
    """Given captions as given; else written from phrasings. A mirror's are its mirrored
    action's (walk-left for walk-right), or, for an action whose mirror has no phrasings, the
    same words with left and right swapped."""
    if lab.captions:
        return [swap_left_right(c) for c in lab.captions] if mirrored else list(lab.captions)
    if not mirrored:
        return captions_for(mid, lab.action, lab.style, count, seed, phrasings)
    action = mirror_action(lab.action)
    if action in phrasings.actions:
        return captions_for(mid, action, lab.style, count, seed, phrasings)
    return [swap_left_right(c) for c in captions_for(mid, lab.action, lab.style, count, seed, phrasings)]


def _first_line(e: Exception) -> str:
    return str(e).splitlines()[0] if str(e) else type(e).__name__


def process_clip(
    lab: ClipLabel,
    mirror: bool,
    caption_count: int,
    seed: int,
    smap: SkeletonMap | None = None,
    phrasings: Phrasings = BUILTIN,
) -> dict:
    """Worker: one clip -> its windows, or the reason it was skipped."""
    try:
        joints, used = convert_bvh(lab.path, FPS, smap)
    except (BVHError, OSError) as e:
        return {"clip": lab.clip_id, "file": lab.file, "error": _first_line(e)}
    except Exception as e:  # a file no check foresaw must not end the whole run
        reason = f"cannot convert ({type(e).__name__}: {_first_line(e)})"
        return {"clip": lab.clip_id, "file": lab.file, "error": reason}
    wins = _windows(joints)
    if not wins:
        return {
            "clip": lab.clip_id,
            "file": lab.file,
            "error": f"too short: {len(joints) - 1} frames at {FPS} fps (< {MIN_FRAMES}, 1 s)",
        }
    items = []
    variants = [(False, lab.action)] + ([(True, mirror_action(lab.action))] if mirror else [])
    for w_idx, w in enumerate(wins):
        for mirrored, action in variants:
            j = canonicalize(_mirror(w) if mirrored else w)
            feats = joints_to_features(j)
            mid = ("M" if mirrored else "") + f"{lab.clip_id}_{w_idx:02d}"
            items.append(
                {
                    "id": mid,
                    "joints": j.astype(np.float32),
                    "features": feats,
                    "captions": _window_captions(lab, mid, mirrored, caption_count, seed, phrasings),
                    "action": action,
                    "style": lab.style,
                    "mirrored": mirrored,
                    "window": w_idx,
                }
            )
    return {"clip": lab.clip_id, "items": items, "skeleton": used.name}


def _write_item(work: Path, it: dict) -> None:
    np.save(work / "new_joints" / f"{it['id']}.npy", it["joints"])
    np.save(work / "new_joint_vecs" / f"{it['id']}.npy", it["features"])
    lines = [f"{c}#{pos_tokens(c)}#0.0#0.0" for c in it["captions"]]
    (work / "texts" / f"{it['id']}.txt").write_text("\n".join(lines) + "\n")


def _nothing_converted(skipped: list[dict], found: int) -> ValueError:
    """One line: the first few distinct reasons, each with the first file it stopped."""
    files_by_reason: dict[str, list[str]] = {}
    for s in skipped:
        files_by_reason.setdefault(s["reason"], []).append(s["file"])
    shown = []
    for reason, files in list(files_by_reason.items())[:SHOWN_REASONS]:
        more = f" and {len(files) - 1} more" if len(files) > 1 else ""
        shown.append(f"{files[0]}{more}: {reason}")
    rest = len(files_by_reason) - SHOWN_REASONS
    tail = f" (and {rest} more reason{'s' if rest > 1 else ''}, listed above)" if rest > 0 else ""
    return ValueError(f"0 of {found} clips converted: {'; '.join(shown)}{tail}")


def _swap_into_place(work: Path, out: Path) -> None:
    """The old corpus survives until the new one is complete."""
    if out.exists():
        old = out.with_name(f".{out.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        out.rename(old)
        work.rename(out)
        shutil.rmtree(old)
    else:
        work.rename(out)


def prepare(
    source: Path | None,
    out: Path,
    label_file: Path | None = None,
    seed: int = 0,
    mirror: bool = True,
    caption_count: int = 3,
    workers: int = 2,
    limit: int | None = None,
    skeleton: str | Path | None = None,
    phrasings_file: Path | None = None,
) -> dict:
    """Build the corpus at `out` from `source` (None: the Bandai data under data/, if there).
    `skeleton`: a mapping file (or shipped mapping name) for every clip; None: each clip's
    shipped mapping is detected. `phrasings_file`: phrasings on top of the built-in ones."""
    source = default_source() if source is None else source
    out = out.resolve()
    check_out(out)
    smap = SkeletonMap.load(skeleton) if skeleton else None
    phrasings = BUILTIN.merged(read_phrasings(phrasings_file)) if phrasings_file else BUILTIN
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.building-", dir=out.parent))
    try:
        labels, left_out = find_clips(source, work, label_file)
        if limit:
            labels = labels[:limit]
        check_captions(labels, phrasings, label_file)
        if left_out:
            tqdm.write(
                f"left out {len(left_out)} BVH file(s) "
                f"{'not in ' + str(label_file) if label_file else 'not named dataset-N_action_style_id'} "
                f"(first: {left_out[0]})"
            )
        splits = split_clips(labels, seed)
        for sub in ("new_joints", "new_joint_vecs", "texts"):
            (work / sub).mkdir()
        skipped, records, skeletons = [], [], Counter()
        with ProcessPoolExecutor(max_workers=workers) as pool:
            n = len(labels)
            futures = pool.map(
                process_clip,
                labels,
                [mirror] * n,
                [caption_count] * n,
                [seed] * n,
                [smap] * n,
                [phrasings] * n,
                chunksize=8,
            )
            for res in tqdm(futures, total=n, desc="convert", unit="clip"):
                if "error" in res:
                    skipped.append({"clip": res["clip"], "file": res["file"], "reason": res["error"]})
                    tqdm.write(f"skipped {res['file']}: {res['error']}")
                    continue
                skeletons[res["skeleton"]] += 1
                for it in res["items"]:
                    _write_item(work, it)
                    records.append(
                        {k: it[k] for k in ("id", "action", "style", "mirrored", "window")}
                        | {
                            "clip": res["clip"],
                            "split": splits[res["clip"]],
                            "frames": int(len(it["features"])),
                        }
                    )
        if not records:
            raise _nothing_converted(skipped, len(labels))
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
            "labels": str(label_file) if label_file else "file names",
            "skeleton": smap.describe() if smap else "detected",
            "phrasings": phrasings.source,
            "seed": seed,
            "mirror": mirror,
            "fps": FPS,
            "max_frames": MAX_FRAMES,
            "min_frames": MIN_FRAMES,
            "clips_found": len(labels),
            "clips_converted": len({r["clip"] for r in records}),
            "clips_skipped": len(skipped),
            "clips_with_given_captions": sum(bool(lab.captions) for lab in labels),
            "skeletons": dict(sorted(skeletons.items())),
            "left_out": left_out,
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
        _swap_into_place(work, out)
        return report
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
