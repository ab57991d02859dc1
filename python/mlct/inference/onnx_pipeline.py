"""Text -> motion with the exported ONNX models and mlct.models.sampler: the Python twin of the web worker.

It reads only public/models/ (manifest.json, the .onnx files, tokenizer.json), so running it
also checks the export. Every constant comes from the manifest (docs/CONTRACT.md); the
sampler and the seeded noise are mlct.models.sampler and mlct.inference.noise, shared with training.
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import time
import unicodedata
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort
from tokenizers import Tokenizer

from mlct.inference import noise
from mlct.inference.understanding import LabelTable, Understanding, table_from_manifest, understand
from mlct.models import sampler

MODEL_KEYS = ("text_encoder", "cluster", "denoiser", "decoder")
MODEL_INPUTS = {  # docs/CONTRACT.md, "ONNX models"
    "text_encoder": ("input_ids", "attention_mask"),
    "cluster": ("embedding",),
    "denoiser": ("sample", "timestep", "embedding", "omega", "reference"),
    "decoder": ("latent", "length"),
}
FORMAT_VERSION = 1
GRID_TOLERANCE = 1e-9  # the manifest's grid is float64 JSON; anything looser means other constants
HASH_CHUNK_BYTES = 1 << 20


def is_blank(prompt: str) -> bool:
    """True when the prompt has nothing the text encoder reads: only whitespace, control characters
    (NUL, ...) and invisible format characters (zero-width spaces and joiners, BOM). The tokenizer
    drops them all, so such a prompt already embeds as the empty string; saying so keeps the label
    honest."""
    return all(ch.isspace() or unicodedata.category(ch) in ("Cc", "Cf") for ch in prompt)


class ModelFileError(ValueError):
    """A file in the models folder is missing, truncated, changed or does not fit the contract."""


class ControlError(ValueError):
    """A generation parameter is outside the range the manifest allows; the message names the range."""


@dataclass(frozen=True)
class Tokens:
    input_ids: np.ndarray  # (1, L) int64, [CLS] ... [SEP]
    attention_mask: np.ndarray  # (1, L) int64
    truncated: bool  # the prompt had more than max_tokens tokens and was cut


@dataclass(frozen=True)
class Timings:
    """Wall-clock milliseconds per stage of one generation."""

    text_ms: float
    cluster_ms: float
    denoiser_ms: tuple[float, ...]  # one per denoiser call (= nfe)
    decode_ms: float
    total_ms: float  # includes tokenising, noise and sampler arithmetic

    def rows(self) -> list[tuple[str, float]]:
        """(stage, ms) pairs in pipeline order, for tables."""
        steps = [(f"denoiser step {k + 1}", ms) for k, ms in enumerate(self.denoiser_ms)]
        return [
            ("text encoder", self.text_ms),
            ("cluster", self.cluster_ms),
            *steps,
            ("decoder", self.decode_ms),
            ("total", self.total_ms),
        ]


@dataclass(frozen=True)
class Result:
    joints: np.ndarray  # (T, 22, 3) float32 metres, Y up
    latent: np.ndarray  # (n, d) float32, the sampler's final z0
    embedding: np.ndarray  # (1, 384) float32, the text condition c the models ran on
    timings: Timings
    unconditional: bool  # the prompt was empty: the model ran on the empty-string embedding
    truncated: bool  # the prompt was cut to manifest.text.max_tokens
    trace: sampler.SampleTrace  # every denoiser input and output, for test vectors
    # what the model understood of the prompt (None: no label table, or the prompt was empty, or
    # understanding was turned off); when set, `embedding` is its anchor, not the prompt's embedding
    understanding: Understanding | None = None

    @property
    def frames(self) -> int:
        return int(self.joints.shape[0])


def denoiser_step(
    session: ort.InferenceSession, embedding: np.ndarray, omega: float, reference: np.ndarray
) -> Callable[[np.ndarray, float], np.ndarray]:
    """One exported denoiser step as the sampler's denoise(x, t), with the condition (c, omega, I)
    bound; batch-shaped x in, batch-shaped x0 out."""
    omega_in = np.asarray([omega], dtype=np.float32)

    def denoise(x: np.ndarray, t: float) -> np.ndarray:
        feeds = {
            "sample": x,
            "timestep": np.asarray([t], dtype=np.float32),
            "embedding": embedding,
            "omega": omega_in,
            "reference": reference,
        }
        return session.run(None, feeds)[0]

    return denoise


def load_manifest(models_dir: Path) -> dict:
    path = models_dir / "manifest.json"
    if not path.is_file():
        raise ModelFileError(f"{path}: missing (the export writes it with the .onnx files)")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelFileError(f"{path}: not valid JSON ({e})") from None
    if manifest.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: format_version {manifest.get('format_version')!r}, this code reads {FORMAT_VERSION}"
        )
    for section in ("motion", "latent", "text", "sampler", "controls", "models"):
        if not isinstance(manifest.get(section), dict):
            raise ModelFileError(f"{path}: section '{section}' is missing")
    missing = [k for k in MODEL_KEYS if k not in manifest["models"]]
    if missing:
        raise ModelFileError(f"{path}: models lacks {missing}")
    return manifest


def models_fingerprint(manifest: dict) -> dict[str, str]:
    """What a measurement of a models folder depends on: each model's sha256 and a hash of the label
    table (its anchors are what a pairs motion is generated from). A number stored for the page is
    shown only while the folder still has this fingerprint."""
    prints = {key: str(entry.get("sha256", "")) for key, entry in sorted(manifest["models"].items())}
    table = json.dumps(manifest.get("understanding"), sort_keys=True, separators=(",", ":"))
    return prints | {"understanding": hashlib.sha256(table.encode("utf-8")).hexdigest()}


def sibling_file(models_dir: Path, name: object, what: str) -> Path:
    """The file `name` beside the manifest; a name with a folder part is refused, never followed."""
    if not isinstance(name, str) or not name or Path(name).name != name or name.startswith("."):
        raise ModelFileError(
            f"{models_dir / 'manifest.json'}: {what} must be a plain file name, got {name!r}"
        )
    path = models_dir / name
    if not path.is_file():
        raise ModelFileError(f"{path}: missing ({what} in manifest.json)")
    return path


def verify_model_file(models_dir: Path, key: str, entry: dict) -> Path:
    """Check a model file's byte size and sha256 against the manifest before anything loads it."""
    path = sibling_file(models_dir, entry.get("file"), f"models.{key}.file")
    size = path.stat().st_size
    if size != entry.get("bytes"):
        raise ModelFileError(
            f"{path}: {size} bytes, manifest says {entry.get('bytes')} (truncated or replaced?)"
        )
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(HASH_CHUNK_BYTES), b""):
            digest.update(chunk)
    if digest.hexdigest() != str(entry.get("sha256", "")).lower():
        raise ModelFileError(
            f"{path}: sha256 {digest.hexdigest()} differs from the manifest's {entry.get('sha256')} "
            "(file changed)"
        )
    return path


