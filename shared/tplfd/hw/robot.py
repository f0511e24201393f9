"""The one robot interface: what the robot service drives, whatever robot is behind it.

A ``Robot`` is connected, asked for its state, sent commands and disconnected (lerobot's shape)::

    robot = make_robot(SimUR5Config())        # tplfd.hw.robots: one config class per robot type
    robot.connect()
    try:
        robot.send_command(Execute(plan_trajectory(path, q_start=robot.get_state().q)))
        state = robot.wait_until_idle(timeout=30.0)
    finally:
        robot.disconnect()

:meth:`Robot.send_command` is the only way to move the arm, and it is this base class's: every
command is checked first (:class:`tplfd.hw.safety.SafetyGuard`: trajectories against the measured
state, the limits and the cell's workspace; joint moves along their line; a robot that is busy or
in freedrive refuses motions), then handed to the driver's primitives, which each map to one call
of a real controller (docs/hardware.md: ``ur_rtde`` one to one). A driver implements the abstract
methods and registers its config class (:mod:`tplfd.hw.robots`); it never re-implements the checks.
Each robot runs its own clock: ``RobotState.t`` is the robot's time.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Union

import numpy as np

from tplfd.errors import InputError, TrajectoryError
from tplfd.hw.safety import SafetyGuard
from tplfd.hw.workspace import Workspace
from tplfd.motion.config import MotionConfig
from tplfd.motion.kinematics import HOME_Q, UR5Kinematics, as_configuration
from tplfd.motion.trajectory import Trajectory

MODES = ("idle", "executing", "stopping", "moving", "freedrive")


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """What every robot type's config holds; a type adds its own options (:mod:`tplfd.hw.robots`).

    Parameters
    ----------
    motion : MotionConfig
        The limits, tool, control rate and gripper time.
    workspace : Workspace
        Where the tool point may go (every motion is checked against it).
    home : tuple of 6 float
        rad, the home configuration (elbow up, tool down above the table).

    Raises
    ------
    InputError
        If ``home`` is not 6 finite angles within the joint position limits.
    """

    motion: MotionConfig = dataclasses.field(default_factory=MotionConfig)
    workspace: Workspace = dataclasses.field(default_factory=Workspace)
    home: tuple[float, ...] = tuple(HOME_Q)

    def __post_init__(self) -> None:
        home = as_configuration(self.home, "home")
        limits = self.motion.limits.arrays()
        if np.any(home < limits["position_lower"]) or np.any(home > limits["position_upper"]):
            raise InputError(f"home {self.home} is outside the joint position limits")


@dataclasses.dataclass(frozen=True)
class RobotState:
    """What a robot reports, measured (never a command's claim).

    Parameters
    ----------
    t : float
        s, the robot's own clock.
    q, qd : ndarray, shape (6,)
        Joint positions (rad) and velocities (rad/s).
    tool_position : ndarray, shape (3,)
        m, in the base frame.
    tool_rotation : ndarray, shape (3, 3)
        The tool's orientation in the base frame.
    gripper : float
        0 open .. 1 closed, measured.
    gripper_closed : bool
        The gripper command.
    mode : {"idle", "executing", "stopping", "moving", "freedrive"}
        "executing" a trajectory, "moving" a joint move such as home, "freedrive": the arm is
        free for a person's hand (it refuses motions).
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
        """Whether the mode is anything but idle."""
        return self.mode != "idle"


@dataclasses.dataclass(frozen=True)
class Execute:
    """Follow a trajectory sampled at the robot's control rate, starting where the robot is.

    Parameters
    ----------
    trajectory : Trajectory
        From :func:`tplfd.motion.plan_trajectory`, starting at the robot's configuration.
    """
    trajectory: Trajectory


@dataclasses.dataclass(frozen=True)
class Stop:
    """Decelerate to rest within the jerk limits, from the measured state."""


@dataclasses.dataclass(frozen=True)
class SetGripper:
    """Close or open the gripper.

    Parameters
    ----------
    closed : bool
        True closes it.
    """
    closed: bool


@dataclasses.dataclass(frozen=True)
class MoveTo:
    """A synchronised joint move (a straight line in joint space), rest to rest.

    Parameters
    ----------
    q : tuple of 6 float
        The target configuration, rad.
    """
    q: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class Home:
    """A joint move to the home configuration."""


@dataclasses.dataclass(frozen=True)
class Freedrive:
    """Free the arm for a person's hand, or hold it again; only from rest.

    Parameters
    ----------
    on : bool
        True frees it, False holds it.
    """
    on: bool


Command = Union[Execute, Stop, SetGripper, MoveTo, Home, Freedrive]


class Robot(abc.ABC):
    """A robot behind tplfd: the checked commands here, the driver's primitives below.

    Parameters
    ----------
    config : RobotConfig
        The robot's config (a registered :class:`RobotConfig` subclass).
    """

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.kinematics = UR5Kinematics.from_config(config.motion)
        # its own kinematics: a Pinocchio data is one thread's, and commands come from another
        # thread than the one a driver reads the state on
        self.guard = SafetyGuard(config.motion, config.workspace)
        self.limits = config.motion.limits.arrays()
        self.dt = config.motion.dt

    # -- connection and state (the driver's) ----------------------------------------------------
    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link to the controller and start following its clock."""

    @abc.abstractmethod
    def disconnect(self) -> None:
        """Stop the arm if it moves, close the link."""

    @property
    @abc.abstractmethod
    def is_connected(self) -> bool:
        """Whether :meth:`connect` succeeded and :meth:`disconnect` has not been called."""

    @abc.abstractmethod
    def get_state(self) -> RobotState:
        """The measured state now.

        Returns
        -------
        RobotState
            Joints, tool pose, gripper, mode, the robot's time.
        """

    @abc.abstractmethod
    def is_idle(self) -> bool:
        """Whether the last motion and gripper command are done.

        Returns
        -------
        bool
            Freedrive counts as done.
        """

    @abc.abstractmethod
    def wait_until_idle(self, timeout: float) -> RobotState:
        """Block until the motion and the gripper are done or ``timeout`` s passed.

        Parameters
        ----------
        timeout : float
            s.

        Returns
        -------
        RobotState
            The state then.
        """

    # -- primitives (the driver's; called only after the checks) ------------------------------
    @abc.abstractmethod
    def _servo(self, trajectory: Trajectory) -> None:
        """Start streaming the trajectory's positions, one per control cycle."""

    @abc.abstractmethod
    def _brake(self) -> None:
        """Decelerate to rest within the limits from the measured state."""

    @abc.abstractmethod
    def _move_joints(self, q: np.ndarray) -> None:
        """Start a synchronised joint move (a straight line in joint space) to ``q`` at rest."""

    @abc.abstractmethod
    def _set_gripper(self, closed: bool) -> None: ...

    @abc.abstractmethod
    def _set_freedrive(self, on: bool) -> None: ...

    # -- the one way in: checked, then handed to the primitives ---------------------------------
    def send_command(self, command: Command) -> None:
        """Check ``command`` (:class:`~tplfd.hw.safety.SafetyGuard`), then start it.

        Parameters
        ----------
        command : Execute, Stop, SetGripper, MoveTo, Home or Freedrive
            What to do.

        Raises
        ------
        TrajectoryError
            With the reason, for a command the robot must not follow (not connected, busy, a
            trajectory or move outside the limits or the workspace).
        InputError
            For something that is no command.
        """
        if not self.is_connected:
            raise TrajectoryError(f"rejected {type(command).__name__}: the robot is not connected; "
                                  f"call connect() first")
        if isinstance(command, Stop):
            if self.get_state().mode in ("executing", "stopping", "moving"):
                self._brake()
        elif isinstance(command, SetGripper):
            self._set_gripper(bool(command.closed))
        elif isinstance(command, Freedrive):
            state = self.get_state()
            if command.on and state.mode != "freedrive":
                self._refuse_unless_idle(command, state)
            self._set_freedrive(bool(command.on))
        elif isinstance(command, Execute):
            state = self._refuse_unless_idle(command)
            self.guard.check_trajectory(command.trajectory, state.q, state.qd)
            self._servo(command.trajectory)
        elif isinstance(command, (MoveTo, Home)):
            state = self._refuse_unless_idle(command)
            target = self.config.home if isinstance(command, Home) else command.q
            self._move_joints(self.guard.check_joint_move(state.q, target))
        else:
            raise InputError(f"unknown robot command {command!r}; known: Execute, Stop, "
                             f"SetGripper, MoveTo, Home, Freedrive")

    def _refuse_unless_idle(self, command: Command, state: RobotState | None = None) -> RobotState:
        state = state or self.get_state()
        if state.busy:
            remedy = ("end freedrive first" if state.mode == "freedrive"
                      else "send Stop and wait until idle first")
            raise TrajectoryError(f"rejected {type(command).__name__}: the robot is {state.mode}; "
                                  f"{remedy}")
        return state
