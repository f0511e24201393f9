"""The robot types: one config class per type, registered by name; the factory imports a driver
only when a robot of its type is made (a real driver's library need not be installed otherwise).

    config = robot_config({"type": "sim_ur5", "clock": "realtime"}, workspace)   # [robot] of cell.toml
    robot = make_robot(config)

A new driver (e.g. ``ur_rtde``, docs/hardware.md) adds a config class here with
``@register("ur5_rtde", "tplfd.hw.ur_rtde:RTDERobot")`` and its module implementing
:class:`tplfd.hw.robot.Robot`; the robot service does not change.
"""

from __future__ import annotations

import dataclasses

from tplfd.errors import InputError
from tplfd.hw.registry import DeviceTypes, construct
from tplfd.hw.robot import Robot, RobotConfig
from tplfd.hw.workspace import Workspace

_TYPES = DeviceTypes("robot")
register = _TYPES.register                  # @register(name, "module:Class") on a config class
CLOCKS = ("stepped", "realtime")


def robot_types() -> list[str]:
    """The registered robot type names.

    Returns
    -------
    list of str
        Sorted.
    """
    return _TYPES.names()


def type_name(config: RobotConfig) -> str:
    """The registered name of ``config``'s robot type."""
    return _TYPES.name_of(config)


@register("sim_ur5", "tplfd.sim.robot:SimulatedUR5")
@dataclasses.dataclass(frozen=True)
class SimUR5Config(RobotConfig):
    """The simulated UR5 (:class:`tplfd.sim.robot.SimulatedUR5`).

    Parameters
    ----------
    motion, workspace, home
        As in :class:`~tplfd.hw.robot.RobotConfig`.
    clock : {"stepped", "realtime"}
        "stepped": time moves only by ``step()`` and ``wait_until_idle`` (tests, benchmarks);
        "realtime": its own thread steps it at the control rate with the wall clock, as a
        controller runs (the robot service).
    tick_s : float
        s in (0, 10], how often the realtime clock catches up (each time by whole control cycles).
    max_catch_up_s : float
        s in (0, 10], at most this much simulated time per tick after a stall (then the simulated
        time does not run after the wall clock).
    move_time_scale : int
        In [1, 100]: control cycles simulated per cycle of the realtime clock while the arm makes
        a joint move (teach mode's move_to and jog, home) or the gripper moves outside a
        trajectory. What teach mode records does not depend on it (the path is interpolated from
        the saved way points at the pace of "end"); a trajectory and a stop always run in real
        time. 1: every motion in real time.

    Raises
    ------
    InputError
        Naming the field, if one is out of range.
    """

    clock: str = "stepped"
    tick_s: float = 0.01
    max_catch_up_s: float = 0.5
    move_time_scale: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.clock not in CLOCKS:
            raise InputError(f"robot clock {self.clock!r} is unknown; known: {CLOCKS}")
        for name in ("tick_s", "max_catch_up_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 10:
                raise InputError(f"robot {name} must be a number in (0, 10] s, got {value!r}")
        scale = self.move_time_scale
        if isinstance(scale, bool) or not isinstance(scale, int) or not 1 <= scale <= 100:
            raise InputError(f"robot move_time_scale must be a whole number in [1, 100], got {scale!r}")


def robot_config(table: dict | None, workspace: Workspace | None = None,
                 where: str = "[robot]") -> RobotConfig:
    """The config of a ``[robot]`` table.

    Parameters
    ----------
    table : dict or None
        ``type`` (default "sim_ur5") and that type's options (``home`` and the type's own fields).
    workspace : Workspace or None
        The cell's workspace; None: ``Workspace()``.
    where : str
        The table's name in error messages.

    Returns
    -------
    RobotConfig
        An instance of the type's registered config class.

    Raises
    ------
    InputError
        Naming ``where``, for an unknown type or option or a bad value.
    """
    table = dict(table or {})
    name = table.pop("type", "sim_ur5")
    cls = _TYPES.config_class(name, set(table), where, hidden={"motion", "workspace"})
    if isinstance(table.get("home"), list):
        table["home"] = tuple(table["home"])
    return construct(cls, {"workspace": workspace or Workspace(), **table}, where)


def make_robot(config: RobotConfig) -> Robot:
    """The robot of ``config``'s type; its driver module is imported here, not before.

    Parameters
    ----------
    config : RobotConfig
        An instance of a registered config class.

    Returns
    -------
    Robot
        Not yet connected.

    Raises
    ------
    InputError
        If the config's class is not a registered type.
    """
    return _TYPES.make(config)
