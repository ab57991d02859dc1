"""prepare-data's sources (folders, archives, a Bandai clone, the default) and its failures: each
one line saying what, which file and what to do, and none of them touching an existing corpus."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import tarfile
import zipfile
from pathlib import Path

import pytest

from mlct.cli import main
from mlct.data.bvh import SkeletonMap
from mlct.data.prepare import BANDAI_REPOSITORY, prepare
from mlct.data.skeleton import SMPL22

CLONE_DATA = "dataset/Bandai-Namco-Research-Motiondataset-{}/data"
LFS_POINTER = "version https://git-lfs.github.com/spec/v1\noid sha256:0\nsize 1\n"


def _digest(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "report.json"
    }


@pytest.fixture()
def clone(tmp_path, real_bvh_files) -> Path:
    """Bandai's repository as cloned: its README, .git, cfg and the clips under data/."""
    root = tmp_path / "Bandai-Namco-Research-Motiondataset"
    for f in real_bvh_files:
        data = root / CLONE_DATA.format(f.name.split("_")[0][-1])
        data.mkdir(parents=True, exist_ok=True)
        shutil.copy(f, data / f.name)
        (data / f"{f.stem}.json").write_text("{}")
    (root / "README.md").write_text("Bandai-Namco-Research-Motiondataset\n")
    (root / ".git" / "objects").mkdir(parents=True)
    (root / ".git" / "objects" / "stray.bvh").write_text("not motion")
    (root / "dataset" / "Bandai-Namco-Research-Motiondataset-1" / "cfg").mkdir()
    return root


@pytest.fixture()
def bvh_folder(tmp_path, real_bvh_files) -> Path:
    src = tmp_path / "my_bvh"
    src.mkdir()
    for f in real_bvh_files:
        shutil.copy(f, src / f.name)
    return src


def _one_line(e: pytest.ExceptionInfo) -> str:
    text = str(e.value)
    assert "\n" not in text
    return text


def _fails(exc: type, *args, **kwargs) -> str:
    with pytest.raises(exc) as e:
        prepare(*args, workers=1, **kwargs)
    return _one_line(e)


# --- sources ---


def test_a_bandai_clone_is_read_recursively_and_its_git_folder_skipped(clone, tmp_path):
    rep = prepare(clone, tmp_path / "c", workers=1)
    assert rep["clips_converted"] == 3 and rep["left_out"] == [] and rep["labels"] == "file names"
    assert rep["per_action"] == {"bow": 1, "walk-turn-left": 1, "wave-right-hand": 1}


@pytest.mark.parametrize("kind", ["zip", "tar.gz", "tar.xz"])
def test_an_archive_gives_the_corpus_its_folder_gives(clone, tmp_path, kind):
    archive = tmp_path / f"bandai.{kind}"
    if kind == "zip":
        with zipfile.ZipFile(archive, "w") as zf:
            for p in sorted(clone.rglob("*")):
                zf.write(p, p.relative_to(clone.parent).as_posix())
            zf.writestr("__MACOSX/._dataset-1_bow_active_001.bvh", "resource fork")
    else:
        with tarfile.open(archive, f"w:{kind.split('.')[1]}") as tar:
            tar.add(clone, arcname=clone.name)
    from_folder = tmp_path / "from_folder"
    prepare(clone, from_folder, workers=1)
    rep = prepare(archive, tmp_path / "from_archive", workers=1)
    assert rep["source"] == str(archive) and rep["clips_converted"] == 3
    assert _digest(tmp_path / "from_archive") == _digest(from_folder)
    assert not list(tmp_path.glob(".from_archive.building-*"))  # the unpacked files went with it


def test_the_default_source_is_the_bandai_data_under_data(clone, tmp_path, monkeypatch):
    work = tmp_path / "project"
    (work / "data").mkdir(parents=True)
    shutil.move(clone, work / "data" / clone.name)
    monkeypatch.chdir(work)
    rep = prepare(None, work / "data" / "bandai-hml", workers=1)
    assert rep["source"] == "data/Bandai-Namco-Research-Motiondataset" and rep["clips_converted"] == 3


