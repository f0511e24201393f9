"""Configuration of the motion stage: the UR5's limits, the tool, the control rate.

The limits' defaults and where each comes from (the UR5 data sheet, URScript's defaults, the jerk
chosen against the controller's servo period, with its measured cost): docs/motion.md, "Limits".
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from tplfd.errors import InputError

TWO_PI = 2.0 * math.pi
N_JOINTS = 6
JOINT_LIMITS = ("velocity", "acceleration", "jerk")


def _vector(name: str, value, length: int = N_JOINTS) -> np.ndarray:
    """``value`` as a finite float array of ``length`` entries, or an InputError naming ``name``."""
    array = np.asarray(value, dtype=float)
    if array.shape != (length,):
        raise InputError(f"{name} needs {length} values, got shape {array.shape}: {value!r}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be finite, got {value!r}")
    return array


def _positive(name: str, value) -> np.ndarray:
    array = _vector(name, value)
    if np.any(array <= 0):
        raise InputError(f"{name} must be > 0 on every joint, got {value!r}")
    return array


def _positive_number(name: str, value) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")


@dataclasses.dataclass(frozen=True)
class LimitsConfig:
    """Limits of the UR5, per joint (shoulder pan, shoulder lift, elbow, wrist 1, 2, 3), and the
    tool's speed.

    Parameters
    ----------
    position_lower, position_upper : tuple of 6 float
        Joint ranges, rad; lower below upper on every joint.
    velocity : tuple of 6 float
        rad/s, > 0.
    acceleration : tuple of 6 float
        rad/s^2, > 0.
    jerk : tuple of 6 float
        rad/s^3, > 0.
    tool_speed : float
        m/s, the cap on the tool point's speed along the path.

    Raises
    ------
    InputError
        Naming the field, if one has not 6 finite values, is not positive or the range is empty.
    """

    position_lower: tuple[float, ...] = (-TWO_PI, -TWO_PI, -math.pi, -TWO_PI, -TWO_PI, -TWO_PI)
    position_upper: tuple[float, ...] = (TWO_PI, TWO_PI, math.pi, TWO_PI, TWO_PI, TWO_PI)
    velocity: tuple[float, ...] = (math.pi,) * N_JOINTS
    acceleration: tuple[float, ...] = (1.4,) * N_JOINTS
    jerk: tuple[float, ...] = (50.0,) * N_JOINTS
    tool_speed: float = 0.5

    def __post_init__(self) -> None:
        lower = _vector("position_lower", self.position_lower)
        upper = _vector("position_upper", self.position_upper)
        if np.any(lower >= upper):
            raise InputError(f"position_lower {self.position_lower} must be below "
                             f"position_upper {self.position_upper} on every joint")
        for name in JOINT_LIMITS:
            _positive(name, getattr(self, name))
        _positive_number("tool_speed", self.tool_speed)

    def arrays(self) -> dict[str, np.ndarray]:
        """The joint limits as arrays.

        Returns
        -------
        dict of str to ndarray, shape (6,)
            position_lower, position_upper, velocity, acceleration, jerk (not the tool speed).
        """
        return {name: np.asarray(getattr(self, name), dtype=float)
                for name in ("position_lower", "position_upper", *JOINT_LIMITS)}

    def to_json(self) -> dict:
        """The limits as JSON types (TRAJ.json's ``limits``).

        Returns
        -------
        dict
            ``{"position_lower": [6], "position_upper": [6], "velocity": [6], "acceleration": [6],
            "jerk": [6], "tool_speed": m/s}``.
        """
        return {**{name: [float(v) for v in array] for name, array in self.arrays().items()},
                "tool_speed": float(self.tool_speed)}

    @classmethod
    def from_json(cls, obj: dict) -> "LimitsConfig":
        """Inverse of :meth:`to_json`; absent keys keep their defaults.

        Parameters
        ----------
        obj : dict
            Some or all of :meth:`to_json`'s keys.

        Returns
        -------
        LimitsConfig

        Raises
        ------
        InputError
            If a key is unknown or a value is out of range.
        """
        known = {field.name for field in dataclasses.fields(cls)}
        unknown = set(obj) - known
        if unknown:
            raise InputError(f"unknown limit(s) {sorted(unknown)}; known: {sorted(known)}")
        return cls(**{name: float(values) if name == "tool_speed" else
                      tuple(float(v) for v in values) for name, values in obj.items()})


@dataclasses.dataclass(frozen=True)
class MotionConfig:
    """The motion stage: tool, IK, time parametrisation, gripper.

    Parameters
    ----------
    limits : LimitsConfig
        The joint and tool-speed limits.
    tool_offset : tuple of 3 float
        m, the tool point in the flange frame ``tool0`` (z out of the flange); (0, 0, 0) makes
        the flange the tool point. The default is a 2-finger gripper's fingertip.
    tool_rpy : tuple of 3 float
        rad, the tool orientation in the robot base frame as roll, pitch, yaw; the default points
        the tool straight down (tool z = -base z).
    rate : float
        Hz, the control rate at which trajectories are sampled.
    path_tolerance : float
        m, the largest allowed distance of the executed tool point from the path.
    gripper_time : float
        s, the gripper's actuation time; the robot stands still for it at each event.
    timing_grid_spacing : float
        m, the largest step of the time-optimal parametrisation's grid along the path (the joint
        path's knots are grid points too).
    max_joint_step : float
        rad, the largest joint change between two path points before the IK calls it a branch
        flip (a solution that is not continuous along the path).
    min_singular_value : float
        The smallest singular value of the tool Jacobian accepted at a path point.

    Raises
    ------
    InputError
        Naming the field, if one is malformed or not positive.
    """

    limits: LimitsConfig = dataclasses.field(default_factory=LimitsConfig)
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.15)
    tool_rpy: tuple[float, float, float] = (math.pi, 0.0, -math.pi / 2)
    rate: float = 500.0
    path_tolerance: float = 0.002
    gripper_time: float = 0.5
    timing_grid_spacing: float = 0.005
    max_joint_step: float = 0.35
    min_singular_value: float = 0.01

    def __post_init__(self) -> None:
        if not isinstance(self.limits, LimitsConfig):
            raise InputError(f"limits must be a LimitsConfig, got {type(self.limits).__name__}")
        _vector("tool_offset", self.tool_offset, 3)
        _vector("tool_rpy", self.tool_rpy, 3)
        for name in ("rate", "path_tolerance", "timing_grid_spacing", "max_joint_step",
                     "min_singular_value"):
            _positive_number(name, getattr(self, name))
        if not (math.isfinite(self.gripper_time) and self.gripper_time >= 0):
            raise InputError(f"gripper_time must be >= 0 s, got {self.gripper_time!r}")

    @property
    def dt(self) -> float:
        """The control period in s."""
        return 1.0 / self.rate
