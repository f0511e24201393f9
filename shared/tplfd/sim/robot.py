"""The robot interface and the simulated UR5 that implements it.

A ``Robot`` is connected, asked for its state, sent commands and disconnected, inside
``try/finally``::

    robot = SimulatedUR5(RobotConfig())
    robot.connect()
    try:
        robot.send_command(Execute(plan_trajectory(path, q_start=robot.get_state().q)))
        state = robot.wait_until_idle(timeout=30.0)
    finally:
        robot.disconnect()

The simulator runs in simulated time: ``step()`` advances one control cycle, ``wait_until_idle``
steps until the motion and the gripper are done. A real driver (e.g. RTDE with ``ur_rtde``)
implements the same five methods in real time, so the planner never knows which one it drives.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol, Union, runtime_checkable

import numpy as np
import ruckig

from tplfd.errors import InputError, TplfdError, TrajectoryError
from tplfd.motion.config import MotionConfig
from tplfd.motion.kinematics import HOME_Q, UR5Kinematics, as_configuration
from tplfd.motion.ruckig_call import calculate
from tplfd.motion.trajectory import Trajectory

ROBOT_TYPES = ("sim",)
START_TOLERANCE = 1e-3   # rad: how far a trajectory may start from the robot's configuration
LIMIT_SLACK = 1e-6       # relative slack on the velocity limit for rounding


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """The robot: ``type`` "sim" (the simulated UR5; a real driver would add its own type).

    motion : the limits, tool, control rate and gripper time.
    home : (6,) rad, the home configuration (elbow up, tool down above the table).
    """

    type: str = "sim"
    motion: MotionConfig = dataclasses.field(default_factory=MotionConfig)
    home: tuple[float, ...] = tuple(HOME_Q)

    def __post_init__(self) -> None:
        if self.type not in ROBOT_TYPES:
            raise InputError(f"robot type {self.type!r} is unknown; known: {ROBOT_TYPES}")
        home = as_configuration(self.home, "home")
        limits = self.motion.limits.arrays()
        if np.any(home < limits["position_lower"]) or np.any(home > limits["position_upper"]):
            raise InputError(f"home {self.home} is outside the joint position limits")


@dataclasses.dataclass(frozen=True)
class RobotState:
    """What a robot reports every control cycle.

    t : s since connect; q, qd : (6,) rad, rad/s; tool_position : (3,) m in the base frame;
    tool_rotation : (3, 3); gripper : 0 open .. 1 closed (measured); gripper_closed : the command;
    mode : "idle", "executing", "stopping" or "moving" (a joint move such as home).
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tool_position: np.ndarray
    tool_rotation: np.ndarray
    gripper: float
    gripper_closed: bool
    mode: str

    @property
    def busy(self) -> bool:
        return self.mode != "idle"


@dataclasses.dataclass(frozen=True)
class Execute:
    """Follow a trajectory sampled at the robot's control rate, starting where the robot is."""
    trajectory: Trajectory


@dataclasses.dataclass(frozen=True)
class Stop:
    """Decelerate to rest within the jerk limits, from whatever the robot is doing."""


@dataclasses.dataclass(frozen=True)
class SetGripper:
    """Close (True) or open (False) the gripper."""
    closed: bool


@dataclasses.dataclass(frozen=True)
class MoveTo:
    """A jerk-limited joint move to ``q`` (6,), at rest at both ends."""
    q: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class Home:
    """A joint move to the home configuration."""


Command = Union[Execute, Stop, SetGripper, MoveTo, Home]


@runtime_checkable
class Robot(Protocol):
    """The one robot interface: the simulated UR5 now, a real UR5 driver later."""

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def get_state(self) -> RobotState: ...

    def send_command(self, command: Command) -> None:
        """Start a command; raises TrajectoryError (with the reason) for one the robot rejects."""

    def wait_until_idle(self, timeout: float) -> RobotState:
        """Block until the motion and the gripper are done or ``timeout`` s passed."""