def test_no_default_source_says_where_to_get_the_data(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _fails(FileNotFoundError, None, tmp_path / "c") == (
        "no --source given and no Bandai data at data/Bandai-Namco-Research-Motiondataset or "
        f"data/bandai-namco-motion-bvh.tar.xz: clone {BANDAI_REPOSITORY} into "
        "data/Bandai-Namco-Research-Motiondataset, or pass --source with a folder of BVH files or an archive "
        "of them (.tar.xz, .tar.gz, .zip)"
    )


def test_the_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    assert main(["prepare-data", "--source", str(tmp_path / "nope"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"mlct prepare-data: error: {tmp_path / 'nope'}: no such folder or archive;")


# --- sources that do not work ---


def test_missing_source(tmp_path):
    src = tmp_path / "nope"
    assert _fails(FileNotFoundError, src, tmp_path / "c") == (
        f"{src}: no such folder or archive; --source takes a folder of BVH files (searched recursively), a "
        f".tar.xz/.tar.gz/.tgz/.tar/.zip archive, or a clone of {BANDAI_REPOSITORY}"
    )


def test_empty_folder(tmp_path):
    src = tmp_path / "empty"
    (src / "sub").mkdir(parents=True)
    (src / "sub" / "notes.txt").write_text("no motion here")
    assert _fails(FileNotFoundError, src, tmp_path / "c") == (
        f"{src}: no .bvh files in it (searched every subfolder); pass --source with the folder or archive "
        "that holds the clips"
    )


def test_a_file_that_is_not_an_archive(tmp_path):
    src = tmp_path / "clips.rar"
    src.write_bytes(b"Rar!")
    assert _fails(ValueError, src, tmp_path / "c") == (
        f"{src}: not a folder or an archive (.tar.xz, .tar.gz, .tgz, .tar, .zip); pass a folder of BVH files "
        "or an archive of them"
    )


def test_a_damaged_archive(tmp_path):
    src = tmp_path / "clips.tar.xz"
    src.write_bytes(b"\x00" * 64)
    assert _fails(ValueError, src, tmp_path / "c") == (
        f"{src}: cannot read the archive (not an lzma file); check the download, or unpack it and pass the "
        "folder"
    )


def test_files_not_named_like_bandais_need_a_label_file(tmp_path, real_bvh_files):
    src = tmp_path / "mine"
    src.mkdir()
    shutil.copy(real_bvh_files[0], src / "jump.bvh")
    shutil.copy(real_bvh_files[0], src / "walk_fast_take_01.bvh")  # four parts, but not Bandai's
    assert _fails(FileNotFoundError, src, tmp_path / "c") == (
        f"{src}: no BVH files named like dataset-N_action_style_id.bvh; pass --labels labels.csv (columns "
        "file,action,style[,caption])"
    )


def test_two_clips_with_one_id(tmp_path, real_bvh_files):
    src = tmp_path / "mine"
    for sub in ("a", "b"):
        (src / sub).mkdir(parents=True)
        shutil.copy(real_bvh_files[0], src / sub / real_bvh_files[0].name)
    name = real_bvh_files[0].name
    assert _fails(ValueError, src, tmp_path / "c") == (
        f"two clips would share the id {real_bvh_files[0].stem}: a/{name} and b/{name}; rename one (motion "
        "ids are file names without the folder)"
    )


# --- label files ---


def _csv(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "labels.csv"
    p.write_text(text)
    return p


def test_label_file_missing(bvh_folder, tmp_path):
    assert _fails(FileNotFoundError, bvh_folder, tmp_path / "c", tmp_path / "labels.csv") == (
        f"{tmp_path / 'labels.csv'}: no such label file"
    )


def test_label_file_missing_columns(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,caption\ndataset-1_bow_active_001.bvh,bow,a person bows\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p}: missing column(s) style; the header must be file,action,style[,caption] "
        "(it is file,action,caption)"
    )


def test_label_file_from_a_spreadsheet_that_separates_with_semicolons(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file;action;style\ndataset-1_bow_active_001.bvh;bow;active\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p}: missing column(s) file, action, style; the header must be file,action,style[,caption] "
        "(it is file;action;style); save it comma-separated"
    )


def test_label_file_unknown_column(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style,captions\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p}: unknown column(s) captions; the header must be file,action,style[,caption]"
    )


def test_label_file_names_a_file_that_is_not_there(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style\ndataset-1_bow_active_001.bvh,bow,active\n\nnope.bvh,jump,normal\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p} line 4: no file nope.bvh under {bvh_folder} (paths are relative to --source)"
    )


def test_label_file_row_with_too_many_fields(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style\ndataset-1_bow_active_001.bvh,bow,active,bows, politely\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p} line 2: 5 fields where the header has 3 (file,action,style); put a caption that holds commas "
        "in double quotes"
    )


