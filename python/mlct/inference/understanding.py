"""What the model understood of a prompt, and the embedding the denoiser gets for it.

The corpus' captions carry two facts about a motion, its action and its style; the denoiser learnt to
answer the embeddings of those captions and nothing else, and answers an embedding it never saw with
a plausible but often different motion (docs/TEXT.md). So the text side recognises the action and
the style in the prompt's embedding and hands the denoiser an embedding it was trained on for that
(action, style): the anchor, the training caption of the pair nearest the pair's mean.

The action is the one a linear classifier on the unit embedding scores highest, when the table has
one (`action_classifier`: a logistic regression fitted at export on the caption grammar's sentences,
mlct.data.grammar, which word the actions far more ways than the corpus' captions); without it, the
nearest action prototype. The style is, among that action's (action, style) pairs, the one a second
classifier (`pair_classifier`, logits over every pair, fitted on the same sentences) scores highest,
when the table has one and the prompt is not worded like the training captions; otherwise the
nearest pair prototype. The similarities shown are always cosines to the prototypes: how close the
wording is to what the model was trained on.

Pure math on a table shipped in the manifest (`understanding`, written by `mlct label-table`):
no I/O here. web/src/text/understanding.ts is the same algorithm, checked against
tests/vectors/understanding.json.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass

import numpy as np

# Styles the table names "normal" mean "no style asked": the pair a prompt without style words gets.
NORMAL = "normal"


@dataclass(frozen=True)
class LabelTable:
    """Label prototypes in the text encoder's embedding space (rows are unit vectors)."""

    actions: list[str]  # A action labels
    action_prototypes: np.ndarray  # (A, D): unit mean of each action's training-caption embeddings
    groups: list[tuple[str, str]]  # G (action, style) pairs that have training motions
    group_prototypes: np.ndarray  # (G, D): unit mean of each pair's training-caption embeddings
    anchors: np.ndarray  # (G, D): the embedding the denoiser gets for each pair
    example_captions: list[str]  # G: each pair's most typical training caption (nearest its mean)
    style_margin: float  # a style other than normal is chosen only if it beats normal by this much
    known_from: float  # best pair similarity below this: the prompt is far from all the model knows
    # at or above this the prompt is worded like the training captions and the denoiser gets its own
    # embedding (which it answers as trained); below, the pair's anchor. inf: always the anchor
    own_from: float = float("inf")
    # optional linear action classifier on the unit embedding: logits = weights @ q + bias
    action_weights: np.ndarray | None = None  # (A, D)
    action_bias: np.ndarray | None = None  # (A,)
    # optional linear classifier over the (action, style) pairs, for the style step
    pair_weights: np.ndarray | None = None  # (G, D)
    pair_bias: np.ndarray | None = None  # (G,)

    def __post_init__(self) -> None:
        a, g = len(self.actions), len(self.groups)
        for what, w, b, protos in (
            ("action", self.action_weights, self.action_bias, self.action_prototypes),
            ("pair", self.pair_weights, self.pair_bias, self.group_prototypes),
        ):
            if (w is None) != (b is None):
                raise ValueError(f"label table: the {what} classifier needs both weights and bias")
            if w is not None and (w.shape != protos.shape or np.shape(b) != (protos.shape[0],)):
                raise ValueError(f"label table: the {what} classifier's shape does not match the {what}s")
        if self.action_prototypes.shape[0] != a or self.group_prototypes.shape[0] != g:
            raise ValueError("label table: prototype rows do not match the label lists")
        if self.anchors.shape != self.group_prototypes.shape or len(self.example_captions) != g:
            raise ValueError("label table: anchors do not match the (action, style) pairs")
        missing = sorted({act for act, _ in self.groups} - set(self.actions))
        if missing:
            raise ValueError(f"label table: pairs name unknown actions {missing}")

    @property
    def styles(self) -> list[str]:
        return sorted({s for _, s in self.groups})

    def styles_of(self, action: str) -> list[str]:
        return [s for a, s in self.groups if a == action]


