"""The transfer frame: a frame between the grasp and the release of a pick-and-place (not in the paper).

Between the parts, the path is demonstrated relative to both of them at once: it leaves the grasp and
heads for the release. Neither part's frame sees that (in the cube's frame the box may lie anywhere),
so with five demonstrations TP-GMR's path between the parts follows the demonstrations' average
direction, and where the new relative pose of the parts is unlike theirs it detours by centimetres.
The transfer frame has its origin at the grasp, its x axis towards the release and its x-y scaled by
their distance: in it, every demonstration's transfer runs from (0, 0) to (1, 0). It is one more
oriented frame of the reproducing TP-GMM, acting only over the transfer itself (TPGMM.set_window:
from the lift above the grasp to the arrival above the release, :func:`transfer_window`): at the
parts, where the parts' own frames are exact, a frame estimated from five chords could only pull
the tool off. In a new scene its grasp and release come from a first TP-GMR pass with the visual
frames, which is within a millimetre there.
"""

from __future__ import annotations

import numpy as np

from tplfd.errors import InputError

MIN_TRANSFER = 0.01   # m: a grasp and release closer than this in x-y give no transfer frame


def grasp_and_release(closed: np.ndarray) -> tuple[int, int] | None:
    """Rows of the first grasp and of the release after it (the first rows with the new gripper
    state), or None.  closed : array of bool, shape (T,)."""
    switches = np.flatnonzero(np.diff(closed.astype(int))) + 1
    grasps = switches[closed[switches]]
    if not grasps.size:
        return None
    releases = switches[~closed[switches] & (switches > grasps[0])]
    return (int(grasps[0]), int(releases[0])) if releases.size else None


def transfer_points(path: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The tool points (x, y, z) at the first grasp and the release after it, or None.

    path : array, shape (T, 5), columns t, x, y, z, g (g > 0.5 closed)
    """
    rows = grasp_and_release(path[:, 4] > 0.5)
    if rows is None:
        return None
    grasp, release = path[rows[0], 1:4], path[rows[1], 1:4]
    if np.linalg.norm(release[:2] - grasp[:2]) < MIN_TRANSFER:
        return None
    return grasp, release


def transfer_frame(grasp: np.ndarray, release: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A (5, 5) and b (5,) of the transfer frame for path columns (t, x, y, z, g).

    grasp, release : (3,) tool points; their x-y distance must be at least MIN_TRANSFER
    """
    d = np.asarray(release, dtype=float)[:2] - np.asarray(grasp, dtype=float)[:2]
    scale = float(np.linalg.norm(d))
    if not scale >= MIN_TRANSFER:
        raise InputError(f"grasp {np.round(grasp, 4).tolist()} and release {np.round(release, 4).tolist()} "
                         f"are {scale * 1e3:.1f} mm apart: a transfer frame needs {MIN_TRANSFER * 1e3:.0f} mm")
    c, s = d / scale
    A = np.eye(5)
    A[1:3, 1:3] = scale * np.array([[c, -s], [s, c]])
    b = np.zeros(5)
    b[1:4] = grasp
    return A, b


def transfer_window(data: np.ndarray, table_z: float, work_height: float) -> tuple[float, float] | None:
    """The transfer's times on the aligned demonstrations: from the first instant after the grasp
    that every demonstration's tool is ``work_height`` above the table, to the last such instant
    before the release; None without a grasp and release or with no such instant.

    data : array, shape (M, T, 5), aligned demonstrations (one time axis), columns t, x, y, z, g
    """
    events = grasp_and_release((data[:, :, 4] > 0.5).mean(axis=0) > 0.5)
    if events is None:
        return None
    above = data[:, :, 3].min(axis=0) - table_z >= work_height                  # (T,)
    rows = np.flatnonzero(above[events[0]:events[1]]) + events[0]
    if rows.size < 2:
        return None
    t = data[0, :, 0]
    return float(t[rows[0]]), float(t[rows[-1]])
