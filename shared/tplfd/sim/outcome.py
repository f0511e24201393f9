"""Where the parts end up: the simulated cell carries a part from grasp to release (issue 11).

Kinematically: when the gripper closes with the tool point within ``GRIP_DISTANCE`` of a part's
grip point, the part is attached to the tool (its pose fixed in the tool's x, y and yaw); where the
gripper opens it is released and lies on the table at the tool's pose composed with that offset.
A gripper that closes far from every part carries nothing. The task's outcome compares the placed
part with its target (the release waypoint of the task: the box, a slot, the hand): the distance
of its centre from the target point and its angle against the target's, up to the part's symmetry
(:func:`tplfd.sim.grip.symmetry_period`; a hand takes it at any angle), and success within
``POSITION_TOLERANCE`` and ``ANGLE_TOLERANCE``.

The tool path is (T, 5) t, x, y, z, g (the tool at the fixed orientation, yaw 0) or (T, 6) with
the yaw last: a reproduced path, or the executed one (the robot's forward kinematics).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError
from tplfd.learn.yaw import equivalent_error
from tplfd.sim.grip import symmetry_period
from tplfd.sim.objects import part
from tplfd.sim.tasks import Task

GRIP_DISTANCE = 0.005            # m: the gripper closes this close to a grip point to hold the part
POSITION_TOLERANCE = 0.003       # m
ANGLE_TOLERANCE = np.radians(3.0)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """The placed part against its target.

    part : the part the task carries;  gripped : whether the gripper held it
    pose, target : (3,) x, y, theta of the part where it ended and of where it should be
    position_error : m;  angle_error : rad (up to the part's symmetry);  success : both within
    the tolerances
    """

    part: str
    gripped: bool
    pose: np.ndarray
    target: np.ndarray
    position_error: float
    angle_error: float
    success: bool

    def to_dict(self) -> dict:
        return {"part": self.part, "gripped": self.gripped, "pose": self.pose.tolist(),
                "target": self.target.tolist(), "position_error": self.position_error,
                "angle_error": self.angle_error, "success": self.success}


def _events(task: Task) -> tuple[int, int] | None:
    """Waypoint indices of the task's first grasp and the release after it, or None."""
    g = [w.g for w in task.waypoints]
    closes = [i for i in range(1, len(g)) if g[i] > g[i - 1]]
    opens = [i for i in range(1, len(g)) if g[i] < g[i - 1] and closes and i > closes[0]]
    return (closes[0], opens[0]) if closes and opens else None


def carried_part(task: Task) -> str | None:
    """The part the task grasps and releases, or None."""
    events = _events(task)
    return None if events is None else task.waypoints[events[0]].frame


def held_yaw_period(task: Task) -> float:
    """The yaw period (rad) of the part the task carries (:func:`tplfd.sim.grip.symmetry_period`:
    the yaw error at its grasp and release is up to it); pi (a parallel gripper) if it carries none."""
    held = carried_part(task)
    return symmetry_period(part(task.kinds[held])) if held else np.pi


def grip_points(task: Task, poses: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every task part's grip point (3,) in the base frame: where the task grasps it, or the middle
    of its height above its centre for a part the task does not grasp."""
    points = {}
    for placement in task.parts:
        x, y, _ = poses[placement.name]
        points[placement.name] = np.array([x, y, 0.5 * part(placement.kind).height])
    for i, waypoint in enumerate(task.waypoints[1:], start=1):
        if waypoint.g > task.waypoints[i - 1].g and waypoint.frame is not None:
            points[waypoint.frame] = waypoint.world(poses)[-1]
    return points


def carry(task: Task, poses: dict[str, np.ndarray], path: np.ndarray) -> tuple[dict[str, np.ndarray], set[str]]:
    """The task parts' poses after the tool has followed ``path`` (module docstring).

    poses : name -> (3,) x, y, theta at the start;  path : (T, 5) or (T, 6), yaw last
    returns : name -> (3,) x, y, theta at the end, and the names of the parts the gripper held
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] not in (5, 6) or not np.all(np.isfinite(path)):
        raise InputError(f"the tool path must be a finite array (T, 5) or (T, 6), got {path.shape}")
    yaw = path[:, 5] if path.shape[1] == 6 else np.zeros(len(path))
    closed = path[:, 4] > 0.5
    now = {name: np.asarray(pose, dtype=float).copy() for name, pose in poses.items()
           if name in {p.name for p in task.parts}}
    held, offset, carried = None, np.zeros(3), set()
    for row in range(1, len(path)):
        tool, turn = path[row, 1:4], yaw[row]
        c, s = np.cos(turn), np.sin(turn)
        if closed[row] and not closed[row - 1] and held is None:
            grips = grip_points(task, now)
            distance = {name: float(np.linalg.norm(point - tool)) for name, point in grips.items()}
            nearest = min(distance, key=distance.get)
            if distance[nearest] <= GRIP_DISTANCE:
                d = now[nearest][:2] - tool[:2]
                held = nearest
                carried.add(nearest)
                offset = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], now[nearest][2] - turn])
        elif not closed[row] and closed[row - 1] and held is not None:
            xy = tool[:2] + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
            now[held] = np.array([*xy, turn + offset[2]])
            held = None
    return now, carried


def executed_path(t, q, g, kinematics) -> np.ndarray:
    """The tool path a joint trajectory executes, for :func:`carry`: the forward kinematics of
    every sample, (N, 6) t, x, y, z, g, yaw (the tool's yaw unwrapped along the samples).

    t : (N,) s;  q : (N, 6) rad;  g : (N,) the gripper command;  kinematics : a
    tplfd.motion.UR5Kinematics (fk, yaw_of)
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 6 or len(q) != len(t) or len(g) != len(t):
        raise InputError(f"a trajectory needs t (N,), q (N, 6) and g (N,), got {len(t)}, {q.shape}, {len(g)}")
    poses = [kinematics.fk(row) for row in q]
    yaw = np.unwrap([kinematics.yaw_of(rotation) for _, rotation in poses])
    return np.column_stack([t, [point for point, _ in poses], g, yaw])


def task_outcome(task: Task, poses: dict[str, np.ndarray], path: np.ndarray) -> Outcome | None:
    """The part the task carries against its target after ``path``, or None for a task that
    carries nothing (no grasp followed by a release)."""
    events = _events(task)
    if events is None:
        return None
    name, release = carried_part(task), task.waypoints[events[1]]
    target_frame = release.frame
    target_xy = release.world(poses)[-1, :2]
    target = np.array([*target_xy, poses[target_frame][2] if target_frame is not None else 0.0])
    placed, carried = carry(task, poses, path)
    final, moved = placed[name], name in carried
    to_hand = target_frame is not None and part(task.kinds[target_frame]).shape == "hand"
    period = 0.0 if to_hand else symmetry_period(part(task.kinds[name]))     # a hand: any angle
    position_error = float(np.linalg.norm(final[:2] - target[:2]))
    angle_error = float(equivalent_error(final[2], target[2], period))
    return Outcome(name, moved, final, target, position_error, angle_error,
                   moved and position_error <= POSITION_TOLERANCE and angle_error <= ANGLE_TOLERANCE)
