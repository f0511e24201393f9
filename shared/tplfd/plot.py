"""Figures a person wants to see (the paper's Figures 5, 10, 15, 16), drawn over the camera image.

Matplotlib with the Agg backend: files only, no screen needed.
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence

import numpy as np

from tplfd.vision.camera import Camera


def _figure(image: np.ndarray, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(image.shape[1] / 100, image.shape[0] / 100 + 0.4), dpi=100)
    ax.imshow(image[..., ::-1] if image.ndim == 3 else image, cmap="gray")
    ax.set_title(title, fontsize=9)
    ax.set_axis_off()
    return fig, ax, plt


def _draw_path(ax, camera: Camera, path: np.ndarray, **style) -> None:
    uv = camera.table_to_pixel(path[:, 1:3])
    ax.plot(uv[:, 0], uv[:, 1], **style)


def plot_teach(path: str | pathlib.Path, image: np.ndarray, camera: Camera, features_uv: np.ndarray,
               frame_uv: np.ndarray, labels: np.ndarray, relevant_uv: np.ndarray,
               demos: Sequence[np.ndarray], reproduced: np.ndarray | None = None) -> None:
    """Features (grey), candidate frames coloured by group, relevant frames (white rings), the
    demonstrated paths (green) and the reproduction of this demonstration (white).

    features_uv : (N, 2); frame_uv : (P, 2); labels : (P,); relevant_uv : (Q, 2), pixels
    demos : paths (T, 5) in the robot base frame; reproduced : (T, 5) or None
    """
    fig, ax, plt = _figure(image, "features (grey), groups (colours), relevant frames (white rings)")
    ax.scatter(features_uv[:, 0], features_uv[:, 1], s=2, c="0.6", alpha=0.6)
    ax.scatter(frame_uv[:, 0], frame_uv[:, 1], s=14, c=labels, cmap="tab20")
    ax.scatter(relevant_uv[:, 0], relevant_uv[:, 1], s=160, facecolors="none", edgecolors="white",
               linewidths=2)
    for demo in demos:
        _draw_path(ax, camera, demo, color="lime", linewidth=1, alpha=0.8)
    if reproduced is not None:
        _draw_path(ax, camera, reproduced, color="white", linewidth=2)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def plot_reproduction(path: str | pathlib.Path, image: np.ndarray, camera: Camera, frame_xy: np.ndarray,
                      frame_names: Sequence[str], reproduced: np.ndarray,
                      truth: np.ndarray | None = None, executed: np.ndarray | None = None) -> None:
    """The new scene with the localised frames (yellow), the reproduced path (white) and, when
    known, the true path (green dashed) and the path the robot executed (cyan dotted).
    frame_xy : (Q, 2) table metres; reproduced, truth, executed : (T, 5) paths."""
    fig, ax, plt = _figure(image, "new scene: localised frames (yellow), reproduced path (white)")
    uv = camera.table_to_pixel(frame_xy)
    ax.scatter(uv[:, 0], uv[:, 1], s=80, c="yellow", edgecolors="black")
    for (u, v), name in zip(uv, frame_names):
        ax.annotate(name, (u, v), color="yellow", fontsize=8, xytext=(6, -6), textcoords="offset points")
    if truth is not None:
        _draw_path(ax, camera, truth, color="lime", linewidth=1.5, linestyle="--")
    _draw_path(ax, camera, reproduced, color="white", linewidth=2)
    if executed is not None and len(executed):
        _draw_path(ax, camera, executed, color="cyan", linewidth=1, linestyle=":")
    grip = np.flatnonzero(np.diff(reproduced[:, 4]) != 0)
    guv = camera.table_to_pixel(reproduced[grip, 1:3])
    ax.scatter(guv[:, 0], guv[:, 1], s=40, marker="x", c="red")
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
