"""Temporal alignment of demonstrations on their key events (landmark registration).

TP-GMM regresses on time (section 3.5), so a grasp that happens at 40 % of one demonstration and
at 48 % of another is blurred into a wide Gaussian exactly where the path must be precise. A
person's demonstrations differ in pace from segment to segment (a longer reach takes longer), so a
global rescaling of time is not enough. Here each demonstration's time is warped piecewise
linearly so that its key events fall on the demonstrations' mean event times:

- the key events are the gripper switches (g crossing 0.5) and the instants the tool point crosses
  ``work_height`` above the table (arriving at and leaving the parts), in time order;
- when the demonstrations do not all show the same sequence of events, only the gripper switches
  are used, and failing that only the start and the end (a plain rescaling of time).

The result is M paths of T samples on one canonical time axis; t = canonical phase * mean duration.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tplfd.errors import InputError


def key_events(path: np.ndarray, table_z: float, work_height: float) -> tuple[np.ndarray, np.ndarray]:
    """Phases of the gripper switches and of the work-height crossings of one path.

    path : array, shape (T, 5), columns t, x, y, z, g
    returns : (gripper phases (E_g,), height phases (E_h,)), each in (0, 1), increasing
    """
    t = path[:, 0]
    phase = (t - t[0]) / (t[-1] - t[0])
    return (_crossings(phase, path[:, 4] - 0.5),
            _crossings(phase, path[:, 3] - (table_z + work_height)))


def align_demonstrations(paths: Sequence[np.ndarray], n_points: int, table_z: float = 0.0,
                         work_height: float = 0.07) -> tuple[np.ndarray, np.ndarray]:
    """Resample demonstrations on a common time, their key events aligned.

    paths : M arrays, shape (T_m, 5), columns t, x, y, z, g, any lengths, or all (T_m, 6) with
        the tool's yaw last (interpolated like the positions: it is continuous)
    returns : data : array, shape (M, n_points, 5 or 6), t = canonical phase * mean duration;
              landmarks : array, shape (L,), the canonical phases of the aligned events (0 and 1 included)
    """
    if len(paths) < 2:
        raise InputError(f"teach needs at least 2 demonstrations, got {len(paths)}")
    checked = [_check_path(p, m) for m, p in enumerate(paths)]
    widths = {p.shape[1] for p in checked}
    if len(widths) > 1:
        with_yaw = [m + 1 for m, p in enumerate(checked) if p.shape[1] == 6]
        raise InputError(f"demonstrations {with_yaw} carry the tool's yaw and the others do not: "
                         f"all or none must")
    width = widths.pop()
    events = [key_events(p, table_z, work_height) for p in checked]
    per_demo = _common_events(events)
    landmarks_each = np.array([np.r_[0.0, e, 1.0] for e in per_demo])       # (M, L)
    landmarks = landmarks_each.mean(axis=0)
    duration = float(np.mean([p[-1, 0] - p[0, 0] for p in checked]))

    grid = np.linspace(0.0, 1.0, n_points)
    out = np.empty((len(checked), n_points, width))
    for m, path in enumerate(checked):
        own_phase = np.interp(grid, landmarks, landmarks_each[m])           # canonical -> own phase
        tau = (path[:, 0] - path[0, 0]) / (path[-1, 0] - path[0, 0])
        out[m, :, 0] = grid * duration
        for c in range(1, width):
            out[m, :, c] = np.interp(own_phase, tau, path[:, c])
    return out, landmarks


def _common_events(events: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    """The richest event sequence every demonstration shares (see the module docstring)."""
    both = [np.sort(np.r_[g, h]) for g, h in events]
    if len({e.size for e in both}) == 1 and len({g.size for g, _ in events}) == 1:
        return both
    gripper = [g for g, _ in events]
    if len({g.size for g in gripper}) == 1:
        return gripper
    return [np.empty(0) for _ in events]


def _crossings(phase: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """Interpolated phases where ``signal`` changes sign, strictly inside (0, 1)."""
    s = np.sign(signal)
    s[s == 0] = 1
    idx = np.flatnonzero(s[1:] != s[:-1])
    frac = signal[idx] / (signal[idx] - signal[idx + 1])
    at = phase[idx] + frac * (phase[idx + 1] - phase[idx])
    return at[(at > 0) & (at < 1)]


def _check_path(path, m: int) -> np.ndarray:
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] not in (5, 6) or len(path) < 2:
        raise InputError(f"demonstration {m + 1}: path must have shape (T>=2, 5) or (T>=2, 6) "
                         f"with the yaw last, got {path.shape}")
    if not np.all(np.isfinite(path)):
        raise InputError(f"demonstration {m + 1}: path holds NaN or infinite values")
    if not np.all(np.diff(path[:, 0]) > 0):
        raise InputError(f"demonstration {m + 1}: time must increase strictly")
    return path


def where_the_path_matters(data: np.ndarray, table_z: float, work_height: float, window: int = 4) -> np.ndarray:
    """The points of aligned demonstrations where the tool works: within ``work_height`` of the
    table (grasp, place, glue line) or within ``window`` samples of a gripper switch (a release in
    the air, at a hand).

    data : array, shape (M, T, 5), columns t, x, y, z, g
    returns : array of bool, shape (M, T)
    """
    near_table = data[:, :, 3] - table_z < work_height
    closed = data[:, :, 4] > 0.5
    switch = np.zeros_like(closed)
    switch[:, 1:] = closed[:, 1:] != closed[:, :-1]
    kernel = np.ones(2 * window + 1)
    near_switch = np.array([np.convolve(row, kernel, mode="same") > 0 for row in switch.astype(float)])
    return near_table | near_switch
