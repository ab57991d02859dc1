"""Train the retrieval evaluator on the train split, keeping the epoch with the best val R-precision.

One pass per epoch over the training motions; each visit draws one of the motion's captions and a
random crop in the manner of Guo et al.'s evaluator loader (whole 4-frame movements, one movement
shorter a third of the time, random offset). Text vectors from the frozen sentence encoder are
computed once up front, so an epoch costs only the small networks.
"""

from __future__ import annotations

import copy
import shlex
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mlct.data.corpus import MotionRecord
from mlct.data.skeleton import MAX_FRAMES
from mlct.eval import metrics
from mlct.eval.evaluator import Evaluator, pad_batch
from mlct.eval.model import FRAMES_PER_MOVEMENT, EvaluatorConfig, RetrievalModel, info_nce
from mlct.eval.sentence import SentenceEmbedder


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 15
    patience: int = 4  # epochs without a better val score before stopping
    batch_size: int = 64
    learning_rate: float = 1e-3
    weight_decay: float = 1e-2
    temperature: float = 0.1  # TMR
    filter_threshold: float = 0.8  # TMR: sentence similarity above which a pair is not a negative
    val_shuffles: int = 5  # R-precision repeats per validation
    seed: int = 0
    model: EvaluatorConfig = field(default_factory=EvaluatorConfig)


@dataclass
class TrainResult:
    evaluator: Evaluator
    best_epoch: int
    best_val_r_precision: list[float]
    history: list[dict]
    seconds: float


