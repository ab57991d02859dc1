"""Stage 2 training: `mlct train-ct --config ct_cpu` (MLCT Algorithm 1), and the latent
diffusion baseline (method: diffusion) on the same backbone and latents.

One consistency step:
  1. x_eps = frozen-encoder latent, c = caption embedding, omega ~ U[omega_min, omega_max]
  2. adjacent grid times t_i > t_{i-1}; x_ti = alpha x_eps + sigma z
  3. CFG-format target x_hat = clamp((1 + omega) x_eps - omega S(x_ti, t_i, empty), -1, 1)
  4. one DPM-Solver++(1) step from t_i to t_{i-1} with x_hat  ->  x_s
  5. loss = d(S(x_ti, t_i, c), S_ema(x_s, t_{i-1}, c)) / (t_i - t_{i-1}) + d(S(x_ti, t_i, empty), x_eps)
     with the pseudo-Huber distance d, AdamW, and psi- = EMA(psi).
Switches: cfg_target off = vanilla consistency training (x_hat = x_eps); cluster_guidance off;
omega_sampling off = the paper's fixed omega; latents from a KL autoencoder for the ablation.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import shutil
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mlct.config import load_config, parse_overrides, to_dict
from mlct.data.corpus import group_balance_weights, label_groups
from mlct.models import sampler as S
from mlct.models.cluster import ClusterDictionary, balance_weights, build_dictionary
from mlct.models.denoiser import LatentDenoiser
from mlct.models.runs import CTRunConfig, CTTrainConfig, read_ct_run
from mlct.models.text import TextEncoder, cached_embeddings
from mlct.train.caption_pool import augment_embeddings, draw_rows, grammar_pool
from mlct.train.loop import (
    Budget,
    CsvLog,
    NonFiniteLoss,
    add_run_arguments,
    check_finite,
    init_distributed,
    load_resume_checkpoint,
    plot_curves,
    save_checkpoint,
    shutdown_distributed,
)


@dataclass
class LatentCorpus:
    """Latents of one split with every caption's embedding."""

    latents: np.ndarray  # (M, n, d)
    lengths: np.ndarray  # (M,)
    ids: list[str]
    caption_index: list[np.ndarray]  # per motion: rows into `embeddings`
    captions: list[str]  # unique captions
    embeddings: np.ndarray  # (U, 384)


def load_latent_corpus(
    path: Path, split: str, cache_dir: Path, encoder: TextEncoder | None = None
) -> LatentCorpus:
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `mlct encode --run <autoencoder run>` first")
    d = np.load(path)
    keep = d["splits"] == split
    caps_per = [str(c).split("\n") for c in d["captions"][keep]]
    unique = sorted({c for cs in caps_per for c in cs})
    where = {c: i for i, c in enumerate(unique)}
    emb = cached_embeddings(unique, cache_dir, encoder)
    return LatentCorpus(
        d["latents"][keep].astype(np.float32),
        d["lengths"][keep],
        list(d["ids"][keep]),
        [np.array([where[c] for c in cs]) for cs in caps_per],
        unique,
        emb,
    )


def pseudo_huber(a: torch.Tensor, b: torch.Tensor, c: float) -> torch.Tensor:
    """sqrt((a-b)^2 + c^2) - c, averaged over the latent, per example (B,)."""
    return (torch.sqrt((a - b) ** 2 + c * c) - c).flatten(1).mean(1)


def pseudo_huber_vector(a: torch.Tensor, b: torch.Tensor, c: float) -> torch.Tensor:
    """iCT's distance: sqrt(|a-b|^2 + c^2) - c over the whole latent, per example (B,)."""
    return torch.sqrt(((a - b) ** 2).flatten(1).sum(1) + c * c) - c


