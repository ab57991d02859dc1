"""Text -> motion from a PyTorch stage-2 run (Generator): text embedding -> cluster reference (once)
-> NFE consistency steps (mlct.models.sampler) -> decoder -> features -> joints, or DDIM with
classifier-free guidance for the diffusion baseline. Timings are per component, in milliseconds.
`mlct generate --run` samples through it; the evaluation and the export's vectors
use it directly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from mlct.data.corpus import load_stats
from mlct.data.features import features_to_joints
from mlct.data.skeleton import FPS, MAX_FRAMES, SMPL22
from mlct.inference.noise import generation_noise
from mlct.inference.onnx_pipeline import is_blank
from mlct.models import sampler as S
from mlct.models.cluster import ClusterDictionary
from mlct.models.denoiser import LatentDenoiser
from mlct.models.runs import load_autoencoder, load_checkpoint, read_ct_run
from mlct.models.text import TextEncoder

SECONDS_RANGE = (1.0, MAX_FRAMES / FPS)


@dataclass
class Generation:
    features: list[np.ndarray]  # (T, F) un-normalised, one per prompt
    joints: list[np.ndarray]  # (T, 22, 3)
    latents: np.ndarray  # (B, n, d)
    timings_ms: dict[str, float] = field(default_factory=dict)
    unconditional: list[bool] = field(default_factory=list)
    truncated: list[bool] = field(default_factory=list)


def seconds_to_frames(seconds: float) -> int:
    lo, hi = SECONDS_RANGE
    if not (isinstance(seconds, int | float) and lo <= seconds <= hi):
        raise ValueError(f"seconds must be in [{lo}, {hi}], got {seconds!r}")
    return int(round(seconds * FPS))


class Generator:
    """Loads a stage-2 run (and the autoencoder it names) for sampling on CPU."""

    def __init__(self, ct_run: str | Path, weights: str = "ema", threads: int = 1):
        torch.set_num_threads(threads)
        self.run_dir = Path(ct_run)
        last = self.run_dir / "last.pt"
        if not last.exists():
            raise FileNotFoundError(f"{last} is missing: train it with `mlct train-ct --out {self.run_dir}`")
        ck = load_checkpoint(last)
        self.run = read_ct_run(ck["config"])
        self.schedule = S.Schedule()
        self.model = LatentDenoiser(self.run.model, self.schedule)
        self.model.load_state_dict(ck[weights])
        self.model.eval()
        self.steps_trained = int(ck["step"])
        self.ae, ae_run = load_autoencoder(Path(self.run.ae_run))
        self.mean, self.std = load_stats(ae_run.data)
        self.dictionary = (
            ClusterDictionary.load(self.run_dir / "clusters.npz") if self.run.model.cluster_guidance else None
        )
        self.empty = np.load(self.run_dir / "empty_embedding.npy")
        self.text = TextEncoder()
        self.method = self.run.train.method
        self.omega_range = (self.run.train.omega_min, self.run.train.omega_max)
        self._emb_cache: dict[str, tuple[np.ndarray, bool]] = {}

    def embed(self, texts: list[str], cache: bool = False) -> tuple[np.ndarray, list[bool]]:
        """Caption embeddings; with cache, memoised (benchmarks ask for the same captions often)."""
        if not cache:
            enc, cut = self.text.tokenize(texts)
            return self.text.model(enc["input_ids"], enc["attention_mask"]).numpy(), cut
        todo = sorted({t for t in texts if t not in self._emb_cache})
        if todo:
            enc, cut = self.text.tokenize(todo)
            out = self.text.model(enc["input_ids"], enc["attention_mask"]).numpy()
            for t, e, c in zip(todo, out, cut, strict=True):
                self._emb_cache[t] = (e, c)
        return (
            np.stack([self._emb_cache[t][0] for t in texts]).astype(np.float32),
            [self._emb_cache[t][1] for t in texts],
        )

    @property
    def nfe_range(self) -> tuple[int, int]:
        """The run's own: its sampling config for consistency, DDIM's step range for diffusion."""
        if self.method != "consistency":
            return S.DDIM_STEPS
        return (self.run.sampling.nfe_min, self.run.sampling.nfe_max)

    def check_controls(self, nfe: int, omega: float) -> None:
        lo, hi = self.nfe_range
        if not (isinstance(nfe, int) and lo <= nfe <= hi):
            raise ValueError(f"nfe must be an integer in [{lo}, {hi}], got {nfe!r}")
        olo, ohi = self.omega_range
        if not (isinstance(omega, int | float) and olo <= omega <= ohi):
            raise ValueError(f"omega must be in [{olo}, {ohi}], got {omega!r}")

    @torch.no_grad()
    def generate(
        self,
        texts: list[str],
        lengths: list[int],
        nfe: int | None = None,
        omega: float | None = None,
        seed: int = 0,
        cache_text: bool = False,
    ) -> Generation:
        """nfe and omega default to the run's (sampling.nfe, train.omega). cache_text memoises caption
        embeddings (for benchmarks over repeated captions; leave it off when timing, so that text_ms
        measures the encoder)."""
        t0 = time.perf_counter()
        uncond = [is_blank(t) for t in texts]
        emb, truncated = self.embed([t.strip() for t in texts], cache_text)
        emb[np.array(uncond)] = self.empty
        text_ms = 1000 * (time.perf_counter() - t0)
        out = self.generate_from_embeddings(emb, lengths, nfe, omega, seed)
        out.timings_ms = {"text_ms": text_ms} | out.timings_ms
        out.timings_ms["total_ms"] += text_ms
        out.unconditional, out.truncated = uncond, truncated
        return out

    @torch.no_grad()
    def generate_from_embeddings(
        self, emb: np.ndarray, lengths: list[int], nfe: int | None = None, omega: float | None = None,
        seed: int = 0,
    ) -> Generation:
        """The models after the text encoder, on given (B, D) conditions (e.g. the label table's
        anchors): Algorithm 2 (or DDIM for a diffusion run), then the decoder."""
        nfe = self.run.sampling.nfe if nfe is None else nfe
        omega = self.run.train.omega if omega is None else omega
        self.check_controls(nfe, omega)
        emb = np.ascontiguousarray(emb, dtype=np.float32)
        b = len(emb)
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        ref_np = self.dictionary.reference(emb) if self.dictionary is not None else None
        timings["cluster_ms"] = 1000 * (time.perf_counter() - t0)

        ref = None if ref_np is None else torch.from_numpy(ref_np)
        c = torch.from_numpy(emb)
        om = torch.full((b,), float(omega))
        shape = (b, self.run.model.latent_tokens, self.run.model.latent_dim)
        noise = generation_noise(seed, nfe, shape)
        step_ms: list[float] = []

        def timed(fn):
            def wrapper(x: np.ndarray, t: float) -> np.ndarray:
                s = time.perf_counter()
                out = fn(x, t)
                step_ms.append(1000 * (time.perf_counter() - s))
                return out

            return wrapper

        @timed
        def denoise(x: np.ndarray, t: float) -> np.ndarray:
            return self.model(torch.from_numpy(x), torch.full((b,), t), c, om, ref).clamp(-1, 1).numpy()

        @timed
        def eps_fn(x: np.ndarray, t: float) -> np.ndarray:  # CFG: conditional and empty in one batch
            xx = torch.from_numpy(x).repeat(2, 1, 1)
            cc = torch.cat([c, torch.from_numpy(self.empty).expand(b, -1)])
            rr = None if ref is None else ref.repeat(2, 1, 1)
            e = self.model(xx, torch.full((2 * b,), t), cc, om.repeat(2), rr)
            w = om[:, None, None]
            return ((1 + w) * e[:b] - w * e[b:]).numpy()

        if self.method == "consistency":
            z = S.sample(self.schedule, denoise, noise, nfe, self.nfe_range).latent
        else:
            z = S.ddim_sample(self.schedule, eps_fn, noise, nfe).latent
        for k, ms in enumerate(step_ms):
            timings[f"step{k + 1}_ms"] = ms

        t0 = time.perf_counter()
        lens = torch.tensor(lengths)
        # always decode every query (as the exported decoder does) so both agree to float precision
        norm = self.ae.decode(torch.from_numpy(z.astype(np.float32)), lens).numpy()
        feats = [norm[k, : lengths[k]] * self.std + self.mean for k in range(b)]
        joints = [features_to_joints(f, SMPL22.num_joints) for f in feats]
        timings["decode_ms"] = 1000 * (time.perf_counter() - t0)
        timings["total_ms"] = sum(v for k, v in timings.items())
        return Generation(feats, joints, z.astype(np.float32), timings, [False] * b, [False] * b)


def load_generator(run_dir: str | Path) -> Generator:
    return Generator(run_dir)
