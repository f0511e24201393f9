"""Path and trajectory files.

PATH.csv   header ``t,x,y,z,g`` (read and written by :mod:`tplfd.demos`, the one path-file contract).
TRAJ.csv   header ``t,q1,q2,q3,q4,q5,q6,x,y,z,g`` at the control rate (q in rad, x, y, z the tool
           point by forward kinematics).
TRAJ.json  beside it: ``{"limits": {"velocity": [6], "acceleration": [6], "jerk": [6], ...},
           "duration": s, "lower_bound": s, "max_path_deviation": m, "rate": Hz}``.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from tplfd.errors import InputError
from tplfd.motion.config import LimitsConfig
from tplfd.motion.trajectory import Trajectory

TRAJECTORY_COLUMNS = ("t", "q1", "q2", "q3", "q4", "q5", "q6", "x", "y", "z", "g")


def _read_csv(path: pathlib.Path, columns: tuple[str, ...]) -> np.ndarray:
    """The rows (n, len(columns)) of a CSV file whose header is exactly ``columns``."""
    try:
        with open(path, encoding="utf-8") as file:
            header = [name.strip() for name in file.readline().split(",")]
            if header != list(columns):
                raise InputError(f"{path}: the header must be {','.join(columns)}, "
                                 f"got {','.join(header)}")
            rows = np.loadtxt(file, delimiter=",", ndmin=2)
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror}") from error
    except ValueError as error:
        raise InputError(f"{path}: not a numeric CSV: {error}") from error
    if rows.shape[1] != len(columns):
        raise InputError(f"{path}: rows need {len(columns)} values, got {rows.shape[1]}")
    return rows


def metadata_path(csv_path) -> pathlib.Path:
    """TRAJ.json beside TRAJ.csv."""
    return pathlib.Path(csv_path).with_suffix(".json")


def save_trajectory(trajectory: Trajectory, csv_path) -> tuple[pathlib.Path, pathlib.Path]:
    """Write TRAJ.csv and TRAJ.json beside it (creating the folder).

    Parameters
    ----------
    trajectory : Trajectory
        What is written: t, q, tool, g in the CSV; limits, duration, lower bound, deviation and
        rate in the JSON.
    csv_path : str or pathlib.Path
        TRAJ.csv; the JSON is the same name with ``.json``.

    Returns
    -------
    csv_path, json_path : pathlib.Path
        Both files written.

    Raises
    ------
    InputError
        If a file cannot be written.
    """
    csv_path, json_path = pathlib.Path(csv_path), metadata_path(csv_path)
    table = np.column_stack([trajectory.t, trajectory.q, trajectory.tool, trajectory.g])
    meta = {"limits": trajectory.limits.to_json(), "duration": trajectory.duration,
            "lower_bound": trajectory.lower_bound,
            "max_path_deviation": trajectory.max_deviation, "rate": trajectory.rate}
    try:
        csv_path.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(csv_path, table, delimiter=",", header=",".join(TRAJECTORY_COLUMNS),
                   comments="", fmt="%.10g")
        json_path.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    except OSError as error:
        raise InputError(f"{csv_path}: cannot write: {error.strerror}") from error
    return csv_path, json_path


def load_trajectory(csv_path) -> Trajectory:
    """Read TRAJ.csv and TRAJ.json beside it.

    Parameters
    ----------
    csv_path : str or pathlib.Path
        TRAJ.csv (header ``t,q1,...,q6,x,y,z,g``).

    Returns
    -------
    Trajectory
        The files hold no derivatives: qd, qdd and jerk are finite-difference estimates from q.

    Raises
    ------
    InputError
        If a file is missing, unreadable or malformed, or holds fewer than 2 samples.
    """
    csv_path = pathlib.Path(csv_path)
    table = _read_csv(csv_path, TRAJECTORY_COLUMNS)
    if len(table) < 2:
        raise InputError(f"{csv_path}: a trajectory needs at least 2 samples, got {len(table)}")
    try:
        meta = json.loads(metadata_path(csv_path).read_text(encoding="utf-8"))
        limits = LimitsConfig.from_json(meta["limits"])
        numbers = [float(meta[key]) for key in ("duration", "lower_bound", "max_path_deviation")]
    except OSError as error:
        raise InputError(f"{metadata_path(csv_path)}: cannot read: {error.strerror}") from error
    except (ValueError, KeyError, TypeError) as error:
        raise InputError(f"{metadata_path(csv_path)}: malformed ({error!r})") from error
    t, q = table[:, 0], table[:, 1:7]
    derivatives = [q]
    for _ in range(3):
        derivatives.append(np.gradient(derivatives[-1], t, axis=0))
    return Trajectory(t, q, *derivatives[1:], table[:, 7:10], table[:, 10], limits, *numbers)
