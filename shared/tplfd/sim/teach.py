"""Teach mode (section 3.2): move the arm, save waypoints, get the demonstrated path.

The paper teaches kinaesthetically, by dragging the real arm; here the arm is jogged joint by
joint or sent to tool points, and each saved waypoint keeps the tool point and the gripper::

    teacher = Teacher(robot, robot.kinematics)   # any connected Robot and its tool's kinematics
    teacher.move_tool_to((0.5, 0.0, 0.2)); teacher.save()
    teacher.move_tool_to((0.5, 0.0, 0.02)); teacher.set_gripper(True); teacher.save()
    path = teacher.path(speed=0.1)           # (T, 5): t, x, y, z, g

A move to a tool point with a yaw (``move_tool_to(point, yaw)``, rad about the vertical) turns the
tool too, and the path of a demonstration taught so carries the tool's yaw at every saved waypoint
(read back from the arm), interpolated like the points: (T, 6) with the yaw last.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from tplfd import limits
from tplfd.errors import InputError, TrajectoryError
from tplfd.motion.kinematics import UR5Kinematics, as_configuration, as_points
from tplfd.hw.robot import MoveTo, Robot, SetGripper

MOVE_TIMEOUT = 60.0   # s for one jog, move or gripper change


class Teacher:
    """Jog a robot, save waypoints (tool point + gripper) and interpolate them into a path.

    robot : a connected ``Robot``.
    kinematics : the kinematics of its tool, for the IK of ``move_tool_to``.
    """

    def __init__(self, robot: Robot, kinematics: UR5Kinematics) -> None:
        self.robot = robot
        self.kinematics = kinematics
        self.waypoints: list[tuple[np.ndarray, float]] = []
        self.yaws: list[float] = []          # the tool's yaw at each saved waypoint, rad
        self.with_yaw = False                # a move_to gave a yaw: the path carries it

    def _wait(self, what: str) -> None:
        state = self.robot.wait_until_idle(MOVE_TIMEOUT)
        if state.busy:
            raise TrajectoryError(f"the robot did not finish {what} within {MOVE_TIMEOUT} s")

    def start_jog(self, dq) -> None:
        """Start moving the joints by ``dq`` (6,) rad; returns at once (the robot is "moving")."""
        q = self.robot.get_state().q + as_configuration(dq, "dq")
        self.robot.send_command(MoveTo(tuple(q)))

    def start_move_tool_to(self, point, yaw: float | None = None) -> None:
        """Start moving the tool point to ``point`` (3,) m in the tool orientation, turned by
        ``yaw`` (rad about the vertical) if given; returns at once.

        Raises TrajectoryError if the point or the move leaves the robot's workspace,
        UnreachableError if the IK has no solution there.
        """
        point = as_points(np.reshape(point, (1, -1)), "point")[0]
        found = self.robot.config.workspace.first_outside(point[None])
        if found is not None:
            raise TrajectoryError(f"rejected move_to {np.round(point, 4).tolist()}: the point {found[1]}")
        q = self.kinematics.ik(point, self.robot.get_state().q, 0.0 if yaw is None else yaw)
        self.with_yaw = self.with_yaw or yaw is not None
        self.robot.send_command(MoveTo(tuple(q)))

    def start_gripper(self, closed: bool) -> None:
        """Start closing or opening the gripper; returns at once."""
        self.robot.send_command(SetGripper(closed))

    def jog(self, dq) -> np.ndarray:
        """Move the joints by ``dq`` (6,) rad and wait; returns the new configuration (6,)."""
        self.start_jog(dq)
        self._wait("the jog")
        return self.robot.get_state().q

    def move_tool_to(self, point, yaw: float | None = None) -> np.ndarray:
        """Move the tool point to ``point`` (3,) m (turned by ``yaw``) and wait (see
        :meth:`start_move_tool_to`); returns q (6,)."""
        self.start_move_tool_to(point, yaw)
        self._wait(f"the move to {np.round(np.asarray(point, dtype=float), 4).tolist()}")
        return self.robot.get_state().q

    def set_gripper(self, closed: bool) -> None:
        """Close or open the gripper and wait until it has."""
        self.start_gripper(closed)
        self._wait("the gripper")

    def save(self) -> int:
        """Save the current tool point and gripper command as a waypoint; returns its index."""
        state = self.robot.get_state()
        self.waypoints.append((state.tool_position.copy(), float(state.gripper_closed)))
        self.yaws.append(self.kinematics.yaw_of(self.kinematics.fk(state.q)[1]))
        return len(self.waypoints) - 1

    def path(self, speed: float = 0.1, rate: float = 50.0, pause: float = 0.5) -> np.ndarray:
        """The saved waypoints as a path (T, 5) with columns t, x, y, z, g, or (T, 6) with the
        tool's yaw last (unwrapped) when a move_to gave a yaw.

        The tool moves at about ``speed`` m/s between waypoints (``pause`` s between two at the
        same point), on a shape-preserving cubic (PCHIP: no overshoot below a waypoint near the
        table); sampled at ``rate`` Hz plus every waypoint's time. g switches at the waypoint
        where it was saved with the new value.
        """
        if len(self.waypoints) < 2:
            raise InputError(f"a path needs at least 2 saved waypoints, got {len(self.waypoints)}")
        for name, value in (("speed", speed), ("rate", rate), ("pause", pause)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0, got {value!r}")
        points = as_points([p for p, _ in self.waypoints], "waypoints")
        gripper = np.array([g for _, g in self.waypoints])
        gaps = np.maximum(np.linalg.norm(np.diff(points, axis=0), axis=1) / speed, pause)
        times = np.concatenate([[0.0], np.cumsum(gaps)])
        limits.check_count(f"a path of {times[-1]:.4g} s at {rate:g} Hz", int(times[-1] * rate) + len(times),
                           limits.MAX_PATH_POINTS, "points")
        t = np.union1d(np.arange(0.0, times[-1], 1.0 / rate), times)
        xyz = PchipInterpolator(times, points, axis=0)(t)
        g = gripper[np.searchsorted(times, t, side="right") - 1]
        if not self.with_yaw:
            return np.column_stack([t, xyz, g])
        yaw = PchipInterpolator(times, np.unwrap(self.yaws))(t)
        return np.column_stack([t, xyz, g, yaw])
