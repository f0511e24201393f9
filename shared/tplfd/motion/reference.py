"""TOPP-RA's time-optimal duration from the ``toppra`` package: the reference of the benchmarks
and tests (``pip install toppra``; it is not needed to plan).

The same joint paths as :func:`tplfd.motion.plan_trajectory`'s, the same joint velocity and
acceleration limits and tool-speed cap (as the velocity limit of a 7th coordinate equal to the
arc length s), no jerk limit, rest at every gripper event, the gripper's dwells added.
"""

from __future__ import annotations

import numpy as np

from tplfd.motion.config import MotionConfig
from tplfd.motion.joint_path import JointPath
from tplfd.motion.kinematics import UR5Kinematics
from tplfd.motion.trajectory import joint_pieces

GRID_SPACING = 0.002   # m between TOPP-RA's grid points
UNLIMITED = 1e9        # the acceleration limit of the arc-length coordinate


def piece_duration(piece: JointPath, config: MotionConfig) -> float:
    """TOPP-RA's rest-to-rest duration (s) along ``piece``."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    if piece.length == 0:
        return 0.0
    limits = config.limits.arrays()
    velocity = np.r_[limits["velocity"], config.limits.tool_speed]
    acceleration = np.r_[limits["acceleration"], UNLIMITED]
    constraints = [toppra.constraint.JointVelocityConstraint(np.column_stack([-velocity, velocity])),
                   toppra.constraint.JointAccelerationConstraint(
                       np.column_stack([-acceleration, acceleration]))]
    geometric = toppra.SplineInterpolator(piece.s, np.column_stack([piece.q, piece.s]))
    grid = np.linspace(0.0, piece.length, max(100, int(np.ceil(piece.length / GRID_SPACING))) + 1)
    solver = toppra.algorithm.TOPPRA(constraints, geometric, gridpoints=grid,
                                     parametrizer="ParametrizeConstAccel")
    return float(solver.compute_trajectory(0.0, 0.0).duration)


def toppra_duration(path, config: MotionConfig, kinematics: UR5Kinematics) -> float:
    """TOPP-RA's duration (s) of ``path`` (T, 5) with the gripper dwells, no jerk limit."""
    pieces, _ = joint_pieces(path, config, kinematics)
    return sum(piece_duration(piece, config) for piece in pieces) + config.gripper_time * (len(pieces) - 1)
