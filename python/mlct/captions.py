"""Captions written from action and style labels (the Bandai clips have labels, not sentences).

Each action has several phrasings of what the body does and each style several phrasings of
how; a caption joins a subject, an action phrase and a style phrase in one of a few sentence
shapes. Captions are deterministic for a (clip id, seed) pair.
"""

from __future__ import annotations

import hashlib
import random

ACTIONS: dict[str, list[str]] = {
    "walk": [
        "walks forward",
        "walks straight ahead",
        "takes a walk forward",
        "is walking forward",
        "strolls forward",
        "walks a few steps forward",
    ],
    "run": [
        "runs forward",
        "jogs forward",
        "is running straight ahead",
        "runs ahead at a steady pace",
        "runs a few strides forward",
    ],
    "dash": [
        "dashes forward",
        "sprints forward",
        "runs forward as fast as possible",
        "bursts into a sprint",
        "races ahead at full speed",
    ],
    "walk-back": [
        "walks backwards",
        "steps backwards",
        "walks back without turning around",
        "moves backwards step by step",
        "retreats walking backwards",
    ],
    "walk-left": [
        "walks to the left",
        "steps sideways to the left",
        "moves to the left side",
        "walks sideways toward the left",
        "sidesteps to the left",
    ],
    "walk-right": [
        "walks to the right",
        "steps sideways to the right",
        "moves to the right side",
        "walks sideways toward the right",
        "sidesteps to the right",
    ],
    "walk-turn-left": [
        "walks and turns left",
        "walks forward then turns to the left",
        "walks in a left turn",
        "walks while turning left",
        "makes a left turn while walking",
    ],
    "walk-turn-right": [
        "walks and turns right",
        "walks forward then turns to the right",
        "walks in a right turn",
        "walks while turning right",
        "makes a right turn while walking",
    ],
    "bow": ["bows", "bows forward politely", "bends forward in a bow", "takes a bow", "bows the upper body"],
    "bye": [
        "waves goodbye",
        "waves a hand to say bye",
        "says goodbye with a wave",
        "waves farewell",
        "lifts a hand and waves bye",
    ],
    "byebye": [
        "waves goodbye with big motions",
        "waves bye bye",
        "waves both arms to say goodbye",
        "waves farewell energetically",
        "says bye bye with waving",
    ],
    "guide": [
        "gestures to guide someone",
        "points the way with an arm",
        "shows the way with a hand",
        "guides someone with a sweeping arm",
        "directs someone with a gesture",
    ],
    "respond": [
        "responds with a gesture",
        "answers with a nod and a gesture",
        "reacts and responds",
        "acknowledges someone with a gesture",
        "replies with a small gesture",
    ],
    "call": [
        "calls someone over",
        "beckons someone to come",
        "waves someone over",
        "calls out and gestures to come",
        "signals someone to come closer",
    ],
    "punch": [
        "throws a punch",
        "punches forward",
        "strikes with a fist",
        "jabs forward with a fist",
        "throws punches",
    ],
    "kick": [
        "kicks",
        "kicks forward with a leg",
        "throws a kick",
        "kicks out with one leg",
        "delivers a kick",
    ],
    "slash": [
        "slashes with a sword",
        "swings an imaginary sword",
        "makes a slashing motion",
        "cuts through the air with a blade",
        "slashes diagonally",
    ],
    "dance-short": [
        "dances",
        "does a short dance",
        "dances for a moment",
        "performs a short dance",
        "moves to a rhythm",
    ],
    "dance-long": [
        "dances",
        "performs a long dance",
        "dances for a while",
        "keeps dancing",
        "dances a full routine",
    ],
    "wave-both-hands": [
        "waves both hands",
        "waves with both arms",
        "raises both hands and waves",
        "waves both hands in the air",
        "greets by waving both hands",
    ],
    "wave-left-hand": [
        "waves the left hand",
        "waves with the left arm",
        "raises the left hand and waves",
        "waves hello with the left hand",
        "greets by waving the left hand",
    ],
    "wave-right-hand": [
        "waves the right hand",
        "waves with the right arm",
        "raises the right hand and waves",
        "waves hello with the right hand",
        "greets by waving the right hand",
    ],
    "raise-up-both-hands": [
        "raises both hands",
        "lifts both arms up",
        "puts both hands up in the air",
        "raises both arms overhead",
        "holds both hands up",
    ],
    "raise-up-left-hand": [
        "raises the left hand",
        "lifts the left arm up",
        "puts the left hand up",
        "raises the left arm overhead",
        "holds the left hand up",
    ],
    "raise-up-right-hand": [
        "raises the right hand",
        "lifts the right arm up",
        "puts the right hand up",
        "raises the right arm overhead",
        "holds the right hand up",
    ],
}