def test_label_file_row_with_an_empty_field(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style\ndataset-1_bow_active_001.bvh,,active\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == f"{p} line 2: empty action"


def test_label_file_labels_a_clip_twice_differently(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style\ndataset-1_bow_active_001.bvh,bow,active\n"
                       "dataset-1_bow_active_001.bvh,bow,proud\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p} line 3: dataset-1_bow_active_001.bvh is bow/proud here but bow/active on line 2; repeat a file "
        "only to add captions"
    )


def test_label_file_caption_with_a_hash(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style,caption\ndataset-1_bow_active_001.bvh,bow,active,bows #1\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"{p} line 2: the caption holds '#' or a line break, which the HumanML3D text files cannot; reword it"
    )


def test_an_action_with_neither_caption_nor_phrasings(bvh_folder, tmp_path):
    p = _csv(tmp_path, "file,action,style,caption\ndataset-1_bow_active_001.bvh,bow,active,a person bows\n"
                       "dataset-2_walk-turn-left_normal_001.bvh,forward-jumps,normal,\n")
    assert _fails(ValueError, bvh_folder, tmp_path / "c", p) == (
        f"dataset-2_walk-turn-left_normal_001.bvh: action 'forward-jumps' has no phrasings and the clip no "
        f"caption: give it a caption in {p}, or write phrasings for 'forward-jumps' under 'actions' in a "
        "file passed with --phrasings (see docs/OWN_DATA.md)"
    )


def test_a_style_without_phrasings_in_bandai_names(tmp_path, real_bvh_files):
    src = tmp_path / "mine"
    src.mkdir()
    shutil.copy(real_bvh_files[0], src / "dataset-3_bow_sleepy_001.bvh")
    assert _fails(ValueError, src, tmp_path / "c") == (
        "dataset-3_bow_sleepy_001.bvh: style 'sleepy' has no phrasings and the clip no caption: give it "
        "captions in a label file (--labels labels.csv, columns file,action,style[,caption]), or write "
        "phrasings for 'sleepy' under 'styles' in a file passed with --phrasings (see docs/OWN_DATA.md)"
    )
    (tmp_path / "p.yaml").write_text("styles:\n  sleepy: [sleepily]\n")
    rep = prepare(src, tmp_path / "c", workers=1, phrasings_file=tmp_path / "p.yaml")
    assert rep["clips_converted"] == 1 and rep["phrasings"] == f"built-in + {tmp_path / 'p.yaml'}"


# --- skeletons ---


def test_skeleton_file_missing(bvh_folder, tmp_path):
    assert _fails(FileNotFoundError, bvh_folder, tmp_path / "c", skeleton=tmp_path / "rig.json") == (
        f"{tmp_path / 'rig.json'}: no such mapping file (shipped mappings: bandai, mixamo)"
    )


def test_skeleton_file_not_json(bvh_folder, tmp_path):
    rig = tmp_path / "rig.json"
    rig.write_text('{"name": "rig",\n "joints": {,}}')
    assert _fails(ValueError, bvh_folder, tmp_path / "c", skeleton=rig) == (
        f"{rig}: not valid JSON (line 2: Expecting property name enclosed in double quotes)"
    )


def test_skeleton_file_without_every_joint(bvh_folder, tmp_path):
    rig = tmp_path / "rig.json"
    doc = json.loads((Path(__file__).parents[2] / "python/mlct/data/skeletons/bandai.json").read_text())
    del doc["joints"]["head"], doc["joints"]["neck"]
    doc["joints"]["l_ankel"] = "Foot_L"
    rig.write_text(json.dumps(doc))
    assert _fails(ValueError, bvh_folder, tmp_path / "c", skeleton=rig).startswith(
        f"{rig}: unknown smpl22 joint name(s) l_ankel; the names are pelvis, l_hip, r_hip,"
    )
    del doc["joints"]["l_ankel"]
    rig.write_text(json.dumps(doc))
    assert _fails(ValueError, bvh_folder, tmp_path / "c", skeleton=rig) == (
        f"{rig}: no entry for smpl22 joint(s) neck, head"
    )


def test_a_skeleton_that_does_not_fit_a_clip_skips_it_with_the_joints_it_lacks(bvh_folder, tmp_path):
    lacks = ", ".join(sorted(SkeletonMap.load("mixamo").source_names()))  # every one: Bandai names differ
    reason = f"mapping mixamo names joint(s) the file lacks: {lacks} (for {', '.join(SMPL22.joint_names)})"
    assert _fails(ValueError, bvh_folder, tmp_path / "c", skeleton="mixamo") == (
        f"0 of 3 clips converted: dataset-1_bow_active_001.bvh and 2 more: {reason}"
    )


# --- clips ---


def test_malformed_bvh_names_the_file_and_line(tmp_path, real_bvh_files):
    src = tmp_path / "mine"
    src.mkdir()
    text = real_bvh_files[0].read_text().replace("JOINT Spine", "JOINTT Spine", 1)
    (src / "dataset-1_bow_active_001.bvh").write_text(text)
    line = next(k for k, ln in enumerate(text.splitlines(), 1) if "JOINTT" in ln)
    assert _fails(ValueError, src, tmp_path / "c") == (
        f"0 of 1 clips converted: dataset-1_bow_active_001.bvh: line {line}: unexpected token 'JOINTT' in "
        "HIERARCHY"
    )


def test_nothing_converted_shows_the_first_reasons(tmp_path, real_bvh_files):
    src = tmp_path / "mine"
    src.mkdir()
    good = real_bvh_files[0].read_text()
    frames_line = next(k for k, ln in enumerate(good.splitlines(), 1) if ln.startswith("Frames:"))
    bad = {
        0: good.replace("MOTION", "MOTON"),
        1: good.replace("MOTION", "MOTON"),
        2: re.sub(r"Frames:\s+\d+", "Frames: 0", good),
        3: LFS_POINTER,
        4: "",
        5: "\udcff",
    }
    for k, text in bad.items():
        (src / f"dataset-1_bow_active_00{k}.bvh").write_text(text, errors="surrogateescape")
    assert _fails(ValueError, src, tmp_path / "c") == (
        "0 of 6 clips converted: dataset-1_bow_active_000.bvh and 1 more: no MOTION section; "
        f"dataset-1_bow_active_002.bvh: line {frames_line}: zero-length clip (Frames: 0); "
        "dataset-1_bow_active_003.bvh: a Git LFS pointer, not BVH data: run `git lfs pull` in the repository "
        "it came from (and 2 more reasons, listed above)"
    )


def test_a_git_lfs_pointer_says_to_pull(tmp_path, real_bvh_files):
    src = tmp_path / "mine"
    src.mkdir()
    shutil.copy(real_bvh_files[0], src / real_bvh_files[0].name)
    (src / "dataset-1_bow_active_009.bvh").write_text(LFS_POINTER)
    rep = prepare(src, tmp_path / "c", workers=1)
    assert rep["skipped"] == [{
        "clip": "dataset-1_bow_active_009", "file": "dataset-1_bow_active_009.bvh",
        "reason": "a Git LFS pointer, not BVH data: run `git lfs pull` in the repository it came from",
    }]


# --- the output folder ---


def test_an_output_folder_that_is_not_a_corpus_is_left_alone(bvh_folder, tmp_path):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("precious")
    assert _fails(ValueError, bvh_folder, out) == (
        f"{out}: exists and is not a corpus made by mlct prepare-data (it has no report.json); pass another "
        "--out, or empty it first"
    )
    assert (out / "chapter1.tex").read_text() == "precious" and len(list(out.iterdir())) == 1


def test_an_output_path_that_is_a_file(bvh_folder, tmp_path):
    out = tmp_path / "corpus"
    out.write_text("x")
    assert _fails(ValueError, bvh_folder, out) == f"{out}: is a file; --out must name a folder for the corpus"


@pytest.mark.parametrize("failure", ["labels", "phrasings", "clips", "skeleton"])
def test_no_failure_touches_an_existing_corpus(bvh_folder, tmp_path, failure):
    out = tmp_path / "corpus"
    prepare(bvh_folder, out, workers=1)
    before = _digest(out)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "dataset-1_bow_active_001.bvh").write_text("HIERARCHY\n")
    (tmp_path / "labels.csv").write_text("file,action\n")
    (tmp_path / "p.yaml").write_text("actions: [x]\n")
    args = {
        "labels": (bvh_folder, out, tmp_path / "labels.csv"),
        "phrasings": (bvh_folder, out, None),
        "clips": (bad, out, None),
        "skeleton": (bvh_folder, out, None),
    }[failure]
    kwargs = {"phrasings": {"phrasings_file": tmp_path / "p.yaml"}, "skeleton": {"skeleton": "nope"}}
    kwargs = kwargs.get(failure, {})
    with pytest.raises(ValueError if failure != "skeleton" else FileNotFoundError):
        prepare(*args, workers=1, **kwargs)
    assert _digest(out) == before
    assert not list(tmp_path.glob(".corpus.*"))