def schedule_from_manifest(constants: dict) -> sampler.Schedule:
    """The sampler schedule from manifest.sampler, refusing a grid that its own constants do not give."""
    fields = ("beta0", "beta1", "eps", "T", "N", "rho", "eta", "time_scale")
    try:
        schedule = sampler.Schedule(**{k: constants[k] for k in fields})
        grid = np.asarray(constants["grid"], dtype=np.float64)
    except KeyError as e:
        raise ModelFileError(f"manifest.json: sampler.{e.args[0]} is missing") from None
    if grid.shape != (schedule.N,) or np.max(np.abs(grid - np.asarray(schedule.grid))) > GRID_TOLERANCE:
        raise ModelFileError(
            "manifest.json: sampler.grid is not the grid its constants (eps, T, N, rho) give"
        )
    return schedule


class OnnxPipeline:
    """Loads and verifies public/models once; generate() is then safe to call from many threads."""

    def __init__(self, models_dir: str | Path, threads: int | None = None) -> None:
        self.models_dir = Path(models_dir)
        self.manifest = load_manifest(self.models_dir)
        self.schedule = schedule_from_manifest(self.manifest["sampler"])
        self.controls: dict[str, dict] = self.manifest["controls"]
        motion, latent, text = self.manifest["motion"], self.manifest["latent"], self.manifest["text"]
        self.fps = float(motion["fps"])
        self.frame_range = (int(motion["min_frames"]), int(motion["max_frames"]))
        self.joint_names: list[str] = list(motion["joint_names"])
        self.parents: list[int] = [int(p) for p in motion["parents"]]
        self.rest_pose = np.asarray(motion["rest_pose"], dtype=np.float64)
        self.latent_shape = (int(latent["tokens"]), int(latent["dim"]))
        self.max_tokens = int(text["max_tokens"])
        self.unconditional_prompt = str(text.get("unconditional_prompt", ""))
        self.examples: list[str] = list(self.manifest.get("examples", []))
        entry = self.manifest.get("understanding")
        self.labels: LabelTable | None = None if entry is None else table_from_manifest(entry)

        # 1. every model file verified before onnxruntime parses any of them
        paths = {
            key: verify_model_file(self.models_dir, key, self.manifest["models"][key]) for key in MODEL_KEYS
        }
        # 2. tokenizer: one copy truncates like the web worker, one counts the untruncated length
        tokenizer_path = sibling_file(self.models_dir, text.get("tokenizer"), "text.tokenizer")
        self._tokenizer = Tokenizer.from_file(str(tokenizer_path))
        self._tokenizer.no_padding()  # tokenizer.json ships with fixed padding to 128; the models want none
        self._tokenizer.enable_truncation(max_length=self.max_tokens)
        self._counter = Tokenizer.from_file(str(tokenizer_path))
        self._counter.no_padding()
        self._counter.no_truncation()
        # 3. sessions, checked against the contract's input names
        options = ort.SessionOptions()
        options.log_severity_level = 3  # onnxruntime's warnings about unused initialisers are noise here
        if threads is not None:
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
        self._sessions = {key: self._session(key, path, options) for key, path in paths.items()}

    @staticmethod
    def _session(key: str, path: Path, options: ort.SessionOptions) -> ort.InferenceSession:
        try:
            session = ort.InferenceSession(
                str(path), sess_options=options, providers=["CPUExecutionProvider"]
            )
        except Exception as e:  # onnxruntime raises its own exception types per failure
            raise ModelFileError(f"{path}: onnxruntime cannot load it ({e})") from None
        names = tuple(i.name for i in session.get_inputs())
        if sorted(names) != sorted(MODEL_INPUTS[key]):
            raise ModelFileError(f"{path}: inputs {list(names)}, the contract says {list(MODEL_INPUTS[key])}")
        return session

    # ------------------------------------------------------------------ inputs
    def tokenize(self, prompt: str) -> Tokens:
        if not isinstance(prompt, str):
            raise ControlError(f"prompt must be text, got {type(prompt).__name__}")
        encoding = self._tokenizer.encode(prompt)
        return Tokens(
            input_ids=np.asarray([encoding.ids], dtype=np.int64),
            attention_mask=np.asarray([encoding.attention_mask], dtype=np.int64),
            truncated=len(encoding.overflowing) > 0,
        )

    def count_tokens(self, prompt: str) -> int:
        """Tokens the prompt needs, [CLS] and [SEP] included, before truncation."""
        return len(self._counter.encode(prompt).ids)

    def frames_for(self, seconds: float) -> int:
        lo, hi = self.frame_range
        return min(max(int(round(seconds * self.fps)), lo), hi)

    def check_controls(
        self, nfe: object, omega: object, seconds: object, seed: object
    ) -> tuple[int, float, float, int]:
        """Validated (nfe, omega, seconds, seed); ControlError names the allowed range."""
        return (
            _integer("nfe", nfe, self.controls["nfe"]),
            _real("omega", omega, self.controls["omega"]),
            _real("seconds", seconds, self.controls["seconds"]),
            _integer("seed", seed, self.controls["seed"]),
        )

    # ------------------------------------------------------------------ generation
    def embed(self, prompt: str) -> np.ndarray:
        """The text encoder's (1, D) embedding of a prompt, as generate() computes it."""
        tokens = self.tokenize(prompt)
        (embedding,) = self._run(
            "text_encoder", input_ids=tokens.input_ids, attention_mask=tokens.attention_mask
        )
        return embedding

    def understand(self, embedding: np.ndarray) -> Understanding:
        """What the label table makes of an embedding (mlct.inference.understanding)."""
        if self.labels is None:
            raise ModelFileError(
                f"{self.models_dir}/manifest.json has no label table; run `mlct label-table`"
            )
        return understand(embedding, self.labels)

    def generate(
        self, prompt: str, nfe: int, omega: float, seconds: float, seed: int, understood: bool = True
    ) -> Result:
        """Algorithm 2 on the ONNX models: prompt -> (T, J, 3) joints, T = seconds x fps.
        understood: the denoiser gets the anchor of the (action, style) the label table recognises in
        the prompt (docs/TEXT.md) when the manifest has a table; False: the prompt's own embedding."""
        start = time.perf_counter()
        nfe, omega, seconds, seed = self.check_controls(nfe, omega, seconds, seed)
        unconditional = isinstance(prompt, str) and is_blank(prompt)
        tokens = self.tokenize(self.unconditional_prompt if unconditional else prompt)
        # 1. text -> c (1, 384)
        (embedding,), text_ms = _timed(
            self._run, "text_encoder", input_ids=tokens.input_ids, attention_mask=tokens.attention_mask
        )
        seen = None
        if understood and self.labels is not None and not unconditional:
            seen = understand(embedding, self.labels)
            embedding = seen.conditioning
        # 2. c -> I (1, n, d), once per generation
        (reference,), cluster_ms = _timed(self._run, "cluster", embedding=embedding)
        if reference.shape[1:] != self.latent_shape:
            raise ModelFileError(
                f"cluster returned {reference.shape}, manifest.latent says {self.latent_shape}"
            )
        # 3. consistency sampling: nfe denoiser calls
        trace, step_ms = self._sample(embedding, reference, omega, seed, nfe)
        latent = trace.latent.astype(np.float32)
        # 4. z -> joints (T, J, 3)
        joints, decode_ms = self._decode(latent, self.frames_for(seconds))
        timings = Timings(
            text_ms=text_ms,
            cluster_ms=cluster_ms,
            denoiser_ms=tuple(step_ms),
            decode_ms=decode_ms,
            total_ms=(time.perf_counter() - start) * 1e3,
        )
        return Result(
            joints=joints,
            latent=latent,
            embedding=embedding,
            timings=timings,
            unconditional=unconditional,
            truncated=tokens.truncated,
            trace=trace,
            understanding=seen,
        )

    def generate_from_embedding(
        self, embedding: np.ndarray, nfe: int, omega: float, seconds: float, seed: int
    ) -> np.ndarray:
        """The models after the text encoder, on a given (1, D) condition: (T, J, 3) joints."""
        return self.sample_from_embedding(embedding, nfe, omega, seconds, seed)[0]

    def sample_from_embedding(
        self, embedding: np.ndarray, nfe: int, omega: float, seconds: float, seed: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """As generate_from_embedding, with the sampled latent: ((T, J, 3) joints, (n, d) latent)."""
        nfe, omega, seconds, seed = self.check_controls(nfe, omega, seconds, seed)
        (reference,) = self._run("cluster", embedding=embedding)
        trace, _ = self._sample(embedding, reference, omega, seed, nfe)
        latent = trace.latent.astype(np.float32)
        joints, _ = self._decode(latent, self.frames_for(seconds))
        return joints, latent

    def _sample(
        self, embedding: np.ndarray, reference: np.ndarray, omega: float, seed: int, nfe: int
    ) -> tuple[sampler.SampleTrace, list[float]]:
        step_ms: list[float] = []
        omega_in = np.asarray([omega], dtype=np.float32)

        def denoise(x: np.ndarray, t: float) -> np.ndarray:  # the condition (c, omega, I) bound
            (out,), ms = _timed(
                self._run,
                "denoiser",
                sample=x[None].astype(np.float32),
                timestep=np.asarray([t], dtype=np.float32),
                embedding=embedding,
                omega=omega_in,
                reference=reference,
            )
            step_ms.append(ms)
            return out[0]

        draws = noise.generation_noise(seed, nfe, self.latent_shape)  # one stream, split per step
        nfe_range = (int(self.controls["nfe"]["min"]), int(self.controls["nfe"]["max"]))
        return sampler.sample(self.schedule, denoise, draws, nfe, nfe_range), step_ms

    def _decode(self, latent: np.ndarray, frames: int) -> tuple[np.ndarray, float]:
        (joints,), ms = _timed(
            self._run, "decoder", latent=latent[None], length=np.asarray([frames], np.int64)
        )
        joints = np.ascontiguousarray(joints[0, :frames], dtype=np.float32)
        if joints.shape != (frames, len(self.joint_names), 3):
            raise ModelFileError(
                f"decoder returned {joints.shape}, expected ({frames}, {len(self.joint_names)}, 3)"
            )
        return joints, ms

    def _run(self, key: str, **inputs: np.ndarray) -> list[np.ndarray]:
        return self._sessions[key].run(None, inputs)


def _timed(fn: Callable[..., Sequence[np.ndarray]], *args: object, **kwargs: object) -> tuple[list, float]:
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return list(out), (time.perf_counter() - start) * 1e3


def _integer(name: str, value: object, limits: dict) -> int:
    lo, hi = int(limits["min"]), int(limits["max"])
    ok = isinstance(value, numbers.Integral) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, bool) or not ok or not lo <= value <= hi:
        raise ControlError(f"{name} must be an integer from {lo} to {hi}, got {value!r}")
    return int(value)


def _real(name: str, value: object, limits: dict) -> float:
    lo, hi = float(limits["min"]), float(limits["max"])
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not lo <= value <= hi:
        raise ControlError(f"{name} must be a number from {lo:g} to {hi:g}, got {value!r}")
    return float(value)
