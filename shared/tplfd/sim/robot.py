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
from tplfd.hw.safety import SafetyGuard
from tplfd.hw.workspace import Workspace
from tplfd.motion.config import MotionConfig
from tplfd.motion.kinematics import HOME_Q, UR5Kinematics, as_configuration
from tplfd.motion.ruckig_call import calculate
from tplfd.motion.trajectory import Trajectory

ROBOT_TYPES = ("sim",)
# backward differences over q_k, q_k-1, q_k-2, q_k-3, exact for a cubic: q'(t_k) dt, q''(t_k) dt^2
VELOCITY_STENCIL = np.array([11.0, -18.0, 9.0, -2.0]) / 6.0
ACCELERATION_STENCIL = np.array([2.0, -5.0, 4.0, -1.0])


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """The robot: ``type`` "sim" (the simulated UR5; a real driver would add its own type).

    motion : the limits, tool, control rate and gripper time.
    workspace : where the tool point may go (every motion is checked against it).
    home : (6,) rad, the home configuration (elbow up, tool down above the table).
    """

    type: str = "sim"
    motion: MotionConfig = dataclasses.field(default_factory=MotionConfig)
    workspace: Workspace = dataclasses.field(default_factory=Workspace)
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
    The velocity and acceleration it reports are measured (finite differences of its positions
    over the cycle, as encoders give them), never a trajectory's claims; a stop brakes from them.
    Every command is checked by :class:`tplfd.hw.safety.SafetyGuard` before it moves the arm.
    """

    def __init__(self, config: RobotConfig | None = None) -> None:
        self.config = config or RobotConfig()
        motion = self.config.motion
        self.kinematics = UR5Kinematics.from_config(motion)
        self.guard = SafetyGuard(motion, self.config.workspace, self.kinematics)
        self.limits = motion.limits.arrays()
        self.dt = motion.dt
        self.connected = False
        self.t = 0.0
        self.q = np.array(self.config.home, dtype=float)
        self.qd, self.qdd = np.zeros(6), np.zeros(6)   # measured (:meth:`_measure`)
        self._history = np.repeat(self.q[None], len(VELOCITY_STENCIL), axis=0)   # q now, 1, 2, 3 back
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
            self.guard.check_trajectory(command.trajectory, self.q, self.qd)
            self._trajectory, self._index, self.mode = command.trajectory, 0, "executing"
        elif isinstance(command, Stop):
            if self.busy:
                self._start_online(control=ruckig.ControlInterface.Velocity)
                self.mode = "stopping"
        elif isinstance(command, SetGripper):
            self.gripper_closed = bool(command.closed)
        elif isinstance(command, (MoveTo, Home)):
            self._reject_if_busy(command)
            target = self.guard.check_joint_move(
                self.q, self.config.home if isinstance(command, Home) else command.q)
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
        """Advance one control cycle; the robot is idle once a motion is done and at rest."""
        self._require_connected()
        if self.mode == "executing" and self._trajectory is not None:
            self._step_trajectory()
        elif self.mode in ("stopping", "moving") and self._otg is not None:
            self._step_online()
        self._measure()
        if self.busy and self._trajectory is None and self._otg is None and not self.qd.any():
            self.mode = "idle"
        gripper_time = self.config.motion.gripper_time
        travel = self.dt / gripper_time if gripper_time else 1.0
        target = 1.0 if self.gripper_closed else 0.0
        self.gripper += float(np.clip(target - self.gripper, -travel, travel))
        self.t += self.dt

    def _measure(self) -> None:
        """The velocity and acceleration now from the last four positions (backward differences
        exact for cubics, which jerk-limited motion is between its switching times)."""
        self._history = np.vstack([self.q[None], self._history[:-1]])
        if np.all(self._history == self.q):   # still for four positions: at rest, exactly
            self.qd, self.qdd = np.zeros(6), np.zeros(6)
        else:
            self.qd = VELOCITY_STENCIL @ self._history / self.dt
            self.qdd = ACCELERATION_STENCIL @ self._history / self.dt**2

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
        self.gripper_closed = bool(trajectory.g[k] >= 0.5)
        if k == len(trajectory.t) - 1:
            self._trajectory = None   # idle once at rest

    def _start_online(self, control: ruckig.ControlInterface, target: np.ndarray | None = None
                      ) -> None:
        """Set up Ruckig's online loop from the measured state: to rest (velocity interface) or
        to ``target`` at rest (position interface, phase-synchronised: a straight line in joint
        space, the line the guard checked)."""
        inp = ruckig.InputParameter(6)
        inp.control_interface = control
        inp.synchronization = ruckig.Synchronization.Phase
        inp.current_position, inp.current_velocity = list(self.q), list(self.qd)
        acceleration = self.limits["acceleration"]
        inp.current_acceleration = list(np.clip(self.qdd, -acceleration, acceleration))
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
        out.pass_to_input(self._input)
        if result == ruckig.Result.Finished:
            self._otg = None   # idle once at rest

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


def make_robot(config: RobotConfig) -> Robot:
    """The robot of ``config.type``."""
    return SimulatedUR5(config)