@dataclass(frozen=True)
class Understanding:
    actions: list[tuple[str, float]]  # the nearest actions, best first, with cosine similarity
    style: tuple[str, float]  # the chosen style of the best action, with its pair's similarity
    group: int  # index of the chosen (action, style) pair in the table
    similarity: float  # the chosen pair's similarity: how familiar the prompt is
    known: bool  # similarity >= table.known_from
    own: bool  # similarity >= table.own_from: the denoiser gets the prompt's own embedding
    conditioning: np.ndarray  # (1, D) float32: what the denoiser gets (the anchor unless own)

    @property
    def action(self) -> str:
        return self.actions[0][0]


def unit(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float64)
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)


def understand(
    embedding: np.ndarray, table: LabelTable, top: int = 3, action: str | None = None
) -> Understanding:
    """embedding: (D,) or (1, D) from the shipped text encoder. Actions are ordered by the table's
    classifier when it has one, else by similarity. action: an action chosen by another rule (a
    benchmark's), which then comes first; the style and anchor steps are as ever."""
    q = unit(np.asarray(embedding, np.float64).reshape(-1))
    if q.shape[0] != table.action_prototypes.shape[1]:
        raise ValueError(
            f"embedding has {q.shape[0]} values; the label table expects {table.action_prototypes.shape[1]}"
        )
    action_sims = table.action_prototypes.astype(np.float64) @ q
    scores = action_sims if table.action_weights is None else action_logits(q, table)
    order = np.argsort(-scores, kind="stable")
    if action is not None:
        if action not in table.actions:
            raise ValueError(f"action {action!r} is not in the label table")
        first = table.actions.index(action)
        order = np.array([first, *(i for i in order if i != first)])
    actions = [(table.actions[i], float(action_sims[i])) for i in order[:top]]
    best = actions[0][0]
    group_sims = table.group_prototypes.astype(np.float64) @ q
    candidates = [i for i, (a, _) in enumerate(table.groups) if a == best]
    chosen = max(candidates, key=lambda i: (group_sims[i], -i))
    normal = next((i for i in candidates if table.groups[i][1] == NORMAL), None)
    if normal is not None and group_sims[chosen] - group_sims[normal] < table.style_margin:
        chosen = normal
    # worded like a training caption: that caption's pair, and the prompt's own embedding
    own = float(group_sims[chosen]) >= table.own_from
    if not own and table.pair_weights is not None:
        logits = pair_logits(q, table)
        chosen = max(candidates, key=lambda i: (logits[i], -i))
    similarity = float(group_sims[chosen])
    raw = np.asarray(embedding, np.float32).reshape(1, -1)
    return Understanding(
        actions=actions,
        style=(table.groups[chosen][1], similarity),
        group=chosen,
        similarity=similarity,
        known=similarity >= table.known_from,
        own=own,
        conditioning=raw.copy() if own else table.anchors[chosen].astype(np.float32)[None],
    )


def action_logits(q: np.ndarray, table: LabelTable) -> np.ndarray:
    """The action classifier's (A,) logits for a unit embedding q, in float64."""
    assert table.action_weights is not None and table.action_bias is not None
    return table.action_weights.astype(np.float64) @ q + table.action_bias.astype(np.float64)


def pair_logits(q: np.ndarray, table: LabelTable) -> np.ndarray:
    """The pair classifier's (G,) logits for a unit embedding q, in float64."""
    assert table.pair_weights is not None and table.pair_bias is not None
    return table.pair_weights.astype(np.float64) @ q + table.pair_bias.astype(np.float64)


# ---------------------------------------------------------------- the manifest's form
def _pack(rows: np.ndarray) -> dict:
    """Rows as little-endian float16, base64: a (G, 384) table in ~1 kB per row of JSON."""
    rows = np.ascontiguousarray(rows, dtype="<f2")
    return {"shape": list(rows.shape), "float16_base64": base64.b64encode(rows.tobytes()).decode("ascii")}


def _unpack(blob: dict) -> np.ndarray:
    shape = tuple(int(n) for n in blob["shape"])
    data = np.frombuffer(base64.b64decode(blob["float16_base64"]), dtype="<f2")
    if data.size != int(np.prod(shape)):
        raise ValueError(
            f"label table: {data.size} values where the shape {list(shape)} needs {np.prod(shape)}"
        )
    return data.reshape(shape).astype(np.float32)


