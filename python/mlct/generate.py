"""Text -> motion with the PyTorch checkpoints: `mlct generate "a person waves" --out wave.bvh`.

The same steps as the browser: text embedding -> cluster reference (once) -> NFE consistency
steps (mlct.sampler) -> decoder -> features -> joints. The diffusion baseline runs DDIM with
classifier-free guidance instead. Timings are per component, in milliseconds.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from mlct import SHIPPED_RUN_DIR
from mlct import sampler as S
from mlct.cluster import ClusterDictionary
from mlct.config import build
from mlct.data import load_stats
from mlct.features import features_to_joints
from mlct.models.denoiser import LatentDenoiser
from mlct.noise import generation_noise
from mlct.skeleton import FPS, MAX_FRAMES, SMPL22
from mlct.text import TextEncoder
from mlct.training import load_checkpoint

OUTPUT_FORMATS = (".bvh", ".npy", ".gif", ".mp4")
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
        from mlct.train_ae import load_autoencoder
        from mlct.train_ct import CTRunConfig

        self.run_dir = Path(ct_run)
        last = self.run_dir / "last.pt"
        if not last.exists():
            raise FileNotFoundError(f"{last} is missing: train it with `mlct train-ct --out {self.run_dir}`")
        ck = load_checkpoint(last)
        self.run = build(CTRunConfig, ck["config"])
        self.model = LatentDenoiser(self.run.model)
        self.model.load_state_dict(ck[weights])
        self.model.eval()
        self.steps_trained = int(ck["step"])
        self.ae, ae_run = load_autoencoder(Path(self.run.ae_run))
        self.mean, self.std = load_stats(ae_run.data)
        self.schedule = S.Schedule()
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
        return (1, 8) if self.method == "consistency" else (1, 1000)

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
        nfe: int = 2,
        omega: float = 4.0,
        seed: int = 0,
        cache_text: bool = False,
    ) -> Generation:
        """cache_text memoises caption embeddings (for benchmarks over repeated captions; leave it
        off when timing, so that text_ms measures the encoder)."""
        self.check_controls(nfe, omega)
        b = len(texts)
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        uncond = [not t.strip() for t in texts]
        emb, truncated = self.embed([t.strip() for t in texts], cache_text)
        emb[np.array(uncond)] = self.empty
        timings["text_ms"] = 1000 * (time.perf_counter() - t0)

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
            z = S.sample(self.schedule, denoise, noise, nfe).latent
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
        return Generation(feats, joints, z.astype(np.float32), timings, uncond, truncated)


def write_motion(path: Path, joints: np.ndarray, title: str = "") -> None:
    ext = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    if ext == ".npy":
        np.save(path, joints.astype(np.float32))
    elif ext == ".bvh":
        from mlct.motion_io.bvh_writer import write_bvh

        write_bvh(path, joints, FPS, list(SMPL22.joint_names), list(SMPL22.parents))
    else:
        import imageio.v2 as imageio

        from mlct.render import render_frames, render_strip

        every = 2 if ext == ".gif" else 1
        frames = render_frames(joints, title=title, every=every)
        if ext == ".gif":
            imageio.mimsave(path, frames, duration=every / FPS, loop=0)
        else:
            imageio.mimsave(path, frames, fps=FPS, macro_block_size=1)
        render_strip(joints, path.with_suffix(".png"), title=title)


def _cmd_generate(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() not in OUTPUT_FORMATS:
        raise ValueError(f"--out must end in one of {', '.join(OUTPUT_FORMATS)} (got {out.name!r})")
    frames = seconds_to_frames(args.seconds)
    gen = Generator(args.run)
    gen.check_controls(args.nfe, args.omega)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = gen.generate([args.prompt], [frames], args.nfe, args.omega, args.seed)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if res.unconditional[0]:
        print("empty prompt: generating an unconditional motion")
    write_motion(out, res.joints[0], title=args.prompt or "(unconditional)")
    t = res.timings_ms
    print(
        f"wrote {out}: {frames} frames ({frames / FPS:.1f} s) in {t['total_ms']:.1f} ms "
        f"(text {t['text_ms']:.1f}, cluster {t['cluster_ms']:.2f}, "
        f"denoiser {sum(v for k, v in t.items() if k.startswith('step')):.1f} over {args.nfe} steps, "
        f"decode {t['decode_ms']:.1f})"
    )
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="text -> motion as .bvh, .npy (new_joints layout), .gif or .mp4")
    p.add_argument("prompt", help='e.g. "a person waves the right hand" ("" = unconditional)')
    p.add_argument("--run", default=SHIPPED_RUN_DIR, help="stage-2 run folder (the shipped one)")
    p.add_argument(
        "--nfe", type=int, default=2, help="network evaluations, 1 to 8 (DDIM steps for diffusion)"
    )
    p.add_argument("--omega", type=float, default=4.0, help="guidance scale, within the run's trained range")
    p.add_argument(
        "--seconds", type=float, default=4.0, help=f"duration, {SECONDS_RANGE[0]} to {SECONDS_RANGE[1]}"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output file: .bvh, .npy, .gif or .mp4")
    p.set_defaults(func=_cmd_generate)


def load_generator(run_dir: str | Path) -> Generator:
    return Generator(run_dir)