def random_crop(features: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random window of whole movements, as Guo et al.'s evaluator dataset draws them."""
    movements = min(len(features), MAX_FRAMES) // FRAMES_PER_MOVEMENT
    if movements > 1 and rng.random() < 1 / 3:
        movements -= 1
    length = movements * FRAMES_PER_MOVEMENT
    start = int(rng.integers(0, len(features) - length + 1))
    return features[start : start + length]


def caption_vectors(records: list[MotionRecord], sentences: SentenceEmbedder) -> list[np.ndarray]:
    """Per record, (captions, 384) frozen sentence embeddings."""
    flat = [c for r in records for c in r.captions]
    vectors = sentences.embed(flat, progress=True)
    out, start = [], 0
    for r in records:
        out.append(vectors[start : start + len(r.captions)])
        start += len(r.captions)
    return out


def validation_r_precision(
    evaluator: Evaluator, records: list[MotionRecord], vectors: list[np.ndarray], config: TrainConfig
) -> np.ndarray:
    """Top-1..3 R-precision of real val pairs (a fixed caption draw), mean over shuffles."""
    rng = np.random.default_rng(config.seed)
    motion = evaluator.embed_motions([r.features for r in records])
    text = evaluator.embed_sentence_vectors(np.stack([v[rng.integers(len(v))] for v in vectors]))
    pool = min(metrics.R_PRECISION_POOL, len(records))
    return np.mean([metrics.r_precision(text, motion, rng, pool=pool) for _ in range(config.val_shuffles)], 0)


def _batch_loss(model: RetrievalModel, evaluator: Evaluator, records: list[MotionRecord],
                vectors: list[np.ndarray], index: np.ndarray, config: TrainConfig,
                rng: np.random.Generator) -> torch.Tensor:
    """InfoNCE of one batch: random crops of the motions against one random caption each."""
    crops = [evaluator.normalise(random_crop(records[i].features, rng)) for i in index]
    sentence = np.stack([vectors[i][rng.integers(len(vectors[i]))] for i in index])
    motion_batch, lengths = pad_batch(crops)
    sentence_t = torch.from_numpy(sentence)
    return info_nce(model.text(sentence_t), model.motion(motion_batch, lengths), sentence_t @ sentence_t.T,
                    config.temperature, config.filter_threshold)


def train_evaluator(train: list[MotionRecord], val: list[MotionRecord], mean: np.ndarray, std: np.ndarray,
                    config: TrainConfig, sentences: SentenceEmbedder) -> TrainResult:
    # 1. data: frozen caption vectors once; motions shorter than one movement cannot be embedded
    started = time.perf_counter()
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    train = [r for r in train if len(r.features) >= 2 * FRAMES_PER_MOVEMENT]
    val = [r for r in val if len(r.features) >= 2 * FRAMES_PER_MOVEMENT]
    if len(train) < 2 or len(val) < 2:
        raise ValueError(f"need at least 2 train and 2 val motions, got {len(train)} and {len(val)}")
    train_vectors = caption_vectors(train, sentences)
    val_vectors = caption_vectors(val, sentences)

    # 2. model and optimiser
    model = RetrievalModel(config.model)
    evaluator = Evaluator(model, mean, std, sentences)
    optimiser = torch.optim.AdamW(model.parameters(), lr=config.learning_rate,
                                  weight_decay=config.weight_decay)

    # 3. epochs with early stopping on val R-precision (mean of top-1..3)
    best_score, best_epoch, best_state, best_r = -1.0, -1, None, None
    history: list[dict] = []
    for epoch in range(config.epochs):
        model.train()
        order = rng.permutation(len(train))
        starts = range(0, len(order) - 1, config.batch_size)
        losses = []
        for start in tqdm(starts, desc=f"evaluator epoch {epoch}", leave=False):
            index = order[start : start + config.batch_size]
            if len(index) < 2:  # InfoNCE needs a negative
                continue
            loss = _batch_loss(model, evaluator, train, train_vectors, index, config, rng)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            losses.append(loss.item())
        model.eval()
        r = validation_r_precision(evaluator, val, val_vectors, config)
        score = float(r.mean())
        history.append({"epoch": epoch, "train_loss": float(np.mean(losses)), "val_r_precision": r.tolist()})
        tqdm.write(f"epoch {epoch}: loss {np.mean(losses):.4f} val R-precision {np.round(r, 3).tolist()}")
        if score > best_score:
            best_score, best_epoch, best_r = score, epoch, r.tolist()
            best_state = copy.deepcopy(model.state_dict())
        elif epoch - best_epoch >= config.patience:
            break

    model.load_state_dict(best_state)
    model.eval()
    return TrainResult(evaluator, best_epoch, best_r, history, time.perf_counter() - started)


def checkpoint_extra(result: TrainResult, config: TrainConfig) -> dict:
    """What the checkpoint records about its own training, beside the weights."""
    return {"train_config": asdict(config), "best_epoch": result.best_epoch,
            "best_val_r_precision": result.best_val_r_precision, "history": result.history,
            "train_seconds": result.seconds}


def _train_evaluator_command(args) -> int:
    from mlct.data.corpus import load_split, load_stats
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.evaluator_report import write_evaluator_report
    from mlct.eval.report import bench_header, stamp_header

    header = bench_header(shlex.join(["mlct", *args.argv]))
    torch.set_num_threads(args.threads)
    overrides = {k: getattr(args, k) for k in ("epochs", "patience", "seed") if getattr(args, k) is not None}
    config = TrainConfig(**overrides)
    mean, std = load_stats(args.data)
    sentences = SentenceEmbedder()
    train, val = load_split(args.data, "train"), load_split(args.data, "val")
    print(f"train {len(train)} motions, val {len(val)} motions")
    result = train_evaluator(train, val, mean, std, config, sentences)
    path = result.evaluator.save(args.out, extra=checkpoint_extra(result, config) | {"data": str(args.data)})
    print(f"best epoch {result.best_epoch}, val R-precision {result.best_val_r_precision}, "
          f"{result.seconds:.0f} s; wrote {path}")
    if args.report:
        evaluator = load_evaluator(args.out, sentences)
        test = load_split(args.data, "test")
        written = write_evaluator_report(evaluator, test, args.out, Path(args.report))
        stamp_header(written, header)
        print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("train-evaluator", help="train the text-motion retrieval evaluator (val stops)")
    p.add_argument("--data", type=Path, default=Path("data/bandai-hml"))
    p.add_argument("--out", type=Path, default=Path("runs/evaluator"))
    p.add_argument("--epochs", type=int, help="most epochs (default: TrainConfig's)")
    p.add_argument("--patience", type=int, help="epochs without val improvement before stopping")
    p.add_argument("--seed", type=int)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
    p.add_argument("--report", default="bench/evaluator", help="write <report>.json/.md; '' to skip")
    p.set_defaults(func=_train_evaluator_command)
