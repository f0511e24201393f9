"""tplfd.hw: the devices of a cell behind one interface each, and what every robot checks.

    from tplfd.hw import Execute, make_robot, robot_config
    robot = make_robot(robot_config({"type": "sim_ur5"}))    # a [robot] table of cell.toml
    robot.connect()
    robot.send_command(Execute(trajectory))                   # TrajectoryError with the reason

:mod:`tplfd.hw.robot` is the robot interface, :mod:`tplfd.hw.robots` the robot types (one config
class each, drivers imported lazily), :mod:`tplfd.hw.safety` the checks every robot applies before
it moves, :mod:`tplfd.hw.workspace` the cell's workspace, :mod:`tplfd.hw.cell` the cell file's
``[robot]`` and ``[workspace]``. docs/hardware.md: how a real UR5 (ur_rtde) fits.
"""

from tplfd.hw.robot import (Command, Execute, Freedrive, Home, MoveTo, Robot, RobotConfig, RobotState,
                            SetGripper, Stop)
from tplfd.hw.robots import SimUR5Config, make_robot, register, robot_config, robot_types
from tplfd.hw.safety import SafetyGuard, check_path_in_workspace, gripper_closed
from tplfd.hw.workspace import Workspace

__all__ = ["Command", "Execute", "Freedrive", "Home", "MoveTo", "Robot", "RobotConfig", "RobotState",
           "SafetyGuard", "SetGripper", "SimUR5Config", "Stop", "Workspace", "check_path_in_workspace",
           "gripper_closed", "make_robot", "register", "robot_config", "robot_types"]
