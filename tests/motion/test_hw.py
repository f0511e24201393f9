"""The hardware layer (tplfd.hw): robot types registered by name with lazy drivers, the cell file's
[robot] and [workspace], the checks every implementation gets from the interface, freedrive."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import pytest

from tplfd.errors import InputError, TrajectoryError
from tplfd.hw import robots
from tplfd.hw.cell import load_robot_config
from tplfd.hw.robot import Execute, Freedrive, Home, MoveTo, Robot, RobotConfig, RobotState, SetGripper, Stop
from tplfd.hw.robots import SimUR5Config, make_robot, robot_config
from tplfd.launch import load_cell_config
from tplfd.motion import plan_trajectory
from tplfd.sim.robot import SimulatedUR5
from tplfd_services.robot import main as robot_service_main

CELL_FILE = pathlib.Path(__file__).resolve().parents[2] / "deploy" / "cell.toml"


class JournalRobot(Robot):
    """A driver that only writes down the primitive calls it gets (as a real driver would send
    them to its controller) and stands still: what reaches a driver through the interface."""

    def __init__(self, config: RobotConfig) -> None:
        super().__init__(config)
        self.calls: list[str] = []
        self.connected = False

    @property
    def is_connected(self) -> bool:
        return self.connected

    def connect(self) -> None:
        self.connected = True

    def disconnect(self) -> None:
        self.connected = False

    def get_state(self) -> RobotState:
        q = np.asarray(self.config.home, dtype=float)
        position, rotation = self.kinematics.fk(q)
        return RobotState(0.0, q, np.zeros(6), position, rotation, 0.0, False, "idle")

    def is_idle(self) -> bool:
        return True

    def wait_until_idle(self, timeout: float) -> RobotState:
        return self.get_state()

    def _servo(self, trajectory) -> None:
        self.calls.append("servo")

    def _brake(self) -> None:
        self.calls.append("brake")

    def _move_joints(self, q) -> None:
        self.calls.append("move")

    def _set_gripper(self, closed: bool) -> None:
        self.calls.append(f"gripper {closed}")

    def _set_freedrive(self, on: bool) -> None:
        self.calls.append(f"freedrive {on}")


@pytest.fixture
def journal_type(monkeypatch):
    """A robot type "journal" registered for the test (the registry restored after it)."""
    monkeypatch.setattr(robots._TYPES, "_types", dict(robots._TYPES._types))   # restored after the test

    @robots.register("journal", f"{__name__}:JournalRobot")
    @dataclasses.dataclass(frozen=True)
    class JournalConfig(RobotConfig):
        pass
    return JournalConfig


def test_a_new_robot_type_gets_the_safety_checks_without_writing_any(journal_type, path):
    robot = make_robot(robot_config({"type": "journal"}))
    assert isinstance(robot, JournalRobot)
    robot.connect()
    home = robot.get_state()
    start = np.array([[0.0, *home.tool_position, 0.0], [1.0, *(home.tool_position + [0.05, 0, -0.05]), 0.0]])
    good = plan_trajectory(start, q_start=home.q, kinematics=robot.kinematics)
    robot.send_command(Execute(good))
    squeezing = dataclasses.replace(good, g=np.where(good.t > good.t[-1] / 2, 7.5, 0.0))
    with pytest.raises(TrajectoryError, match=r"gripper value 7.5"):
        robot.send_command(Execute(squeezing))
    with pytest.raises(TrajectoryError, match="below the table plane"):
        robot.send_command(MoveTo(tuple(home.q + [0.0, 0.9, 0.0, 0.0, 0.0, 0.0])))
    robot.send_command(Home())
    robot.send_command(SetGripper(True))
    assert robot.calls == ["servo", "move", "gripper True"]      # nothing unsafe reached it


def test_drivers_are_imported_only_when_a_robot_is_made(monkeypatch):
    monkeypatch.setattr(robots._TYPES, "_types", dict(robots._TYPES._types))   # restored after the test

    @robots.register("absent_driver", "tplfd_no_such_driver.robot:Driver")
    @dataclasses.dataclass(frozen=True)
    class AbsentConfig(RobotConfig):
        pass
    config = robot_config({"type": "absent_driver"})      # the config alone needs no driver
    assert isinstance(config, AbsentConfig)
    with pytest.raises(ModuleNotFoundError, match="tplfd_no_such_driver"):
        make_robot(config)


def test_robot_tables_of_a_cell_file_and_their_errors(tmp_path):
    config = load_robot_config(CELL_FILE)
    assert isinstance(config, SimUR5Config) and config.clock == "realtime"
    assert config.workspace.table_z == 0.0
    cell = tmp_path / "cell.toml"
    cell.write_text('[robot]\ntype = "sim_ur5"\nclock = "stepped"\nhome = [0, -1.5, 1.5, -1.5, -1.5, 0]\n'
                    '[workspace]\ntable_z = -0.01\n')
    config = load_robot_config(cell)
    assert config.home == (0, -1.5, 1.5, -1.5, -1.5, 0) and config.workspace.table_z == -0.01
    for text, problem in [('[robot]\ntype = "ur10"\n', r"robot type 'ur10' is unknown; known: \['sim_ur5'\]"),
                          ('[robot]\nspeed = 2\n', r"unknown option\(s\) \['speed'\] of robot type 'sim_ur5'"),
                          ('[robot]\nclock = "wall"\n', "robot clock 'wall' is unknown"),
                          ('robot = 3\n', r"\[robot\] must be a table")]:
        cell.write_text(text)
        with pytest.raises(InputError, match=problem):
            load_robot_config(cell)
    with pytest.raises(InputError, match="clock must be 'realtime'"):
        robot_service_main(None, SimUR5Config(clock="stepped"))


def test_the_launcher_hands_the_cell_file_to_the_services_that_read_it():
    cell = load_cell_config(CELL_FILE)
    for name in ("robot", "planner"):
        command = cell.service(name).command(cell.bus)
        assert command[command.index("--cell-config") + 1] == str(CELL_FILE.resolve())
    assert "--cell-config" not in cell.service("vision").command(cell.bus)


def test_in_freedrive_the_arm_refuses_motions_until_it_is_held_again():
    robot = SimulatedUR5()
    robot.connect()
    robot.send_command(Freedrive(True))
    assert robot.get_state().mode == "freedrive" and robot.is_idle()
    with pytest.raises(TrajectoryError, match="the robot is freedrive; end freedrive first"):
        robot.send_command(Home())
    robot.send_command(SetGripper(True))                  # the gripper still works
    robot.send_command(Stop())                            # and a stop does nothing harmful
    robot.wait_until_idle(timeout=2.0)
    robot.send_command(Freedrive(False))
    robot.send_command(MoveTo(tuple(robot.kinematics.ik(robot.get_state().tool_position + [0.03, 0, 0]))))
    assert robot.wait_until_idle(timeout=5.0).mode == "idle"
    robot.send_command(Execute(plan_trajectory(
        np.array([[0.0, *robot.get_state().tool_position, 1.0],
                  [1.0, *(robot.get_state().tool_position + [0, 0.05, 0]), 1.0]]),
        q_start=robot.get_state().q, kinematics=robot.kinematics)))
    with pytest.raises(TrajectoryError, match="the robot is executing"):
        robot.send_command(Freedrive(True))
