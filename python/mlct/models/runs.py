"""A trained run folder as the rest of the package sees it: the configs its config.json and
checkpoints hold (both stages), reading a checkpoint, and loading its autoencoder. Training writes
these folders (the train package); inference, evaluation and export only read them, through here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from mlct.config import build
from mlct.models.autoencoder import AutoencoderConfig, MotionAutoencoder
from mlct.models.denoiser import DenoiserConfig
from mlct.models.sampler import Schedule


@dataclass(frozen=True)
class AETrainConfig:
    batch_size: int = 64
    lr: float = 2e-4
    weight_decay: float = 0.0
    warmup_steps: int = 200
    max_steps: int = 4000
    max_minutes: float = 0.0  # wall-clock budget across resumes (0 = none)
    # stop here without touching the schedule (0 = at max_steps): the cosine learning rate is laid
    # out over max_steps, so a run that a time budget once stopped early is rebuilt step for step
    # by its max_steps and the step it reached (configs/shipped/chain.yaml)
    stop_at_step: int = 0
    lambda_joints: float = 1e-3  # the paper's lambda_j
    kl_weight: float = 1e-4
    # weight of the 4 root features (yaw velocity, x/z velocity, height) in the feature loss: each
    # is 1 of 263 dims, yet it carries the whole trajectory (turns, walking back or sideways)
    root_weight: float = 1.0
    # weight of the root-relative joint positions (the 3(J-1) "ric" features): the pose that MPJPE
    # measures is a quarter of the 263 dims; the 6D rotations, half of them, never reach MPJPE
    position_weight: float = 1.0
    # weight of the root-relative joint velocities (the 3J "local velocity" features): a small fast
    # oscillation (Bandai's normal-style waves, 12 cm twice a second) costs little in positions but
    # all of its velocity. Alone it did not bring those waves back (configs/history/ae_cpu_v5.yaml); with
    # oversampling and a deeper decoder it is part of the recipe that did
    velocity_weight: float = 1.0
    # smooth-L1's beta on normalised features (1 = the paper's smooth-L1; small = close to L1,
    # which pushes the many small errors, e.g. a walk's limb swing, as hard as the few large ones)
    feature_beta: float = 1.0
    # sample motions by their label group's size ** -balance (0 = uniform). Bandai's rare
    # gestures (2-26 clips against ~700 hand raises) are otherwise barely reconstructed.
    balance: float = 0.0
    balance_by: str = "action"  # a field of the corpus's labels.json (`mlct prepare-data`)
    # a share of every epoch's draws given to the motions matching these labels.json conditions
    # ("field=pattern"; alternatives on one field, all fields must hold), e.g. the small fast waves
    # a capacity-limited autoencoder smooths away (configs/history/ae_cpu_v5.yaml)
    oversample: tuple[str, ...] = ()
    oversample_share: float = 0.25
    # train the decoder only: the latents stay bit-identical to the init_from run's, so a stage-2
    # model trained on them keeps working with the new decoder
    freeze_encoder: bool = False
    # train the encoder only, against a frozen decoder: fits an encoder to a decoder whose own
    # encoder is gone (`mlct runs-from-models` recovers only what the browser ships), so stage 2
    # can be trained again on latents that decoder reads
    freeze_decoder: bool = False
    # warm start: a stage-1 run folder (or checkpoint) whose weights this run starts from, with a
    # fresh optimizer, schedule and step count (fine-tuning with another loss)
    init_from: str = ""
    grad_clip: float = 1.0
    eval_every: int = 250
    ckpt_every: int = 100
    log_every: int = 25
    seed: int = 0
    threads: int = 2
    ddp: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.balance <= 1.0:
            raise ValueError(f"train.balance must lie in [0, 1], got {self.balance}")
        if not 0.0 < self.oversample_share < 1.0:
            raise ValueError(f"train.oversample_share must lie in (0, 1), got {self.oversample_share}")
        if self.feature_beta <= 0:
            raise ValueError(f"train.feature_beta must be positive, got {self.feature_beta}")
        if self.freeze_encoder and self.freeze_decoder:
            raise ValueError("train.freeze_encoder and train.freeze_decoder together leave nothing to train")
        if self.root_weight <= 0 or self.position_weight <= 0 or self.velocity_weight <= 0:
            raise ValueError(
                "train.root_weight, train.position_weight and train.velocity_weight must be positive"
            )


@dataclass(frozen=True)
class AERunConfig:
    name: str = "ae"
    data: str = "data/bandai-hml"
    model: AutoencoderConfig = field(default_factory=AutoencoderConfig)
    train: AETrainConfig = field(default_factory=AETrainConfig)


@dataclass(frozen=True)
class CTTrainConfig:
    method: str = "consistency"  # "consistency" | "diffusion"
    batch_size: int = 256
    lr: float = 1e-4  # the paper's
    weight_decay: float = 0.0
    warmup_steps: int = 200
    max_steps: int = 20000
    max_minutes: float = 0.0
    ema: float = 0.995  # the paper's gamma
    huber_c: float = 0.001  # authors' code
    cfg_target: bool = True
    uncond_loss: bool = True
    # Two switches of consistency training only (the diffusion baseline's dropped captions keep
    # their reference, in training and in its classifier-free guidance at sampling alike).
    # The clustering-guidance reference of the unconditional branch S(x_t, t, empty): "prompt"
    # keeps the caption's own reference (the v1-v3 models), "empty" gives the empty prompt's reference,
    # the input the model sees when asked for "" at inference; with "prompt" the reference carries
    # the caption into the "unconditional" prediction and the CFG-format target barely guides
    uncond_reference: str = "prompt"
    # the network that evaluates the consistency target: "ema" (the paper's EMA target psi-) or
    # "student" (stop-gradient of the online network, iCT's finding for training without a
    # teacher); sampling always uses the EMA weights
    target_network: str = "ema"
    # consistency training on a grid m times finer than the sampler's 25 points (Karras spacing
    # is linear in t^(1/rho), so every m-th training point is a sampler point exactly). Why try
    # it: with 25 points the target of a coarse step is close to the data sample itself, which
    # pulls training towards the posterior mean E[x_eps | x_t]; iCT (Song & Dhariwal 2023) refines
    # its grid for this reason. It was only run briefly (configs/history/ct_cpu_v5_fine4_warm.yaml)
    grid_refine: int = 1
    # The improved consistency-training recipe (iCT, Song & Dhariwal 2023), four switches that
    # default to the shipped models' training. Why: on a fixed 25-point grid the consistency step
    # is a long jump whose target is close to the data sample itself, so training settles near the
    # posterior mean and more sampler steps only add drift (docs/RESULTS.md, "more NFE").
    # discretisation "ict": the grid grows as N(k) = min(n_start 2^floor(k / K'), n_end) + 1
    # points with K' = floor(K / (log2(n_end / n_start) + 1)), K = curriculum_steps (max_steps
    # when 0); Karras spacing in t between eps and T as the sampler's grid. "fixed": grid_refine.
    discretisation: str = "fixed"
    n_start: int = 10
    n_end: int = 1280
    curriculum_steps: int = 0
    # which adjacent pair (t_{i-1}, t_i) a batch row trains on: "uniform" over i, or "lognormal":
    # iCT's p(i) proportional to erf((ln s_i - mean) / (sqrt 2 std)) - erf((ln s_{i-1} - mean) /
    # (sqrt 2 std)) over the noise-to-signal ratio s = sigma_t / alpha_t (EDM's sigma)
    time_sampling: str = "uniform"
    lognormal_mean: float = -1.1
    lognormal_std: float = 2.0
    # the distance d: "element", pseudo-Huber per latent coordinate, averaged; "vector", iCT's
    # sqrt(|a - b|^2 + c^2) - c over the whole latent (iCT's c = 0.00054 sqrt(latent size))
    huber_norm: str = "element"
    # the consistency term's weight: "dt" 1 / (t_i - t_{i-1}) as it is; "dsigma" iCT's
    # 1 / (s_i - s_{i-1}) of s = sigma_t / alpha_t, divided by its mean under the time sampling so
    # that gradient clipping sees the same scale at every grid size
    loss_weight: str = "dt"
    # guidance interval (Kynkaenniemi et al. 2024): the CFG-format target only where t_i <= this,
    # the data sample itself (vanilla consistency training) above it. 1.0 = the paper, guided
    # everywhere. Why try it: at high noise the unconditional prediction is near the mean latent,
    # so (1 + omega) x - omega S(x_t, t, empty) leaves [-1, 1] in most coordinates (83% at t = 1,
    # omega 4, measured on the shipped model) and the clamp keeps only their signs.
    # ct_cpu_v5_gi (t <= 0.6) did not bring back the samples' variety (bench/quality.md)
    cfg_t_max: float = 1.0
    # warm start: a stage-2 checkpoint (last.pt) whose online and EMA weights this run starts
    # from, with a fresh optimizer and step count (fine-tuning with another recipe); its run's
    # clusters.npz is reused so the clustering references stay those the weights learned
    init_from: str = ""
    omega: float = 4.0  # fixed omega (paper) when omega_sampling is off
    omega_sampling: bool = True
    omega_min: float = 0.0
    omega_max: float = 8.0
    cluster_k: int = 128
    cluster_scale: float = 20.0
    balance: float = 0.0  # sample motions by group size ** -balance (0 = uniform)
    balance_by: str = "cluster"  # groups: caption clusters, or a field of the corpus's labels.json
    cond_drop: float = 0.1  # diffusion baseline: classifier-free dropout of the caption
    # captions beyond the corpus' own (mlct.train.caption_pool says why): a pool of this many
    # caption-grammar sentences per (action, style) of the corpus' labels.json (0 = none), drawn
    # with probability grammar_share instead of a corpus caption; grammar_file adds to the built-in
    # grammar (python/mlct/data/caption_grammar.json)
    grammar_captions: int = 0
    grammar_share: float = 0.5
    grammar_file: str = ""
    # augmentation in embedding space: with probability emb_mix the caption embedding is mixed
    # with another caption of the same motion; then N(0, emb_noise^2) per dimension; renormalised
    emb_mix: float = 0.0
    emb_noise: float = 0.0
    grad_clip: float = 1.0
    eval_every: int = 1000
    ckpt_every: int = 200
    log_every: int = 50
    seed: int = 0
    threads: int = 2
    ddp: bool = False

    def __post_init__(self) -> None:
        if self.method not in ("consistency", "diffusion"):
            raise ValueError(f"train.method must be 'consistency' or 'diffusion', got {self.method!r}")
        if not self.omega_min <= self.omega <= self.omega_max:
            raise ValueError(f"train.omega {self.omega} outside [{self.omega_min}, {self.omega_max}]")
        if not 0.0 <= self.balance <= 1.0:
            raise ValueError(f"train.balance must lie in [0, 1], got {self.balance}")
        if self.grammar_captions < 0 or not 0.0 <= self.grammar_share <= 1.0:
            raise ValueError("train.grammar_captions must be >= 0 and train.grammar_share lie in [0, 1]")
        if not 0.0 <= self.emb_mix <= 1.0 or self.emb_noise < 0:
            raise ValueError("train.emb_mix must lie in [0, 1] and train.emb_noise be >= 0")
        if self.uncond_reference not in ("prompt", "empty"):
            raise ValueError(
                f"train.uncond_reference must be 'prompt' or 'empty', got {self.uncond_reference!r}"
            )
        if self.target_network not in ("ema", "student"):
            raise ValueError(f"train.target_network must be 'ema' or 'student', got {self.target_network!r}")
        if not 0.0 < self.cfg_t_max <= 1.0:
            raise ValueError(f"train.cfg_t_max must lie in (0, 1], got {self.cfg_t_max}")
        if not (isinstance(self.grid_refine, int) and self.grid_refine >= 1):
            raise ValueError(f"train.grid_refine must be an integer >= 1, got {self.grid_refine!r}")
        choices = {"discretisation": ("fixed", "ict"), "time_sampling": ("uniform", "lognormal"),
                   "huber_norm": ("element", "vector"), "loss_weight": ("dt", "dsigma")}
        for key, allowed in choices.items():
            if getattr(self, key) not in allowed:
                raise ValueError(
                    f"train.{key} must be one of {', '.join(allowed)}, got {getattr(self, key)!r}"
                )
        if self.discretisation == "ict":
            ints = isinstance(self.n_start, int) and isinstance(self.n_end, int)
            if not (ints and 2 <= self.n_start <= self.n_end):
                raise ValueError(f"train.n_start and train.n_end need 2 <= n_start <= n_end, "
                                 f"got {self.n_start}, {self.n_end}")
            if self.grid_refine != 1:
                raise ValueError(
                    "train.grid_refine is for discretisation: fixed; the ict curriculum sets the grid"
                )
        if self.curriculum_steps < 0 or self.lognormal_std <= 0:
            raise ValueError("train.curriculum_steps must be >= 0 and train.lognormal_std positive")
        if self.method == "diffusion":
            # these only change consistency training; accepting them silently would mislabel a run
            ct_only = {
                "uncond_reference": (self.uncond_reference, "prompt"),
                "target_network": (self.target_network, "ema"),
                "grid_refine": (self.grid_refine, 1),
                "cfg_t_max": (self.cfg_t_max, 1.0),
                "discretisation": (self.discretisation, "fixed"),
                "time_sampling": (self.time_sampling, "uniform"),
                "huber_norm": (self.huber_norm, "element"),
                "loss_weight": (self.loss_weight, "dt"),
            }
            bad = [f"train.{k}={v!r}" for k, (v, default) in ct_only.items() if v != default]
            if bad:
                raise ValueError(
                    f"{', '.join(bad)}: consistency-training switches, not used by method: diffusion "
                    "(remove them or use method: consistency)"
                )


@dataclass(frozen=True)
class SamplingConfig:
    """What a user may ask of a stage-2 model: the NFE range and the defaults of NFE and duration
    (omega's range and default are the training's, train.omega_min/omega_max/omega). The export
    writes them to manifest.controls, which the browser and the ONNX runner read."""

    nfe_min: int = 1
    nfe_max: int = 8  # consistency sampling: few steps; the grid would allow N - 1
    nfe: int = 2
    seconds: float = 4.0

    def __post_init__(self) -> None:
        if not 1 <= self.nfe_min <= self.nfe <= self.nfe_max:
            raise ValueError(
                "sampling: need 1 <= nfe_min <= nfe <= nfe_max, "
                f"got {self.nfe_min}, {self.nfe}, {self.nfe_max}"
            )


@dataclass(frozen=True)
class CTRunConfig:
    name: str = "ct"
    ae_run: str = "runs/ae_cpu"
    latents: str = ""  # default: <ae_run>/latents.npz
    model: DenoiserConfig = field(default_factory=DenoiserConfig)
    train: CTTrainConfig = field(default_factory=CTTrainConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)


# DenoiserConfig fields of older runs that were copies of the schedule's constants
SCHEDULE_COPIES = ("eta", "time_scale", "eps")


def read_ct_run(values: dict[str, Any]) -> CTRunConfig:
    """A stage-2 run config as saved in config.json or a checkpoint. Older runs saved copies of the
    schedule's eta, time_scale and eps under model; they are dropped when they are the schedule's,
    the denoiser reads the schedule itself."""
    model = dict(values.get("model", {}))
    schedule = Schedule()
    for key in SCHEDULE_COPIES:
        if key in model and model.pop(key) != getattr(schedule, key):
            raise ValueError(
                f"model.{key} differs from the sampler's schedule ({getattr(schedule, key)}); "
                "this code samples only with mlct.models.sampler.Schedule"
            )
    return build(CTRunConfig, values | {"model": model} if "model" in values else values)


def load_checkpoint(path: Path) -> dict[str, Any]:
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # a corrupt file must say so, not crash with a pickle trace
        raise ValueError(f"{path}: unreadable checkpoint ({type(e).__name__}: {e})") from None


def load_autoencoder(run_dir: Path, which: str = "best") -> tuple[MotionAutoencoder, AERunConfig]:
    path = run_dir / f"{which}.pt"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: train it with `mlct train-ae --out {run_dir}`")
    ck = load_checkpoint(path)
    run = build(AERunConfig, ck["config"])
    model = MotionAutoencoder(run.model)
    model.load_state_dict(ck["model"])
    model.eval()
    return model, run
