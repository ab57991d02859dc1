"""Stick-figure rendering of joint positions: animated GIF/MP4 and a PNG strip of key poses."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mlct.data.skeleton import SMPL22, layout_for_features, layout_for_joints  # noqa: E402

CHAIN_COLOURS = ["#d62728", "#1f77b4", "#333333", "#ff7f0e", "#2ca02c"]  # r leg, l leg, spine, r arm, l arm


def load_joints(path: Path) -> np.ndarray:
    """(T, J, 3) joints from a joints .npy, a features .npy or a BVH file."""
    if path.suffix.lower() == ".bvh":
        from mlct.data.bvh import bvh_to_joints
        from mlct.data.features import canonicalize

        return canonicalize(bvh_to_joints(path))
    arr = np.load(path)
    if arr.ndim == 3 and arr.shape[-1] == 3:
        return arr
    if arr.ndim == 2:
        from mlct.data.features import features_to_joints

        return features_to_joints(arr, layout_for_features(arr.shape[-1]).num_joints)
    raise ValueError(f"{path}: expected (T,J,3) joints or (T,F) features, got shape {arr.shape}")


def _draw(ax, joints: np.ndarray, frame: int, bounds: tuple, alpha: float = 1.0, trail: bool = True) -> None:
    layout = layout_for_joints(joints.shape[1]) if joints.shape[1] != 22 else SMPL22
    p = joints[frame]
    for chain, colour in zip(layout.kinematic_chain, CHAIN_COLOURS, strict=False):
        ax.plot(p[list(chain), 0], p[list(chain), 2], p[list(chain), 1], color=colour, lw=2.5, alpha=alpha)
    if trail:
        ax.plot(joints[: frame + 1, 0, 0], joints[: frame + 1, 0, 2], np.zeros(frame + 1), color="#999", lw=1)
    (x0, x1), (z0, z1), (y0, y1) = bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_zlim(y0, y1)
    if not ax.collections:  # one floor per axes, also when several poses are drawn on it
        xx, zz = np.meshgrid(np.linspace(x0, x1, 2), np.linspace(z0, z1, 2))
        ax.plot_surface(xx, zz, np.zeros_like(xx), color="#ddd", alpha=0.3)
    ax.set_axis_off()
    ax.view_init(elev=15, azim=-60)


def _bounds(joints: np.ndarray, min_half: float = 1.0) -> tuple:
    lo, hi = joints.reshape(-1, 3).min(0), joints.reshape(-1, 3).max(0)
    centre, half = (lo + hi) / 2, max(float((hi - lo)[[0, 2]].max()) / 2, min_half)
    return (
        (centre[0] - half, centre[0] + half),
        (centre[2] - half, centre[2] + half),
        (0, max(2 * half, 2.0)),
    )


def render_frames(joints: np.ndarray, size: int = 320, title: str = "", every: int = 1) -> list[np.ndarray]:
    bounds = _bounds(joints)
    fig = plt.figure(figsize=(size / 80, size / 80), dpi=80)
    frames = []
    for f in range(0, len(joints), every):
        fig.clf()
        ax = fig.add_subplot(projection="3d")
        _draw(ax, joints, f, bounds)
        if title:
            fig.suptitle(title, fontsize=8)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return frames


def render_strip(joints: np.ndarray, out: Path, poses: int = 6, title: str = "") -> Path:
    """A row of key poses, evenly spaced in time (a picture for a README)."""
    bounds = _bounds(joints)
    fig = plt.figure(figsize=(2.2 * poses, 2.6), dpi=90)
    for k, f in enumerate(np.linspace(0, len(joints) - 1, poses).round().astype(int)):
        ax = fig.add_subplot(1, poses, k + 1, projection="3d")
        _draw(ax, joints, int(f), bounds)
        ax.set_title(f"{f / 20:.1f} s", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def render_file(path: Path, out: Path, fps: float = 20.0, strip: bool = True, title: str = "") -> list[Path]:
    import imageio.v2 as imageio

    joints = load_joints(path)
    title = title or path.stem
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{out}: output must end in .gif or .mp4")
    every = 2 if suffix == ".gif" else 1  # GIF at 10 fps keeps files small
    frames = render_frames(joints, title=title, every=every)
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        imageio.mimsave(out, frames, duration=every / fps, loop=0)
    else:
        try:
            imageio.mimsave(out, frames, fps=fps, macro_block_size=1)
        except (ImportError, ValueError) as e:
            raise ValueError(f"MP4 needs the imageio-ffmpeg package ({e}); write a .gif instead") from None
    written = [out]
    if strip:
        written.append(render_strip(joints, out.with_suffix(".png"), title=title))
    return written
