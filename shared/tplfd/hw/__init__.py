"""tplfd.hw: the devices of a cell behind one interface each, and what every robot checks.

    from tplfd.hw import SafetyGuard, Workspace
    guard = SafetyGuard(MotionConfig(), Workspace())
    guard.check_trajectory(trajectory, q_now, qd_now)    # TrajectoryError with the reason

:mod:`tplfd.hw.workspace` is the cell's workspace, :mod:`tplfd.hw.safety` the checks of
trajectories, joint moves and gripper values that every robot applies before it moves.
"""

from tplfd.hw.safety import SafetyGuard, check_path_in_workspace, gripper_closed
from tplfd.hw.workspace import Workspace

__all__ = ["SafetyGuard", "Workspace", "check_path_in_workspace", "gripper_closed"]
