"""The evaluation protocol of Guo et al. 2022, repeated `replications` times on the test split.

Each replication r (its own seeded generator):
1. draws one caption per test motion and, as Guo et al.'s ground-truth loader does, a random crop
   of each real motion; the evaluator embeddings of these crops are the FID reference;
2. gets the motions under test: for the Real row a second, independent crop draw; otherwise the
   generator's output for the drawn captions at the real motions' lengths;
3. computes FID, R-precision (pools of 32), MM-Dist and Diversity on the embeddings, the physical
   measures on joints from features_to_joints (the same transform for real and generated), and,
   for generated rows, MultiModality from `mm_repeats` generations of `mm_texts` test captions.
Each metric is then reported as mean +- 95% interval over the replications.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from mlct.data.corpus import MotionRecord
from mlct.data.features import features_to_joints
from mlct.eval import metrics, physics
from mlct.eval.evaluator import Evaluator, motion_view
from mlct.eval.train import random_crop

# (captions, lengths in frames, seed) -> un-normalised (T, F) features, one per caption
GenerateFn = Callable[[list[str], list[int], int], list[np.ndarray]]

# HumanML3D's sizes (Guo et al.): 300 diversity pairs, MultiModality over 100 texts x 30 repeats
# with 10 pairs. Our test split is an order of magnitude smaller, so the set sizes are scaled.
DIVERSITY_TIMES_MAX = 300
MM_TEXTS_MAX = 100


@dataclass(frozen=True)
class ProtocolConfig:
    replications: int = 20
    mm_repeats: int = 30
    mm_times: int = 10
    batch_size: int = 64  # captions per generator call
    seed: int = 0

    def __post_init__(self) -> None:
        if self.replications < 1:
            raise ValueError(f"replications must be at least 1, got {self.replications}")
        if self.mm_repeats <= self.mm_times:
            raise ValueError(f"mm_repeats ({self.mm_repeats}) must exceed mm_times ({self.mm_times}): "
                             "MultiModality draws mm_times distinct generations per text twice")


@dataclass(frozen=True)
class ProtocolSizes:
    """The set sizes actually used for one test split."""

    test_motions: int
    diversity_times: int
    mm_texts: int
    mm_repeats: int
    mm_times: int

    @staticmethod
    def for_split(test_motions: int, config: ProtocolConfig) -> ProtocolSizes:
        # Diversity draws pairs without replacement, so it needs more motions than pairs: half the
        # split, capped at Guo's 300. MultiModality: a tenth of the split, capped at Guo's 100 texts.
        diversity = min(DIVERSITY_TIMES_MAX, test_motions // 2)
        mm_texts = min(MM_TEXTS_MAX, max(1, test_motions // 10))
        return ProtocolSizes(test_motions, diversity, mm_texts, config.mm_repeats, config.mm_times)


def _generate_batched(
    generate: GenerateFn, captions: list[str], lengths: list[int], seeds: np.random.Generator, batch_size: int
) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for start in range(0, len(captions), batch_size):
        # a fresh uint32 seed per call, whatever the generator does with a seed inside a batch
        end = start + batch_size
        out.extend(generate(captions[start:end], lengths[start:end], int(seeds.integers(2**32))))
    return out


def _multimodality(evaluator: Evaluator, generate: GenerateFn, records: list[MotionRecord],
                   sizes: ProtocolSizes, config: ProtocolConfig, rng: np.random.Generator,
                   seeds: np.random.Generator) -> float:
    chosen = rng.choice(len(records), sizes.mm_texts, replace=False)
    captions = [records[i].captions[rng.integers(len(records[i].captions))] for i in chosen]
    lengths = [len(motion_view(records[i].features)) for i in chosen]
    repeats = []
    for _ in range(sizes.mm_repeats):
        motions = _generate_batched(generate, captions, lengths, seeds, config.batch_size)
        repeats.append(evaluator.embed_motions(motions))
    return metrics.multimodality(np.stack(repeats, axis=1), sizes.mm_times, rng)


def draw(evaluator: Evaluator, records: list[MotionRecord], generate: GenerateFn | None, seed: int, r: int,
         batch_size: int) -> tuple[np.random.Generator, np.random.Generator, list[str], np.ndarray, list]:
    """Replication r's draws, in their order: (rng, generator seeds, one caption per motion, the
    reference crops' embeddings, the motions under test: a second crop draw, or generate's output)."""
    rng = np.random.default_rng([seed, r])
    seeds = np.random.default_rng([seed, r, 1])  # generator seeds, apart from the draws above
    captions = [rec.captions[rng.integers(len(rec.captions))] for rec in records]
    reference = evaluator.embed_motions([random_crop(rec.features, rng) for rec in records])
    if generate is None:
        return rng, seeds, captions, reference, [random_crop(rec.features, rng) for rec in records]
    lengths = [len(motion_view(rec.features)) for rec in records]
    return rng, seeds, captions, reference, _generate_batched(generate, captions, lengths, seeds, batch_size)


def _replication(evaluator: Evaluator, records: list[MotionRecord], generate: GenerateFn | None,
                 sizes: ProtocolSizes, config: ProtocolConfig, r: int) -> dict[str, float]:
    rng, seeds, captions, reference, motions = draw(evaluator, records, generate, config.seed, r,
                                                    config.batch_size)
    motion = evaluator.embed_motions(motions)
    text = evaluator.embed_texts(captions)
    top = metrics.r_precision(text, motion, rng)
    values = {"fid": metrics.fid(reference, motion)}
    values |= {f"r_precision_top{k + 1}": float(top[k]) for k in range(3)}
    values |= {"mm_dist": metrics.mm_dist(text, motion),
               "diversity": metrics.diversity(motion, sizes.diversity_times, rng)}
    if generate is not None:
        values["multimodality"] = _multimodality(evaluator, generate, records, sizes, config, rng, seeds)
    plausibility = physics.mean_plausibility([features_to_joints(m) for m in motions])
    values.update(plausibility.as_dict())
    return values


def evaluate(evaluator: Evaluator, records: list[MotionRecord], generate: GenerateFn | None,
             config: ProtocolConfig, label: str = "") -> tuple[dict[str, metrics.Interval], ProtocolSizes]:
    """Metrics of one row over `config.replications` replications; generate=None is the Real row."""
    sizes = ProtocolSizes.for_split(len(records), config)
    replications = tqdm(range(config.replications), desc=f"evaluate {label}".strip())
    runs = [_replication(evaluator, records, generate, sizes, config, r) for r in replications]
    summary = {key: metrics.mean_interval([run[key] for run in runs]) for key in runs[0]}
    return summary, sizes
