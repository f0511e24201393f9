"""tplfd.motion: UR5 kinematics (Pinocchio), jerk-limited trajectories (Ruckig), their files.

    from tplfd.motion import MotionConfig, UR5Kinematics, plan_trajectory
    trajectory = plan_trajectory(path)          # path: (T, 5) columns t, x, y, z, g
    trajectory.q, trajectory.duration, trajectory.max_deviation
"""

from tplfd.motion.config import LimitsConfig, MotionConfig
from tplfd.motion.files import load_trajectory, save_trajectory
from tplfd.motion.kinematics import HOME_Q, UR5Kinematics
from tplfd.motion.trajectory import Trajectory, plan_trajectory

__all__ = ["HOME_Q", "LimitsConfig", "MotionConfig", "Trajectory", "UR5Kinematics",
           "load_trajectory", "plan_trajectory",
           "save_trajectory"]