class SimulatedUR5:
    """A UR5 in simulated time: a position servo at the control rate, like ``servoj``.

    Each cycle the joints move to the commanded set-point with the velocity clipped to the
    limits, and the positions clipped to the joint range; the tool pose is forward kinematics.
    """

    def __init__(self, config: RobotConfig | None = None) -> None:
        self.config = config or RobotConfig()
        motion = self.config.motion
        self.kinematics = UR5Kinematics.from_config(motion)
        self.limits = motion.limits.arrays()
        self.dt = motion.dt
        self.connected = False
        self.t = 0.0
        self.q = np.array(self.config.home, dtype=float)
        self.qd = np.zeros(6)
        self.qdd = np.zeros(6)
        self.gripper = 0.0
        self.gripper_closed = False
        self.mode = "idle"
        self._trajectory: Trajectory | None = None
        self._index = 0
        self._otg: ruckig.Ruckig | None = None
        self._input: ruckig.InputParameter | None = None
        self._output = ruckig.OutputParameter(6)

    # -- the Robot interface --------------------------------------------------------------------

    def connect(self) -> None:
        self.connected = True

    def disconnect(self) -> None:
        self.connected = False

    def get_state(self) -> RobotState:
        position, rotation = self.kinematics.fk(self.q)
        return RobotState(self.t, self.q.copy(), self.qd.copy(), position, rotation,
                          self.gripper, self.gripper_closed, self.mode)

    def send_command(self, command: Command) -> None:
        self._require_connected()
        if isinstance(command, Execute):
            self._reject_if_busy(command)
            self._check_trajectory(command.trajectory)
            self._trajectory, self._index, self.mode = command.trajectory, 0, "executing"
        elif isinstance(command, Stop):
            if self.busy:
                self._start_online(control=ruckig.ControlInterface.Velocity)
                self.mode = "stopping"
        elif isinstance(command, SetGripper):
            self.gripper_closed = bool(command.closed)
        elif isinstance(command, (MoveTo, Home)):
            self._reject_if_busy(command)
            target = self._check_target(self.config.home if isinstance(command, Home)
                                        else command.q)
            self._start_online(control=ruckig.ControlInterface.Position, target=target)
            self.mode = "moving"
        else:
            raise InputError(f"unknown robot command {command!r}; known: Execute, Stop, "
                             f"SetGripper, MoveTo, Home")

    def wait_until_idle(self, timeout: float) -> RobotState:
        self._require_connected()
        for _ in range(int(math.ceil(timeout / self.dt))):
            if not self.busy and self._gripper_settled():
                break
            self.step()
        return self.get_state()

    # -- simulation -----------------------------------------------------------------------------

    @property
    def busy(self) -> bool:
        return self.mode != "idle"

    def step(self) -> None:
        """Advance one control cycle."""
        self._require_connected()
        if self.mode == "executing":
            self._step_trajectory()
        elif self.mode in ("stopping", "moving"):
            self._step_online()
        gripper_time = self.config.motion.gripper_time
        travel = self.dt / gripper_time if gripper_time else 1.0
        target = 1.0 if self.gripper_closed else 0.0
        self.gripper += float(np.clip(target - self.gripper, -travel, travel))
        self.t += self.dt

    def _servo(self, q_set: np.ndarray) -> None:
        """Move towards the set-point within the velocity and position limits."""
        velocity = np.clip((q_set - self.q) / self.dt, -self.limits["velocity"],
                           self.limits["velocity"])
        self.q = np.clip(self.q + velocity * self.dt, self.limits["position_lower"],
                         self.limits["position_upper"])

    def _step_trajectory(self) -> None:
        trajectory = self._trajectory
        self._index += 1
        k = self._index
        self._servo(trajectory.q[k])
        self.qd, self.qdd = trajectory.qd[k], trajectory.qdd[k]
        self.gripper_closed = bool(trajectory.g[k] >= 0.5)
        if k == len(trajectory.t) - 1:
            self.mode, self._trajectory = "idle", None

    def _start_online(self, control: ruckig.ControlInterface, target: np.ndarray | None = None
                      ) -> None:
        """Set up Ruckig's online loop from the current state: to rest (velocity interface) or
        to ``target`` at rest (position interface)."""
        inp = ruckig.InputParameter(6)
        inp.control_interface = control
        inp.current_position, inp.current_velocity = list(self.q), list(self.qd)
        inp.current_acceleration = list(self.qdd)
        inp.target_velocity, inp.target_acceleration = [0.0] * 6, [0.0] * 6
        if target is not None:
            inp.target_position = list(target)
        inp.max_velocity = list(self.limits["velocity"])
        inp.max_acceleration = list(self.limits["acceleration"])
        inp.max_jerk = list(self.limits["jerk"])
        calculate(inp)  # checks the input and moves it off Ruckig's profile-type boundaries
        self._otg, self._input, self._trajectory = ruckig.Ruckig(6, self.dt), inp, None

    def _step_online(self) -> None:
        result = self._otg.update(self._input, self._output)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            mode, self.mode = self.mode, "idle"
            raise TrajectoryError(f"Ruckig failed while {mode}: {result}")
        out = self._output
        self._servo(np.asarray(out.new_position))
        self.qd, self.qdd = np.asarray(out.new_velocity), np.asarray(out.new_acceleration)
        out.pass_to_input(self._input)
        if result == ruckig.Result.Finished:
            self.mode, self._otg = "idle", None
            self.qd, self.qdd = np.zeros(6), np.zeros(6)

    # -- checks ---------------------------------------------------------------------------------

    def _gripper_settled(self) -> bool:
        return self.gripper == (1.0 if self.gripper_closed else 0.0)

    def _require_connected(self) -> None:
        if not self.connected:
            raise TplfdError("the simulated UR5 is not connected: call connect() first")

    def _reject_if_busy(self, command: Command) -> None:
        if self.busy:
            raise TrajectoryError(f"rejected {type(command).__name__}: the robot is {self.mode}; "
                                  f"send Stop and wait until idle first")

    def _check_target(self, q) -> np.ndarray:
        q = as_configuration(q, "target q")
        self._check_positions(q[None], "the target")
        return q

    def _check_positions(self, Q: np.ndarray, what: str) -> None:
        low = Q < self.limits["position_lower"]
        high = Q > self.limits["position_upper"]
        if np.any(low | high):
            k, j = np.argwhere(low | high)[0]
            raise TrajectoryError(
                f"rejected {what}: joint {j + 1} at {Q[k, j]:.4f} rad (sample {k}) is outside "
                f"[{self.limits['position_lower'][j]:.4f}, {self.limits['position_upper'][j]:.4f}]")

    def _check_trajectory(self, trajectory: Trajectory) -> None:
        """Reject a trajectory at another rate, away from the robot, or breaking its limits."""
        t, q = np.asarray(trajectory.t, dtype=float), np.asarray(trajectory.q, dtype=float)
        if len(t) < 2 or q.shape != (len(t), 6):
            raise TrajectoryError(f"rejected the trajectory: needs >= 2 samples of 6 joints, "
                                  f"got t {t.shape}, q {q.shape}")
        steps = np.diff(t)
        if not np.allclose(steps, self.dt, rtol=1e-6, atol=1e-9):
            raise TrajectoryError(f"rejected the trajectory: it is sampled every "
                                  f"{steps.min():.6f}..{steps.max():.6f} s, the robot runs at "
                                  f"{self.config.motion.rate:g} Hz ({self.dt:.6f} s)")
        gap = np.abs(q[0] - self.q)
        if gap.max() > START_TOLERANCE:
            raise TrajectoryError(f"rejected the trajectory: it starts {gap.max():.4f} rad away "
                                  f"from the robot (joint {int(gap.argmax()) + 1}); plan it from "
                                  f"the robot's configuration")
        self._check_positions(q, "the trajectory")
        velocity = np.abs(np.diff(q, axis=0)) / steps[:, None]
        excess = velocity / self.limits["velocity"]
        if excess.max() > 1 + LIMIT_SLACK:
            k, j = np.unravel_index(np.argmax(excess), excess.shape)
            raise TrajectoryError(f"rejected the trajectory: joint {j + 1} moves at "
                                  f"{velocity[k, j]:.4f} rad/s at t={t[k]:.3f} s, above its "
                                  f"limit {self.limits['velocity'][j]:.4f} rad/s")


def make_robot(config: RobotConfig) -> Robot:
    """The robot of ``config.type``."""
    return SimulatedUR5(config)
