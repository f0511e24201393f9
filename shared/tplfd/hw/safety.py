"""What every robot checks before it moves, whatever drives it (the simulator or a real driver).

A trajectory is accepted only if it is one the arm can follow as given:

- its times are finite, strictly increasing, at the robot's control rate;
- positions, velocities and gripper values are finite, the gripper channel in [0, 1];
- it starts at the robot's measured configuration and velocity and ends at rest;
- its claimed velocities agree with the finite differences of its positions (a trajectory whose
  velocities contradict its positions would make a stop brake from a motion that does not exist);
- positions within the joint ranges, and the finite differences (velocity, acceleration, jerk) as
  well as the claimed velocities, accelerations and jerks within the joint limits: a jump between
  two samples is a velocity far beyond the limit;
- the tool point (forward kinematics, Pinocchio's UR5 model) stays in the cell's workspace.

A joint move (home, a teach-mode move or jog) is checked the same way along its straight line in
joint space, the path of a synchronised joint move (UR's ``moveJ``, Ruckig with phase
synchronisation). Every refusal is a TrajectoryError naming the sample, the joint and the reason.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError, TrajectoryError
from tplfd.hw.workspace import Workspace
from tplfd.motion.config import MotionConfig
from tplfd.motion.kinematics import UR5Kinematics, as_configuration
from tplfd.motion.trajectory import Trajectory

START_TOLERANCE = 1e-3      # rad: how far a trajectory may start from the robot's configuration
VELOCITY_TOLERANCE = 1e-2   # rad/s: claimed velocity against the finite differences, start and end
VELOCITY_SLACK = 1e-6       # relative slack on the velocity limit (rounding)
DERIVATIVE_SLACK = 1e-2     # relative slack on the acceleration and jerk limits (positions
                            # written with 10 digits move a third difference by ~0.1 rad/s^3)
ARTICLE = {"velocity": "a", "acceleration": "an", "jerk": "a"}
JOINT_MOVE_SAMPLES = 64     # points of a joint move's line checked against the workspace


@dataclasses.dataclass(frozen=True)
class SafetyGuard:
    """The checks of one robot: its limits and control rate, its tool's kinematics, the workspace.

    Parameters
    ----------
    motion : MotionConfig
        The robot's limits, control rate and tool.
    workspace : Workspace
        Where the tool point may go.
    kinematics : UR5Kinematics or None
        The forward kinematics of the tool; None: built from ``motion``.
    """

    motion: MotionConfig
    workspace: Workspace
    kinematics: UR5Kinematics | None = None

    def __post_init__(self) -> None:
        if self.kinematics is None:
            object.__setattr__(self, "kinematics", UR5Kinematics.from_config(self.motion))

    @property
    def limits(self) -> dict[str, np.ndarray]:
        """The joint limits, arrays of shape (6,) by name (:meth:`LimitsConfig.arrays`)."""
        return self.motion.limits.arrays()

    # -- trajectories ---------------------------------------------------------------------------
    def check_trajectory(self, trajectory: Trajectory, q_now, qd_now) -> None:
        """Refuse a trajectory the robot must not follow (the module docstring says what is checked).

        Parameters
        ----------
        trajectory : Trajectory
            The trajectory to follow.
        q_now, qd_now : array_like, shape (6,)
            The robot's measured configuration (rad) and velocity (rad/s).

        Raises
        ------
        TrajectoryError
            Naming the sample, the joint and the reason.
        """
        t, q, qd, g = (np.asarray(v, dtype=float) for v in
                       (trajectory.t, trajectory.q, trajectory.qd, trajectory.g))
        n = len(t)
        if t.ndim != 1 or n < 2 or q.shape != (n, 6) or qd.shape != (n, 6) or g.shape != (n,):
            raise TrajectoryError(f"rejected the trajectory: needs >= 2 samples of t (N,), q and qd "
                                  f"(N, 6), g (N,), got t {t.shape}, q {q.shape}, qd {qd.shape}, "
                                  f"g {g.shape}")
        for name, values in (("t", t), ("q", q), ("qd", qd), ("g", g)):
            bad = np.flatnonzero(~np.isfinite(values.reshape(n, -1)).all(axis=1))
            if len(bad):
                raise TrajectoryError(f"rejected the trajectory: {name} of sample {bad[0]} is not finite")
        self._check_times(t)
        self._check_gripper(g)
        self._check_ends(q, qd, q_now, qd_now)
        self._check_positions(q, "the trajectory")
        limits, dt = self.limits, self.motion.dt
        claimed = [("velocity", qd, VELOCITY_SLACK), ("acceleration", trajectory.qdd, DERIVATIVE_SLACK),
                   ("jerk", trajectory.jerk, DERIVATIVE_SLACK)]
        for order, (name, _, slack) in enumerate(claimed, start=1):
            if n > order:   # a jump between two samples is a velocity far beyond the limit
                differences = np.abs(np.diff(q, n=order, axis=0)) / dt**order
                self._check_limit(t, differences, limits[name], slack,
                                  f"moves (finite differences) at {ARTICLE[name]} {name} of", name)
        for name, values, slack in claimed:
            self._check_limit(t, np.abs(np.asarray(values, dtype=float)), limits[name], slack,
                              f"claims {ARTICLE[name]} {name} of", name)
        self._check_consistency(t, q, qd)
        self._check_tool_points(self.kinematics.fk_path(q), t, "the trajectory")

    def _check_times(self, t: np.ndarray) -> None:
        steps = np.diff(t)
        bad = np.flatnonzero(steps <= 0)
        if len(bad):
            k = int(bad[0]) + 1
            raise TrajectoryError(f"rejected the trajectory: time of sample {k} ({t[k]:.6f} s) does "
                                  f"not increase after {t[k - 1]:.6f} s")
        dt = self.motion.dt
        if not np.allclose(steps, dt, rtol=1e-6, atol=1e-9):
            raise TrajectoryError(f"rejected the trajectory: it is sampled every {steps.min():.6f}.."
                                  f"{steps.max():.6f} s, the robot runs at {self.motion.rate:g} Hz "
                                  f"({dt:.6f} s)")

    @staticmethod
    def _check_gripper(g: np.ndarray) -> None:
        bad = np.flatnonzero((g < 0.0) | (g > 1.0))
        if len(bad):
            raise TrajectoryError(f"rejected the trajectory: gripper value {g[bad[0]]:g} of sample "
                                  f"{bad[0]} is outside [0, 1] (0 open, 1 closed)")

    @staticmethod
    def _check_ends(q: np.ndarray, qd: np.ndarray, q_now, qd_now) -> None:
        q_now = as_configuration(q_now, "the robot's q")
        qd_now = as_configuration(qd_now, "the robot's qd")
        gap = np.abs(q[0] - q_now)
        if gap.max() > START_TOLERANCE:
            raise TrajectoryError(f"rejected the trajectory: it starts {gap.max():.4f} rad away "
                                  f"from the robot (joint {int(gap.argmax()) + 1}); plan it from the "
                                  f"robot's configuration")
        jump = np.abs(qd[0] - qd_now)
        if jump.max() > VELOCITY_TOLERANCE:
            j = int(jump.argmax())
            raise TrajectoryError(f"rejected the trajectory: it starts at {qd[0, j]:.4f} rad/s on "
                                  f"joint {j + 1}, the robot moves at {qd_now[j]:.4f} rad/s")
        if np.abs(qd[-1]).max() > VELOCITY_TOLERANCE:
            j = int(np.abs(qd[-1]).argmax())
            raise TrajectoryError(f"rejected the trajectory: it does not end at rest (joint {j + 1} "
                                  f"at {qd[-1, j]:.4f} rad/s in its last sample)")

    def _check_consistency(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        """The claimed velocities against the positions: between two samples the mean of the two
        claimed velocities is the finite difference, to O(jerk dt^2)."""
        difference = np.diff(q, axis=0) / self.motion.dt
        mean_claimed = (qd[1:] + qd[:-1]) / 2
        error = np.abs(mean_claimed - difference)
        if error.max() > VELOCITY_TOLERANCE:
            k, j = np.unravel_index(int(np.argmax(error)), error.shape)
            raise TrajectoryError(
                f"rejected the trajectory: its velocities contradict its positions at sample {k} "
                f"(t={t[k]:.3f} s): joint {j + 1} claims {mean_claimed[k, j]:.4f} rad/s, its "
                f"positions move at {difference[k, j]:.4f} rad/s (tolerance {VELOCITY_TOLERANCE} rad/s)")

    @staticmethod
    def _check_limit(t: np.ndarray, values: np.ndarray, limit: np.ndarray, slack: float,
                     verb: str, name: str) -> None:
        excess = values / limit
        if excess.size and excess.max() > 1 + slack:
            k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
            unit = {"velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3"}[name]
            raise TrajectoryError(f"rejected the trajectory: joint {j + 1} {verb} {values[k, j]:.4f} "
                                  f"{unit} at sample {k} (t={t[k]:.3f} s), above its limit "
                                  f"{limit[j]:.4f} {unit}")

    # -- joint moves and positions --------------------------------------------------------------
    def check_joint_move(self, q_from, q_to) -> np.ndarray:
        """Refuse a joint move beyond the joint ranges, or whose tool point leaves the workspace
        along the move's line in joint space.

        Parameters
        ----------
        q_from, q_to : array_like, shape (6,)
            The robot's configuration and the target, rad.

        Returns
        -------
        ndarray, shape (6,)
            ``q_to``, checked.

        Raises
        ------
        TrajectoryError
            Naming the joint, or where along the move the tool point leaves the workspace.
        """
        q_from = as_configuration(q_from, "the robot's q")
        q_to = as_configuration(q_to, "target q")
        self._check_positions(q_to[None], "the target")
        line = q_from + np.linspace(0.0, 1.0, JOINT_MOVE_SAMPLES)[:, None] * (q_to - q_from)
        fraction = np.linspace(0.0, 100.0, JOINT_MOVE_SAMPLES)
        found = self.workspace.first_outside(self.kinematics.fk_path(line))
        if found is not None:
            row, reason = found
            point = self.kinematics.fk_path(line[row:row + 1])[0]
            raise TrajectoryError(f"rejected the move to {np.round(q_to, 4).tolist()}: at "
                                  f"{fraction[row]:.0f} % of it the tool point "
                                  f"{np.round(point, 4).tolist()} {reason}")
        return q_to

    def _check_positions(self, Q: np.ndarray, what: str) -> None:
        limits = self.limits
        low, high = Q < limits["position_lower"], Q > limits["position_upper"]
        if np.any(low | high):
            k, j = np.argwhere(low | high)[0]
            raise TrajectoryError(
                f"rejected {what}: joint {j + 1} at {Q[k, j]:.4f} rad (sample {k}) is outside "
                f"[{limits['position_lower'][j]:.4f}, {limits['position_upper'][j]:.4f}]")

    def _check_tool_points(self, points: np.ndarray, t: np.ndarray, what: str) -> None:
        found = self.workspace.first_outside(points)
        if found is not None:
            row, reason = found
            raise TrajectoryError(f"rejected {what}: at sample {row} (t={t[row]:.3f} s) the tool "
                                  f"point {np.round(points[row], 4).tolist()} {reason}")


def gripper_closed(value: float, what: str) -> bool:
    """Whether a gripper value closes the gripper.

    Parameters
    ----------
    value : float
        0 open .. 1 closed.
    what : str
        The value's name in the error message.

    Returns
    -------
    bool
        ``value >= 0.5``.

    Raises
    ------
    InputError
        If ``value`` lies outside [0, 1] or is not finite.
    """
    if not 0.0 <= value <= 1.0:
        raise InputError(f"{what} must lie in [0, 1] (0 open, 1 closed), got {value}")
    return value >= 0.5


def check_path_in_workspace(points, workspace: Workspace, what: str = "path") -> None:
    """Refuse a Cartesian path whose tool points leave the workspace.

    Parameters
    ----------
    points : array_like, shape (T, 3)
        Tool points in the base frame, m (a path's x, y, z columns).
    workspace : Workspace
        The cell's workspace.
    what : str
        The path's name in the error message.

    Raises
    ------
    TrajectoryError
        Naming the first row outside and why.
    """
    found = workspace.first_outside(points)
    if found is not None:
        row, reason = found
        raise TrajectoryError(f"{what} row {row}: the tool point "
                              f"{np.round(np.asarray(points)[row], 4).tolist()} {reason}")
