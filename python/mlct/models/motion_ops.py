"""Differentiable features -> joints (HumanML3D's recover_from_ric) in torch, for the joint loss
and for the exported decoder graph. Mirrors mlct.data.features.features_to_joints (numpy)."""

from __future__ import annotations

import torch


def features_to_joints(features: torch.Tensor, num_joints: int = 22) -> torch.Tensor:
    """(B, T, F) un-normalised features -> (B, T, J, 3) joint positions (metres)."""
    # 1. heading angle: cumulative half-angle yaw velocity, starting at 0 on frame 0
    rot_vel = features[..., 0]
    ang = torch.cumsum(torch.cat([torch.zeros_like(rot_vel[..., :1]), rot_vel[..., :-1]], dim=-1), dim=-1)
    cos, sin = torch.cos(2 * ang), torch.sin(2 * ang)
    # 2. root x/z: heading-frame velocities rotated back to the world, summed
    vx = torch.cat([torch.zeros_like(rot_vel[..., :1]), features[..., :-1, 1]], dim=-1)
    vz = torch.cat([torch.zeros_like(rot_vel[..., :1]), features[..., :-1, 2]], dim=-1)
    root_x = torch.cumsum(cos * vx - sin * vz, dim=-1)
    root_z = torch.cumsum(sin * vx + cos * vz, dim=-1)
    # 3. body joints: root-relative positions rotated by the inverse heading, plus the root
    ric = features[..., 4 : 4 + (num_joints - 1) * 3].reshape(*features.shape[:-1], num_joints - 1, 3)
    c, s = cos.unsqueeze(-1), sin.unsqueeze(-1)
    x = c * ric[..., 0] - s * ric[..., 2] + root_x.unsqueeze(-1)
    z = s * ric[..., 0] + c * ric[..., 2] + root_z.unsqueeze(-1)
    body = torch.stack([x, ric[..., 1], z], dim=-1)
    root = torch.stack([root_x, features[..., 3], root_z], dim=-1).unsqueeze(-2)
    return torch.cat([root, body], dim=-2)
