"""Configuration of the motion stage: the UR5's limits, the tool, the control rate.

Defaults come from the UR5 data sheet and the URDF of ``example-robot-data``: joint speed 180 deg/s
on every joint, joint ranges +-360 deg (elbow +-180 deg in the URDF). The data sheet gives no joint
acceleration or jerk; the defaults here (5 rad/s^2, 50 rad/s^3) are conservative values for a
cobot working near people, configurable like everything else.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from tplfd.errors import InputError

TWO_PI = 2.0 * math.pi
N_JOINTS = 6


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


@dataclasses.dataclass(frozen=True)
class LimitsConfig:
    """Joint limits of the UR5, per joint (shoulder pan, shoulder lift, elbow, wrist 1, 2, 3).

    position_lower, position_upper : rad; velocity : rad/s; acceleration : rad/s^2; jerk : rad/s^3.
    """

    position_lower: tuple[float, ...] = (-TWO_PI, -TWO_PI, -math.pi, -TWO_PI, -TWO_PI, -TWO_PI)
    position_upper: tuple[float, ...] = (TWO_PI, TWO_PI, math.pi, TWO_PI, TWO_PI, TWO_PI)
    velocity: tuple[float, ...] = (math.pi,) * N_JOINTS
    acceleration: tuple[float, ...] = (5.0,) * N_JOINTS
    jerk: tuple[float, ...] = (50.0,) * N_JOINTS

    def __post_init__(self) -> None:
        lower = _vector("position_lower", self.position_lower)
        upper = _vector("position_upper", self.position_upper)
        if np.any(lower >= upper):
            raise InputError(f"position_lower {self.position_lower} must be below "
                             f"position_upper {self.position_upper} on every joint")
        for name in ("velocity", "acceleration", "jerk"):
            _positive(name, getattr(self, name))

    def arrays(self) -> dict[str, np.ndarray]:
        """The limits as arrays of shape (6,), keyed by field name."""
        return {field.name: np.asarray(getattr(self, field.name), dtype=float)
                for field in dataclasses.fields(self)}

    def to_json(self) -> dict[str, list[float]]:
        """``{"velocity": [6], "acceleration": [6], "jerk": [6], "position_lower": .., ..}``."""
        return {name: [float(v) for v in array] for name, array in self.arrays().items()}

    @classmethod
    def from_json(cls, obj: dict) -> "LimitsConfig":
        """Inverse of :meth:`to_json`; absent keys keep their defaults."""
        known = {field.name for field in dataclasses.fields(cls)}
        unknown = set(obj) - known
        if unknown:
            raise InputError(f"unknown limit(s) {sorted(unknown)}; known: {sorted(known)}")
        return cls(**{name: tuple(float(v) for v in values) for name, values in obj.items()})


@dataclasses.dataclass(frozen=True)
class MotionConfig:
    """The motion stage: tool, IK, time parametrisation, gripper.

    tool_offset : (3,) m, the tool point in the flange frame ``tool0`` (z out of the flange);
        (0, 0, 0) makes the flange the tool point. The default is a 2-finger gripper's fingertip.
    tool_rpy : (3,) rad, the tool orientation in the robot base frame as roll, pitch, yaw; the
        default points the tool straight down (tool z = -base z).
    rate : Hz, the control rate at which trajectories are sampled.
    path_tolerance : m, the largest allowed distance of the executed tool point from the path.
    gripper_time : s, the gripper's actuation time; the robot stands still for it at each event.
    max_tool_speed : m/s, a cap on the speed along the path.
    stretch_length : m, the path is timed in stretches of about this length, each with limits
        from its own curvature (shorter: tighter limits, more junctions at zero acceleration).
    stretch_speed_spread : a stretch also ends where its knot intervals' speed limits would differ
        by more than this factor, so that a bend slows only itself: 2 halved the durations of the
        simulated tasks' true paths (pick_place 15.8 -> 7.9 s, glue 10.9 -> 4.6 s) against one
        stretch per ``stretch_length``.
    max_joint_step : rad, the largest joint change between two path points before the IK calls it
        a branch flip (a solution that is not continuous along the path).
    min_singular_value : the smallest singular value of the tool Jacobian accepted at a path point.
    """

    limits: LimitsConfig = dataclasses.field(default_factory=LimitsConfig)
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.15)
    tool_rpy: tuple[float, float, float] = (math.pi, 0.0, -math.pi / 2)
    rate: float = 500.0
    path_tolerance: float = 0.002
    gripper_time: float = 0.5
    max_tool_speed: float = 0.5
    stretch_length: float = 0.03
    stretch_speed_spread: float = 2.0
    max_joint_step: float = 0.35
    min_singular_value: float = 0.01

    def __post_init__(self) -> None:
        if not isinstance(self.limits, LimitsConfig):
            raise InputError(f"limits must be a LimitsConfig, got {type(self.limits).__name__}")
        _vector("tool_offset", self.tool_offset, 3)
        _vector("tool_rpy", self.tool_rpy, 3)
        for name in ("rate", "path_tolerance", "max_tool_speed", "stretch_length", "max_joint_step",
                     "min_singular_value"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.gripper_time) and self.gripper_time >= 0):
            raise InputError(f"gripper_time must be >= 0 s, got {self.gripper_time!r}")
        spread = self.stretch_speed_spread
        if not (isinstance(spread, (int, float)) and math.isfinite(spread) and spread > 1):
            raise InputError(f"stretch_speed_spread must be a finite number > 1, got {spread!r}")

    @property
    def dt(self) -> float:
        """The control period in s."""
        return 1.0 / self.rate
