"""Does a model explain its demonstrations? The working points no frame carries, for a teach that failed.

A task-parameterised model can only put the tool where some frame holds it: a working point of the
demonstrations (a grasp, a release, the start and end of a trace at the parts) must sit at one place
in some frame's coordinates across the demonstrations (eq. 1's A, b), or in the robot base frame.
:func:`unexplained_points` lists those that do not, with the frame that comes closest, so that a
teach whose held-out reproduction misses the parts can say why (a part without usable keypoints or
outline, a part that was never seen).
"""

from __future__ import annotations

import dataclasses

import numpy as np

EXPLAINED = 0.002          # a working point is carried by a frame when it moves less than this in it, metres


@dataclasses.dataclass(frozen=True)
class WorkingPoint:
    """A working point of the aligned demonstrations that no frame explains.

    label : what it is ("grasp", "release", "start of the work at the parts", ...)
    row : its row in the aligned demonstrations;  xy : (M, 2) its table position in each
    best_frame : the frame it moves least in (or "the robot base");  spread : how far, metres
    """

    label: str
    row: int
    xy: np.ndarray
    best_frame: str
    spread: float


def working_rows(data: np.ndarray, at_parts: np.ndarray) -> list[tuple[str, int]]:
    """(label, row) of the working points of aligned demonstrations (M, T, 5): every gripper switch,
    else the first and last row at the parts (``at_parts`` (M, T) bool, of the first demonstration)."""
    closed = data[0, :, 4] > 0.5
    switches = np.flatnonzero(np.diff(closed.astype(int))) + 1
    if switches.size:
        return [("grasp" if closed[r] else "release", int(r)) for r in switches]
    rows = np.flatnonzero(at_parts[0])
    if not rows.size:
        return []
    return [("start of the work at the parts", int(rows[0])), ("end of the work at the parts", int(rows[-1]))]


def unexplained_points(data: np.ndarray, at_parts: np.ndarray, pos: np.ndarray, ang: np.ndarray,
                       oriented: np.ndarray, names: list[str], tolerance: float = EXPLAINED) -> list[WorkingPoint]:
    """The working points that no frame holds at one place across the demonstrations.

    Parameters
    ----------
    data : array, shape (M, T, 5)
        aligned demonstrations, columns t, x, y, z, g
    at_parts : array, shape (M, T), bool
        where the tool works at the parts
    pos : array, shape (M, P, 2);  ang : array, shape (M, P)
        the candidate frames' poses in each demonstration (any P, also 0)
    oriented : array, shape (P,), bool
        False for a frame without orientation (only the distance to it counts)
    names : P names of the frames

    Returns
    -------
    list of WorkingPoint, in the order of the path
    """
    out = []
    for label, row in working_rows(data, at_parts):
        xy = data[:, row, 1:3]                                                       # (M, 2)
        spreads = [_spread(xy)]
        for p in range(pos.shape[1]):
            d = xy - pos[:, p]
            if oriented[p]:
                c, s = np.cos(ang[:, p]), np.sin(ang[:, p])
                local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
                spreads.append(_spread(local))
            else:
                r = np.linalg.norm(d, axis=1)
                spreads.append(float(np.abs(r - r.mean()).max()))
        best = int(np.argmin(spreads))
        if spreads[best] > tolerance:
            out.append(WorkingPoint(label, row, xy, "the robot base" if best == 0 else names[best - 1],
                                    spreads[best]))
    return out


def _spread(points: np.ndarray) -> float:
    """Largest distance of points (M, 2) from their mean, metres."""
    return float(np.linalg.norm(points - points.mean(axis=0), axis=1).max())


def seen_near(point: np.ndarray, features_uv: np.ndarray, frame_pos: np.ndarray, outline_pos: np.ndarray,
              to_table, radius: float = 0.03) -> str:
    """What vision saw within ``radius`` of a table point in one demonstration, for a person.

    features_uv : (N, 2) keypoint pixels;  frame_pos : (F, 2) keypoint frames matched in every
    demonstration, outline_pos : (O, 2) outline frames, table metres;  to_table : pixel -> table map
    """
    def near(xy) -> int:
        return int((np.linalg.norm(np.asarray(xy, float).reshape(-1, 2) - point, axis=1) <= radius).sum())

    keypoints = near(to_table(features_uv)) if len(features_uv) else 0
    return (f"{keypoints} keypoints, {near(frame_pos)} of them matched in every demonstration, "
            f"{near(outline_pos)} outlines within {radius * 1e3:.0f} mm")
