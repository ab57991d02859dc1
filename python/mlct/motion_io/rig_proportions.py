"""A rig with a motion's proportions: a preset's bones, hierarchy, axes, units and rest directions.

A rig keeps its own bone lengths, so one with the preset's proportions cannot follow our joints
closely (its hips are wider, its arms longer); one with ours, scaled by the leg-length ratio, can:
only the angle between the children of the pelvis and of spine3, which moves a little over a
motion, is left to differ. The tests and `mlct bench rig` measure the retargeting on such rigs. So
each single-child bone keeps the preset's rest direction (T- or A-pose) with our length times the
scale, and the children of the pelvis and spine3 sit where our motion puts them on median, in the
frame of the spine (up) and the hips or collars (left).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mlct.data.skeleton import SMPL22
from mlct.motion_io.retarget import leg_length_m
from mlct.motion_io.rig import Rig
from mlct.motion_io.skeleton_fit import shortest_arc

BRANCHES = {"pelvis": ("spine1", "l_hip", "r_hip"), "spine3": ("neck", "l_collar", "r_collar")}


def _frame(up: np.ndarray, left: np.ndarray) -> np.ndarray:
    """(..., 3, 3) columns: left (orthogonalised), up, forward."""
    y = up / np.linalg.norm(up, axis=-1, keepdims=True)
    x = left - np.sum(left * y, axis=-1, keepdims=True) * y
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def with_proportions(rig: Rig, joints: np.ndarray) -> Rig:
    """The rig with the proportions of (T, 22, 3) joints times rig leg / our leg."""
    idx = SMPL22.index
    rest = rig.rest_metres()
    scale = rig.leg_length_m() / leg_length_m(joints)
    bone_of = [rig.joints[n] for n in SMPL22.joint_names]
    lengths = SMPL22.bone_lengths(joints)
    vectors = {}  # our joint index -> its new rest vector from its parent's bone, metres
    for j, p in enumerate(SMPL22.parents):
        if p >= 0:
            old = rest[bone_of[j]] - rest[bone_of[p]]
            vectors[j] = old / np.linalg.norm(old) * lengths[j] * scale
    for parent, (main, left, right) in BRANCHES.items():
        ours = _frame(
            joints[:, idx(main)] - joints[:, idx(parent)], joints[:, idx(left)] - joints[:, idx(right)]
        )
        theirs = _frame(
            rest[bone_of[idx(main)]] - rest[bone_of[idx(parent)]],
            rest[bone_of[idx(left)]] - rest[bone_of[idx(right)]],
        )
        for kid in (main, left, right):
            local = np.einsum("tba,tb->ta", ours, joints[:, idx(kid)] - joints[:, idx(parent)])
            vectors[idx(kid)] = theirs @ np.median(local, axis=0) * scale
    joint_of = {b: j for j, b in enumerate(bone_of)}
    # the driven bone each undriven one leads to, for bones on a chain between two driven ones
    leads_to: dict[int, int] = {}
    for j, p in enumerate(SMPL22.parents):
        if p >= 0:
            b = rig.parents[bone_of[j]]
            while b != bone_of[p]:
                leads_to[b] = j
                b = rig.parents[b]
    new = rest.copy()
    for b, p in enumerate(rig.parents):
        if b in joint_of and joint_of[b] > 0:
            j = joint_of[b]
            new[b] = new[bone_of[SMPL22.parents[j]]] + vectors[j]
        elif b in leads_to:
            j = leads_to[b]
            top = bone_of[SMPL22.parents[j]]
            old = rest[bone_of[j]] - rest[top]
            turn = shortest_arc(old / np.linalg.norm(old), vectors[j] / np.linalg.norm(vectors[j]))
            new[b] = new[top] + np.linalg.norm(vectors[j]) / np.linalg.norm(old) * turn @ (
                rest[b] - rest[top]
            )
        elif p >= 0:
            new[b] = new[p] + rest[b] - rest[p]
    return dataclasses.replace(rig, rest=new @ rig.axes / rig.unit_to_metres)
