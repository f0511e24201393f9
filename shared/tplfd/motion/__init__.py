"""tplfd.motion: UR5 kinematics (Pinocchio), jerk-limited timing (TOPP-RA, averaged in time), files.

    from tplfd.motion import MotionConfig, UR5Kinematics, plan_trajectory
    trajectory = plan_trajectory(path)          # path: (T, 5) columns t, x, y, z, g
    trajectory.q, trajectory.duration, trajectory.max_deviation
"""

from tplfd.lazy import lazy_exports

# The public names by the module that defines them, imported on first use (tplfd.lazy).
EXPORTS = {
    "tplfd.motion.kinematics": ("HOME_Q", "UR5Kinematics"),
    "tplfd.motion.config": ("LimitsConfig", "MotionConfig"),
    "tplfd.motion.trajectory": ("Trajectory", "plan_trajectory"),
    "tplfd.motion.files": ("load_trajectory", "save_trajectory"),
}
__all__ = [name for names in EXPORTS.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, EXPORTS)