def table_to_manifest(table: LabelTable) -> dict:
    return {
        "actions": table.actions,
        "action_prototypes": _pack(table.action_prototypes),
        "groups": [
            {"action": a, "style": s, "example_caption": c}
            for (a, s), c in zip(table.groups, table.example_captions, strict=True)
        ],
        "group_prototypes": _pack(table.group_prototypes),
        "anchors": _pack(table.anchors),
        "style_margin": table.style_margin,
        "known_from": table.known_from,
        **({} if table.own_from == float("inf") else {"own_from": table.own_from}),
        **_classifier_entry("action_classifier", table.action_weights, table.action_bias),
        **_classifier_entry("pair_classifier", table.pair_weights, table.pair_bias),
    }


def _classifier_entry(key: str, weights: np.ndarray | None, bias: np.ndarray | None) -> dict:
    if weights is None or bias is None:
        return {}
    # bias as JSON doubles: the same numbers in both languages
    return {key: {"weights": _pack(weights), "bias": [float(b) for b in bias]}}


def _classifier_from(entry: dict, key: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    clf = entry.get(key)
    if clf is None:
        return None, None
    return _unpack(clf["weights"]), np.asarray([float(b) for b in clf["bias"]], np.float64)


def table_from_manifest(entry: dict) -> LabelTable:
    """The manifest's `understanding` entry; a clear error when it is damaged."""
    try:
        groups = entry["groups"]
        weights, bias = _classifier_from(entry, "action_classifier")
        pair_weights, pair_bias = _classifier_from(entry, "pair_classifier")
        return LabelTable(
            actions=list(entry["actions"]),
            action_prototypes=_unpack(entry["action_prototypes"]),
            groups=[(g["action"], g["style"]) for g in groups],
            group_prototypes=_unpack(entry["group_prototypes"]),
            anchors=_unpack(entry["anchors"]),
            example_captions=[g["example_caption"] for g in groups],
            style_margin=float(entry["style_margin"]),
            known_from=float(entry["known_from"]),
            own_from=float(entry.get("own_from", float("inf"))),
            action_weights=weights,
            action_bias=bias,
            pair_weights=pair_weights,
            pair_bias=pair_bias,
        )
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"manifest 'understanding' entry is damaged ({e}); re-run `mlct label-table`") from e


# ---------------------------------------------------------------- building it
def build_table(
    embeddings: np.ndarray,
    captions: list[str],
    actions: list[str],
    styles: list[str],
    style_margin: float,
    known_from: float,
    style_weight: float,
    own_from: float = float("inf"),
) -> LabelTable:
    """From the training captions' embeddings and their motions' (action, style). A pair's anchor is
    its action's prototype moved towards the pair's own prototype by style_weight (0: the action
    prototype, the same for every style; 1: the pair's prototype), re-normalised."""
    emb = unit(np.asarray(embeddings, np.float64))
    action_names = sorted(set(actions))
    act = np.array(actions)
    action_protos = unit(np.stack([emb[act == a].mean(0) for a in action_names]))
    keys = np.array([f"{a}\t{s}" for a, s in zip(actions, styles, strict=True)])
    group_names = sorted(set(keys.tolist()), key=lambda k: (action_names.index(k.split("\t")[0]), k))
    protos, anchors, examples = [], [], []
    for key in group_names:
        rows = np.flatnonzero(keys == key)
        proto = unit(emb[rows].mean(0))
        base = action_protos[action_names.index(key.split("\t")[0])]
        protos.append(proto)
        anchors.append(unit(base + style_weight * (proto - base)))
        examples.append(captions[rows[int(np.argmax(emb[rows] @ proto))]])
    return LabelTable(
        actions=action_names,
        action_prototypes=action_protos.astype(np.float32),
        groups=[tuple(k.split("\t")) for k in group_names],  # type: ignore[misc]
        group_prototypes=np.stack(protos).astype(np.float32),
        anchors=np.stack(anchors).astype(np.float32),
        example_captions=examples,
        style_margin=style_margin,
        known_from=known_from,
        own_from=own_from,
    )