# "how": adverbial phrases; "who": adjectives for the subject ("" = plain subject)
STYLES: dict[str, dict[str, list[str]]] = {
    "normal": {"how": ["", "normally", "in a normal way", "casually"], "who": ["", "calm"]},
    "happy": {"how": ["happily", "in a happy way", "cheerfully", "joyfully"], "who": ["happy", "cheerful"]},
    "sad": {"how": ["sadly", "in a sad way", "gloomily", "with a heavy heart"], "who": ["sad", "gloomy"]},
    "angry": {"how": ["angrily", "in an angry way", "furiously", "with anger"], "who": ["angry", "furious"]},
    "proud": {"how": ["proudly", "in a proud way", "with pride", "with the chest out"], "who": ["proud"]},
    "not-confident": {
        "how": ["timidly", "without confidence", "hesitantly", "in an unsure way"],
        "who": ["timid", "shy", "unsure"],
    },
    "masculinity": {"how": ["in a masculine way", "manly", "with a masculine swagger"], "who": ["masculine"]},
    "masculine": {"how": ["in a masculine way", "manly", "with a masculine swagger"], "who": ["masculine"]},
    "feminine": {"how": ["in a feminine way", "gracefully", "elegantly"], "who": ["feminine", "graceful"]},
    "childish": {
        "how": ["childishly", "like a child", "in a childish way", "playfully"],
        "who": ["childish", "playful"],
    },
    "youthful": {
        "how": ["youthfully", "in a youthful way", "energetically like a young person"],
        "who": ["young", "youthful"],
    },
    "old": {
        "how": ["like an old person", "slowly like an elderly person", "in an old way"],
        "who": ["old", "elderly"],
    },
    "elderly": {
        "how": ["like an elderly person", "slowly like an old person", "in an elderly way"],
        "who": ["elderly", "old"],
    },
    "tired": {"how": ["tiredly", "in a tired way", "wearily", "as if tired"], "who": ["tired", "weary"]},
    "exhausted": {
        "how": ["in an exhausted way", "wearily", "as if exhausted", "with exhaustion"],
        "who": ["exhausted", "worn out"],
    },
    "active": {
        "how": ["actively", "energetically", "in an active way", "with lots of energy"],
        "who": ["energetic", "active"],
    },
    "musical": {
        "how": ["like in a musical", "theatrically", "in a musical way", "with theatrical flair"],
        "who": ["theatrical"],
    },
    "giant": {
        "how": ["like a giant", "heavily like a giant", "in a giant's way", "with big heavy movements"],
        "who": ["giant", "huge"],
    },
    "chimpira": {
        "how": ["like a thug", "in a thuggish way", "with a delinquent swagger", "like a street punk"],
        "who": ["thuggish", "delinquent"],
    },
}

SUBJECTS = ["a person", "someone", "the person", "a man", "a woman", "a figure"]
MIRROR_ACTIONS = {
    "walk-left": "walk-right",
    "walk-right": "walk-left",
    "walk-turn-left": "walk-turn-right",
    "walk-turn-right": "walk-turn-left",
    "wave-left-hand": "wave-right-hand",
    "wave-right-hand": "wave-left-hand",
    "raise-up-left-hand": "raise-up-right-hand",
    "raise-up-right-hand": "raise-up-left-hand",
}


def _article(subject: str, adjective: str) -> str:
    noun = subject.split(" ", 1)[1] if " " in subject else "person"
    art = "an" if adjective[0] in "aeiou" else "a"
    return f"{art} {adjective} {noun}" if subject != "someone" else f"{art} {adjective} person"


def caption(action: str, style: str, rng: random.Random) -> str:
    """One sentence for (action, style), e.g. 'a tired person waves the right hand slowly.'"""
    if action not in ACTIONS:
        raise KeyError(f"no phrasings for action {action!r}: add them to mlct/captions.py")
    if style not in STYLES:
        raise KeyError(f"no phrasings for style {style!r}: add them to mlct/captions.py")
    subject = rng.choice(SUBJECTS)
    act = rng.choice(ACTIONS[action])
    how = rng.choice(STYLES[style]["how"])
    who = rng.choice(STYLES[style]["who"])
    shape = rng.randrange(3)
    if shape == 0 or (shape == 1 and not who):
        text = f"{subject} {act} {how}".strip()
    elif shape == 1:
        text = f"{_article(subject, who)} {act}"
    else:
        text = f"{how}, {subject} {act}" if how else f"{subject} {act}"
    return text[0].upper() + text[1:] + "."


def captions_for(clip_id: str, action: str, style: str, count: int, seed: int) -> list[str]:
    """`count` distinct-where-possible captions, deterministic for (clip_id, seed)."""
    digest = hashlib.sha256(f"{seed}:{clip_id}".encode()).digest()
    rng = random.Random(int.from_bytes(digest[:8], "little"))
    out: list[str] = []
    for _ in range(count * 10):
        c = caption(action, style, rng)
        if c not in out:
            out.append(c)
        if len(out) == count:
            break
    return out


def pos_tokens(text: str) -> str:
    """HumanML3D's 'word/POS' token field. Our vocabulary is closed, so a small tag table is
    enough for Guo et al.'s word-vector loaders; unknown words get OTHER."""
    tags = {
        "a": "DET",
        "an": "DET",
        "the": "DET",
        "person": "NOUN",
        "man": "NOUN",
        "woman": "NOUN",
        "figure": "NOUN",
        "someone": "PRON",
        "hand": "NOUN",
        "hands": "NOUN",
        "arm": "NOUN",
        "arms": "NOUN",
        "left": "ADJ",
        "right": "ADJ",
        "both": "DET",
        "forward": "ADV",
        "backwards": "ADV",
        "and": "CCONJ",
        "with": "ADP",
        "to": "ADP",
        "in": "ADP",
        "like": "ADP",
    }
    words = [w.strip(".,").lower() for w in text.split()]
    out = []
    for w in words:
        tag = tags.get(w) or (
            "VERB" if w.endswith("s") and w not in ("as",) else "ADV" if w.endswith("ly") else "OTHER"
        )
        out.append(f"{w}/{tag}")
    return " ".join(out)