def grid_size(step: int, cfg: CTTrainConfig, schedule: S.Schedule) -> int:
    """Points of the training grid at `step`: fixed (the sampler's grid, grid_refine times finer,
    so it contains the sampler's points), or iCT's doubling curriculum from n_start to n_end
    intervals over curriculum_steps (max_steps when 0)."""
    if cfg.discretisation == "fixed":
        return (schedule.N - 1) * cfg.grid_refine + 1
    total = cfg.curriculum_steps or cfg.max_steps
    per_stage = math.floor(total / (math.log2(cfg.n_end / cfg.n_start) + 1))
    if per_stage <= 0:
        return cfg.n_end + 1
    return min(cfg.n_start * 2 ** (step // per_stage), cfg.n_end) + 1


@dataclass(frozen=True)
class TrainingGrid:
    """One discretisation as tensors: times, the VP schedule at them, and per adjacent pair
    (t_{i-1}, t_i), i = 1..N-1, the loss weight and (lognormal sampling) the draw probabilities."""

    t: torch.Tensor
    alpha: torch.Tensor
    sigma: torch.Tensor
    lam: torch.Tensor
    weight: torch.Tensor | None  # (N-1,), None: 1 / (t_i - t_{i-1}) as computed per batch
    probs: torch.Tensor | None  # (N-1,), None: i uniform


def training_grid(schedule: S.Schedule, n: int, cfg: CTTrainConfig) -> TrainingGrid:
    sch = replace(schedule, N=n)
    grid = np.array(sch.grid)
    a, sg = S.alpha(sch, grid), S.sigma(sch, grid)
    nsr = sg / a  # EDM's sigma of each time
    probs = None
    if cfg.time_sampling == "lognormal":
        from scipy.special import erf

        z = (np.log(nsr) - cfg.lognormal_mean) / (math.sqrt(2) * cfg.lognormal_std)
        p = np.maximum(erf(z[1:]) - erf(z[:-1]), 0.0)
        probs = torch.tensor(p / p.sum(), dtype=torch.float64)
    weight = None
    if cfg.loss_weight == "dsigma":
        w = 1.0 / np.diff(nsr)
        mean = float(w @ probs.numpy()) if probs is not None else float(w.mean())
        weight = torch.tensor(w / mean, dtype=torch.float32)
    return TrainingGrid(
        torch.tensor(grid, dtype=torch.float32),
        torch.tensor(a, dtype=torch.float32),
        torch.tensor(sg, dtype=torch.float32),
        torch.tensor(S.log_snr(sch, grid), dtype=torch.float32),
        weight,
        probs,
    )


class Trainer:
    """Holds the networks and the schedule as tensors; one call of `step` is one update."""

    def __init__(self, run: CTRunConfig, empty: np.ndarray, dictionary: ClusterDictionary | None):
        self.run, self.cfg = run, run.train
        self.schedule = S.Schedule()
        self.model = LatentDenoiser(run.model, self.schedule)
        self.ema = copy.deepcopy(self.model).requires_grad_(False)
        self.opt = torch.optim.AdamW(
            self.model.parameters(), lr=self.cfg.lr, weight_decay=self.cfg.weight_decay
        )
        self.empty = torch.from_numpy(empty).float()  # (384,)
        self.dictionary = dictionary
        self.empty_reference = self.reference(empty[None])  # (1, n, d) or None
        self.distance = pseudo_huber_vector if self.cfg.huber_norm == "vector" else pseudo_huber
        self._grids: dict[int, TrainingGrid] = {}
        self.step = 0  # the update being computed: the curriculum's grid depends on it

    @property
    def grid(self) -> TrainingGrid:
        n = grid_size(self.step, self.cfg, self.schedule)
        if n not in self._grids:
            self._grids = {n: training_grid(self.schedule, n, self.cfg)}  # one grid at a time
        return self._grids[n]

    def reference(self, emb: np.ndarray) -> torch.Tensor | None:
        if self.dictionary is None or not self.run.model.cluster_guidance:
            return None
        return torch.from_numpy(self.dictionary.reference(emb))

    def sample_omega(self, b: int, gen: torch.Generator) -> torch.Tensor:
        if not self.cfg.omega_sampling:
            return torch.full((b,), self.cfg.omega)
        return self.cfg.omega_min + (self.cfg.omega_max - self.cfg.omega_min) * torch.rand(b, generator=gen)

    def consistency_loss(
        self, x0: torch.Tensor, c: torch.Tensor, ref: torch.Tensor | None, gen: torch.Generator
    ) -> tuple[torch.Tensor, dict[str, float]]:
        cfg, b, g = self.cfg, x0.shape[0], self.grid
        if g.probs is None:
            i = torch.randint(1, len(g.t), (b,), generator=gen)  # t_i > t_{i-1}
        else:
            i = torch.multinomial(g.probs, b, replacement=True, generator=gen) + 1
        t, s = g.t[i], g.t[i - 1]
        a_t, s_t = g.alpha[i][:, None, None], g.sigma[i][:, None, None]
        x_t = a_t * x0 + s_t * torch.randn(x0.shape, generator=gen)
        omega = self.sample_omega(b, gen)
        empty = self.empty.expand(b, -1)
        ref_u = ref
        if ref is not None and cfg.uncond_reference == "empty":
            ref_u = self.empty_reference.expand_as(ref)
        # conditional and unconditional predictions in one batch
        both = self.model(
            torch.cat([x_t, x_t]),
            torch.cat([t, t]),
            torch.cat([c, empty]),
            torch.cat([omega, omega]),
            None if ref is None else torch.cat([ref, ref_u]),
        )
        pred_c, pred_u = both[:b], both[b:]
        # CFG-format target, built inside training (eq. 8); vanilla CT uses x0 itself
        w = omega[:, None, None]
        x_hat = ((1 + w) * x0 - w * pred_u.detach()).clamp(-1, 1) if cfg.cfg_target else x0
        if cfg.cfg_target and cfg.cfg_t_max < 1.0:  # guidance interval: vanilla target above it
            x_hat = torch.where((t <= cfg.cfg_t_max)[:, None, None], x_hat, x0)
        # one DPM-Solver++(1) step t_i -> t_{i-1} (eq. 12)
        h = (g.lam[i - 1] - g.lam[i])[:, None, None]
        x_s = (g.sigma[i - 1][:, None, None] / s_t) * x_t - g.alpha[i - 1][:, None, None] * torch.expm1(
            -h
        ) * x_hat
        with torch.no_grad():
            teacher = self.ema if cfg.target_network == "ema" else self.model
            target = teacher(x_s, s, c, omega, ref)
        weight = 1.0 / (t - s) if g.weight is None else g.weight[i - 1]
        l_cons = (weight * self.distance(pred_c, target, cfg.huber_c)).mean()
        l_unc = self.distance(pred_u, x0, cfg.huber_c).mean() if cfg.uncond_loss else torch.zeros(())
        return l_cons + l_unc, {"consistency": l_cons.item(), "unconditional": l_unc.item(),
                                "grid_points": len(g.t)}

    def diffusion_loss(
        self, x0: torch.Tensor, c: torch.Tensor, ref: torch.Tensor | None, gen: torch.Generator
    ) -> tuple[torch.Tensor, dict[str, float]]:
        b = x0.shape[0]
        t = self.schedule.eps + (self.schedule.T - self.schedule.eps) * torch.rand(b, generator=gen)
        a = torch.exp(-(t**2) * (self.schedule.beta1 - self.schedule.beta0) / 4 - t * self.schedule.beta0 / 2)
        sg = torch.sqrt(1 - a**2)
        eps = torch.randn(x0.shape, generator=gen)
        x_t = a[:, None, None] * x0 + sg[:, None, None] * eps
        drop = torch.rand(b, generator=gen) < self.cfg.cond_drop
        c = torch.where(drop[:, None], self.empty.expand(b, -1), c)
        pred = self.model(x_t, t, c, torch.zeros(b), ref)
        loss = ((pred - eps) ** 2).mean()
        return loss, {"mse": loss.item()}

    @torch.no_grad()
    def update_ema(self) -> None:
        for pe, p in zip(self.ema.parameters(), self.model.parameters(), strict=True):
            pe.mul_(self.cfg.ema).add_(p.detach(), alpha=1 - self.cfg.ema)


def lr_at(step: int, cfg: CTTrainConfig) -> float:
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    return cfg.lr


def prepare_conditioning(
    run: CTRunConfig, out_dir: Path
) -> tuple[LatentCorpus, LatentCorpus, np.ndarray, ClusterDictionary | None]:
    latents = Path(run.latents or Path(run.ae_run) / "latents.npz")
    cache = Path(run.ae_run) / "cache"
    encoder = TextEncoder()
    train = load_latent_corpus(latents, "train", cache, encoder)
    val = load_latent_corpus(latents, "val", cache, encoder)
    empty = encoder.encode([""])[0]
    dictionary = None
    if run.model.cluster_guidance:
        dict_path = out_dir / "clusters.npz"
        if dict_path.exists():
            dictionary = ClusterDictionary.load(dict_path)
        else:  # pairs of (caption embedding, its motion's latent), train split only
            rows = np.concatenate(train.caption_index)
            lat = np.concatenate(
                [np.repeat(train.latents[m][None], len(ix), 0) for m, ix in enumerate(train.caption_index)]
            )
            dictionary = build_dictionary(
                train.embeddings[rows], lat, run.train.cluster_k, run.train.cluster_scale, run.train.seed
            )
            dictionary.save(dict_path)
    np.save(out_dir / "empty_embedding.npy", empty)
    return train, val, empty, dictionary


def load_warm_start(path: Path, out_dir: Path, run: CTRunConfig) -> dict:
    """The checkpoint named by train.init_from (a run folder or its last.pt). Its run's cluster
    dictionary is copied into out_dir first, unless out_dir has one already (a resumed run) or
    the two runs' latents differ (another autoencoder): then the dictionary is rebuilt, and as
    k-means runs on the same caption embeddings with the same seed, only its values (the mean
    latents) change."""
    from mlct.models.runs import load_checkpoint

    ck_path = path / "last.pt" if path.is_dir() else path
    if not ck_path.exists():
        raise FileNotFoundError(
            f"train.init_from: {ck_path} is missing (name a stage-2 run folder or its last.pt)"
        )
    ck = load_checkpoint(ck_path)
    if "ema" not in ck or "model" not in ck:
        raise ValueError(f"train.init_from: {ck_path} is not a stage-2 checkpoint (no model/ema weights)")
    clusters = ck_path.parent / "clusters.npz"
    theirs = read_ct_run(ck["config"])
    same_latents = (theirs.ae_run, theirs.latents) == (run.ae_run, run.latents)
    if not same_latents:
        print(
            f"warm start: {path} was trained on {theirs.latents or theirs.ae_run}; "
            "the cluster values are rebuilt"
        )
    if same_latents and clusters.exists() and not (out_dir / "clusters.npz").exists():
        shutil.copyfile(clusters, out_dir / "clusters.npz")
    return ck


def ae_data_dir(run: CTRunConfig) -> Path | None:
    """The corpus the autoencoder run was trained on (its config.json), if known."""
    cfg = Path(run.ae_run) / "config.json"
    return Path(json.loads(cfg.read_text())["data"]) if cfg.exists() else None


def sampling_weights(
    run: CTRunConfig, train: LatentCorpus, dictionary: ClusterDictionary | None, data_dir: Path | None = None
) -> np.ndarray | None:
    """None (uniform) unless train.balance > 0. Groups: the guidance dictionary's caption clusters
    (the same k-means built for balancing alone when clustering guidance is off), or a label
    field of the corpus (balance_by: action), which flattens the action counts directly."""
    if run.train.balance <= 0:
        return None
    if run.train.balance_by != "cluster":
        if data_dir is None:
            raise ValueError("balance_by a label needs the corpus directory")
        group = label_groups(data_dir, train.ids, run.train.balance_by, "use balance_by: cluster")
        w = group_balance_weights(group, run.train.balance)
        print(
            f"train-ct: balanced sampling by {run.train.balance_by} (power {run.train.balance}): "
            f"the rarest {run.train.balance_by} is drawn {w.max() / w.min():.1f}x as often per motion"
        )
        return w
    if dictionary is None:
        rows = np.concatenate(train.caption_index)
        lat = np.zeros((len(rows), 1, 1), dtype=np.float32)
        dictionary = build_dictionary(train.embeddings[rows], lat, run.train.cluster_k, 1.0, run.train.seed)
    w = balance_weights(
        train.caption_index, train.embeddings, dictionary.keys, dictionary.counts, run.train.balance
    )
    top = np.sort(w)[::-1]
    print(
        f"train-ct: balanced sampling (power {run.train.balance}): a motion of the rarest caption cluster "
        f"is drawn {top[0] / top[-1]:.1f}x as often as one of the most common"
    )
    return w


@torch.no_grad()
def val_error(tr: Trainer, val: LatentCorpus, nfe: int, omega: float, limit: int = 256) -> float:
    """Mean squared distance between NFE-step samples and the captions' true latents (a cheap
    progress signal for the log; the evaluator's metrics are the real measure)."""
    m = min(limit, len(val.latents))
    emb = val.embeddings[[ix[0] for ix in val.caption_index[:m]]]
    ref = tr.reference(emb)
    c = torch.from_numpy(emb)
    om = torch.full((m,), omega)
    net = tr.ema
    shape = val.latents.shape[1:]
    noise = np.random.default_rng(0).standard_normal((nfe, m, *shape))

    def denoise(x: np.ndarray, t: float) -> np.ndarray:
        return net(torch.from_numpy(x), torch.full((m,), t), c, om, ref).clamp(-1, 1).numpy()

    if tr.cfg.method == "diffusion":

        def eps_fn(x: np.ndarray, t: float) -> np.ndarray:
            xx = torch.from_numpy(x)
            tt = torch.full((m,), t)
            e_c = net(xx, tt, c, om, ref)
            e_u = net(xx, tt, tr.empty.expand(m, -1), om, ref)
            return ((1 + om[:, None, None]) * e_c - om[:, None, None] * e_u).numpy()

        z = S.ddim_sample(tr.schedule, eps_fn, noise, 10).latent
    else:
        z = S.sample(tr.schedule, denoise, noise, nfe).latent
    return float(((z - val.latents[:m]) ** 2).mean())


def train(run: CTRunConfig, out_dir: Path) -> dict:
    cfg = run.train
    torch.set_num_threads(cfg.threads)
    rank, world = init_distributed(cfg.ddp)
    out_dir.mkdir(parents=True, exist_ok=True)
    warm = load_warm_start(Path(cfg.init_from), out_dir, run) if cfg.init_from else None
    train_c, val_c, empty, dictionary = prepare_conditioning(run, out_dir)
    n, d = train_c.latents.shape[1:]
    if (run.model.latent_tokens, run.model.latent_dim) != (n, d):
        run = replace(run, model=replace(run.model, latent_tokens=int(n), latent_dim=int(d)))
    torch.manual_seed(cfg.seed)  # the initial weights: two runs of one config start alike
    tr = Trainer(run, empty, dictionary)
    weights = sampling_weights(run, train_c, dictionary, ae_data_dir(run))
    embeddings, pool = train_c.embeddings, None
    if cfg.grammar_captions > 0:
        data_dir = ae_data_dir(run)
        if data_dir is None:
            raise ValueError(f"train.grammar_captions: {run.ae_run}/config.json does not name the corpus")
        pool = grammar_pool(data_dir, train_c.ids, cfg.grammar_captions, Path(run.ae_run) / "cache",
                            cfg.grammar_file, cfg.seed)
        embeddings = np.concatenate([train_c.embeddings, pool.embeddings])
        print(f"train-ct: {len(pool.captions)} grammar captions for {pool.pairs} (action, style) pairs, "
              f"drawn {cfg.grammar_share:.0%} of the time")
    gen = torch.Generator().manual_seed(cfg.seed + rank)
    rng = np.random.default_rng(cfg.seed + rank)
    step, elapsed = 0, 0.0
    last = out_dir / "last.pt"
    ck = load_resume_checkpoint(last, to_dict(run), lambda c: to_dict(read_ct_run(c)))
    if ck is not None:
        tr.model.load_state_dict(ck["model"])
        tr.ema.load_state_dict(ck["ema"])
        tr.opt.load_state_dict(ck["optimizer"])
        gen.set_state(ck["gen"])
        rng.bit_generator.state = ck["rng"]
        step, elapsed = ck["step"], ck["elapsed_s"]
        print(f"resuming from {last} at step {step}")
    elif warm is not None:
        try:
            tr.model.load_state_dict(warm["model"])
            tr.ema.load_state_dict(warm["ema"])
        except RuntimeError as e:
            raise ValueError(
                f"train.init_from {cfg.init_from}: its weights do not fit this run's model config ({e})"
            ) from None
        print(f"warm start from {cfg.init_from} (its step {warm['step']}); fresh optimizer, step 0")
    net = tr.model
    if world > 1 or cfg.ddp:
        tr.model = torch.nn.parallel.DistributedDataParallel(net)  # type: ignore[assignment]
    (out_dir / "config.json").write_text(json.dumps(to_dict(run), indent=2))
    log = CsvLog(
        out_dir / "log.csv",
        ["step", "lr", "loss", "consistency", "unconditional", "mse", "grid_points", "val_latent_mse",
         "elapsed_s"],
        step,
    )
    budget = Budget(cfg.max_minutes, elapsed)

    def checkpoint() -> None:
        if rank == 0:
            save_checkpoint(
                last,
                {
                    "model": net.state_dict(),
                    "ema": tr.ema.state_dict(),
                    "optimizer": tr.opt.state_dict(),
                    "gen": gen.get_state(),
                    "rng": rng.bit_generator.state,
                    "step": step,
                    "elapsed_s": budget.elapsed,
                    "config": to_dict(run),
                },
            )

    loss_fn = tr.consistency_loss if cfg.method == "consistency" else tr.diffusion_loss
    bar = tqdm(total=cfg.max_steps, initial=step, desc=f"train-ct {run.name}", unit="step", disable=rank > 0)
    try:
        while step < cfg.max_steps and not budget.exhausted():
            for g in tr.opt.param_groups:
                g["lr"] = lr_at(step, cfg)
            if weights is None:
                idx = rng.integers(0, len(train_c.latents), cfg.batch_size)
            else:
                idx = rng.choice(len(train_c.latents), cfg.batch_size, p=weights)
            pool_index = pool.index if pool is not None else None
            rows = draw_rows(train_c.caption_index, idx, rng, pool_index, len(train_c.embeddings),
                             cfg.grammar_share)
            emb = embeddings[rows]
            if cfg.emb_mix > 0 or cfg.emb_noise > 0:  # mix partner: another of the motion's captions
                partner = emb if cfg.emb_mix <= 0 else embeddings[
                    draw_rows(train_c.caption_index, idx, rng, pool_index, len(train_c.embeddings),
                              cfg.grammar_share)]
                emb = augment_embeddings(emb, partner, rng, cfg.emb_mix, cfg.emb_noise)
            x0 = torch.from_numpy(train_c.latents[idx])
            tr.step = step
            loss, parts = loss_fn(x0, torch.from_numpy(emb), tr.reference(emb), gen)
            check_finite(loss, step)
            tr.opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.grad_clip)
            tr.opt.step()
            tr.update_ema()
            step += 1
            bar.update(1)
            if step % cfg.log_every == 0 and rank == 0:
                bar.set_postfix(loss=f"{loss.item():.4f}")
                log.write(
                    step=step,
                    lr=lr_at(step, cfg),
                    loss=loss.item(),
                    elapsed_s=round(budget.elapsed, 1),
                    **parts,
                )
            if step % cfg.eval_every == 0 and rank == 0:
                err = val_error(tr, val_c, run.sampling.nfe, run.train.omega)
                log.write(step=step, val_latent_mse=err, elapsed_s=round(budget.elapsed, 1))
                tqdm.write(f"step {step}: val latent MSE (2-step samples vs. truth) {err:.4f}")
            if step % cfg.ckpt_every == 0:
                checkpoint()
    except NonFiniteLoss as e:
        bar.close()
        print(f"train-ct: {e}")
        raise SystemExit(3) from None
    bar.close()
    checkpoint()
    if rank == 0:
        keys = ["loss", "consistency", "unconditional"] if cfg.method == "consistency" else ["loss"]
        plot_curves(out_dir / "log.csv", out_dir / "loss.png", keys, f"stage 2 {run.name}")
        (out_dir / "summary.json").write_text(
            json.dumps(
                {
                    "name": run.name,
                    "method": cfg.method,
                    "steps": step,
                    "train_seconds": round(budget.elapsed, 1),
                },
                indent=2,
            )
        )
    shutdown_distributed()
    return {"step": step}


def _cmd_train(args: argparse.Namespace) -> int:
    run = load_config(CTRunConfig, args.config, parse_overrides(args.set))
    out = Path(args.out or f"runs/{run.name}")
    t = time.time()
    res = train(run, out)
    print(f"train-ct: {res['step']} steps in {time.time() - t:.0f} s in this run; checkpoints in {out}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train-ct", help="stage 2: consistency training (or the diffusion baseline)")
    add_run_arguments(p, "ct_cpu")
    p.set_defaults(func=_cmd_train)


__all__ = ["Trainer", "train", "math"]
