"""The hard R-precision protocol: each motion ranks its own caption against 31 confusable captions.

Guo et al.'s pools of 32 random test pairs hold a dozen different actions on this corpus, so real
test motions score R@3 0.997 and every row looks alike. Here a motion's pool is its drawn caption and
the 31 captions of *other labels* (action, style) nearest to it in the evaluator's text space, taken
from the confusable tiers of `confusion_tier` (0: the mirrored side's label in the same style, 1: the
same action in another style, 2: another action of its `ACTION_FAMILIES`), then, only when those run
short, from tier 3 (any other label). The captions come from a bank of every split's captions (a
test-only bank left real test motions above R@3 0.95); a text that also describes the motion's own
label is never a distractor, and a pool depends only on the motion's label and drawn caption, so
every row is ranked against the same pools. R@k: the share of motions whose own caption is among
the k nearest (ties count as misses).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mlct.eval.metrics import R_PRECISION_POOL, R_PRECISION_TOP_K

# action family -> the regular expression its action labels match (Bandai Namco's action names)
ACTION_FAMILIES: dict[str, str] = {
    "locomotion": r"walk.*|run|dash",
    "arms": r"wave-.*|raise-up-.*",
    "greeting": r"bow|bye|byebye|call|guide|respond",
    "strike": r"punch|kick|slash",
}
TIER_MIRROR, TIER_STYLE, TIER_FAMILY, TIER_OTHER = 0, 1, 2, 3
Label = tuple[str, str]  # (action, style)


def action_family(action: str) -> str:
    """The family an action belongs to; an action outside every family is its own family."""
    for family, pattern in ACTION_FAMILIES.items():
        if re.fullmatch(pattern, action):
            return family
    return action


def mirror_action(action: str) -> str:
    """The action with left and right exchanged (itself when it names no side)."""
    swap = {"left": "right", "right": "left"}
    return re.sub(r"\b(left|right)\b", lambda m: swap[m.group(1)], action)


def confusion_tier(motion: Label, other: Label) -> int | None:
    """How confusable a caption of label `other` is for a motion of label `motion` (lower: more);
    None when the labels are the same (not a distractor)."""
    if other == motion:
        return None
    (action, style), (other_action, other_style) = motion, other
    mirrored = mirror_action(action)
    if mirrored != action and other_action == mirrored and other_style == style:
        return TIER_MIRROR
    if other_action == action:
        return TIER_STYLE
    if action_family(other_action) == action_family(action):
        return TIER_FAMILY
    return TIER_OTHER


def normal_text(text: str) -> str:
    """A caption as the bank keys it: lower case, runs of white space as one space."""
    return " ".join(text.lower().split())


@dataclass(frozen=True)
class CaptionBank:
    """The distinct caption texts of some motions and every label each text describes."""

    texts: list[str]
    text_labels: list[frozenset[Label]]

    @staticmethod
    def build(labels: Sequence[Label], captions: Sequence[Sequence[str]]) -> CaptionBank:
        if len(labels) != len(captions):
            raise ValueError(f"{len(labels)} labels for {len(captions)} caption lists")
        index: dict[str, int] = {}
        texts: list[str] = []
        described: list[set[Label]] = []
        for label, caps in zip(labels, captions, strict=True):
            for caption in caps:
                key = normal_text(caption)
                if key not in index:
                    index[key] = len(texts)
                    texts.append(caption)
                    described.append(set())
                described[index[key]].add((label[0], label[1]))
        return CaptionBank(texts, [frozenset(s) for s in described])

    def lookup(self) -> dict[str, int]:
        return {normal_text(t): j for j, t in enumerate(self.texts)}


def tier_matrix(motion_labels: Sequence[Label], bank: CaptionBank) -> np.ndarray:
    """(motions, texts) confusion tier of every bank text for every motion; -1: the text describes
    the motion's own label (not a distractor). A text of several labels takes its most confusable."""
    kinds = sorted({tuple(x) for x in motion_labels})
    row_of = {label: r for r, label in enumerate(kinds)}
    table = np.empty((len(kinds), len(bank.texts)), np.int64)
    for r, label in enumerate(kinds):
        for j, described in enumerate(bank.text_labels):
            tiers = [confusion_tier(label, other) for other in described]
            table[r, j] = -1 if None in tiers else min(t for t in tiers if t is not None)
    return table[[row_of[tuple(x)] for x in motion_labels]]


class HardPools:
    """The hard pools of a split's motions against a caption bank with its text embeddings."""

    def __init__(self, motion_labels: Sequence[Label], bank: CaptionBank, text_embeddings: np.ndarray,
                 pool: int = R_PRECISION_POOL) -> None:
        if len(text_embeddings) != len(bank.texts):
            raise ValueError(f"{len(text_embeddings)} text embeddings for {len(bank.texts)} texts")
        self.bank, self.pool = bank, pool
        self.text = np.asarray(text_embeddings, dtype=np.float64)
        self.tier = tier_matrix(motion_labels, bank)
        short = np.flatnonzero((self.tier >= 0).sum(1) < pool - 1)
        if len(short):
            raise ValueError(f"{len(short)} motion(s) have fewer than {pool - 1} distractor captions in the "
                             f"bank (first: label {tuple(motion_labels[short[0]])})")
        self._cache: dict[tuple[int, int], np.ndarray] = {}

    def pool_of(self, motion: int, own: int) -> np.ndarray:
        """(pool,) text indices: own (the motion's drawn caption) first, then its distractors."""
        key = (motion, own)
        if key not in self._cache:
            tier = self.tier[motion]
            if tier[own] != -1:
                raise ValueError(f"text {own} ({self.bank.texts[own]!r}) is not a caption of motion {motion}")
            distance = np.linalg.norm(self.text - self.text[own], axis=1)
            ok = np.flatnonzero(tier >= 0)
            fill = (tier[ok] == TIER_OTHER).astype(np.int64)
            order = np.lexsort((ok, distance[ok], fill))  # confusable first, nearest first
            self._cache[key] = np.r_[own, ok[order[: self.pool - 1]]]
        return self._cache[key]

    def pools(self, own: Sequence[int]) -> np.ndarray:
        """(M, pool) text indices, row i the pool of motion i with own[i] as its caption."""
        return np.stack([self.pool_of(i, int(j)) for i, j in enumerate(own)])

    def tier_counts(self, pools: np.ndarray) -> np.ndarray:
        """(4,) distractors of each tier in the pools, summed over motions."""
        tiers = np.take_along_axis(self.tier, pools[:, 1:], axis=1)
        return np.bincount(tiers.ravel(), minlength=4)[:4]


def hard_r_precision(motion: np.ndarray, text: np.ndarray, pools: np.ndarray,
                     top_k: int = R_PRECISION_TOP_K) -> np.ndarray:
    """(top_k,) share of motions whose own caption (pools[:, 0]) is among the k nearest of its
    pool's caption embeddings. motion: (M, D) embeddings; text: (texts, D) embeddings."""
    if len(motion) != len(pools):
        raise ValueError(f"{len(motion)} motions for {len(pools)} pools")
    candidates = np.asarray(text)[pools]  # (M, pool, D)
    distances = np.linalg.norm(candidates - np.asarray(motion)[:, None, :], axis=2)
    rank = (distances < distances[:, :1]).sum(1)  # how many captions are strictly closer
    return np.array([(rank < k).mean() for k in range(1, top_k + 1)])
