"""TOPP-RA's time-optimal duration from the ``toppra`` package: the reference of the benchmarks
and tests (``pip install toppra``; it is not needed to plan).

The same joint paths as :func:`tplfd.motion.plan_trajectory`'s, the same joint velocity and
acceleration limits and tool-speed cap (as the velocity limit of a 7th coordinate equal to the
arc length s), no jerk limit, rest at every gripper event, the gripper's dwells added.

:func:`own_duration` is the same reference from our closed-form TOPP-RA (tplfd.motion.topp_ra) on
the same grid: it crosses an interval between two forced stops (a cusp of a reproduced path) by a
creep, where the package's constant-acceleration parametrisation crawls (73.9 s instead of 3.5 s
for a 0.46 m piece of the reproduced pick_place benchmark path).
"""

from __future__ import annotations

import numpy as np

from tplfd.motion.config import MotionConfig
from tplfd.motion.joint_path import JointPath
from tplfd.motion.kinematics import UR5Kinematics
from tplfd.motion.topp_ra import parametrize
from tplfd.motion.trajectory import joint_pieces

GRID_SPACING = 0.002   # m between TOPP-RA's grid points
UNLIMITED = 1e9        # the acceleration limit of the arc-length coordinate


def reference_grid(piece: JointPath) -> np.ndarray:
    """The references' grid on ``piece`` (N + 1,): GRID_SPACING apart, at least 100 intervals."""
    return np.linspace(0.0, piece.length, max(100, int(np.ceil(piece.length / GRID_SPACING))) + 1)


def own_piece_duration(piece: JointPath, config: MotionConfig) -> float:
    """Our TOPP-RA's rest-to-rest duration (s) along ``piece`` under the joint velocity and
    acceleration limits and the tool-speed cap, on the grid of :func:`piece_duration`."""
    if piece.length == 0:
        return 0.0
    limits = config.limits.arrays()
    grid = reference_grid(piece)
    dq, ddq = piece.derivatives(grid, orders=(1, 2))
    with np.errstate(divide="ignore"):
        x_cap = np.minimum(config.limits.tool_speed**2,
                           ((limits["velocity"] / np.abs(dq)) ** 2).min(axis=1))
    return float(parametrize(grid, dq, ddq, limits["acceleration"], x_cap).times()[-1])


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
    grid = reference_grid(piece)
    solver = toppra.algorithm.TOPPRA(constraints, geometric, gridpoints=grid,
                                     parametrizer="ParametrizeConstAccel")
    return float(solver.compute_trajectory(0.0, 0.0).duration)


def toppra_duration(path, config: MotionConfig, kinematics: UR5Kinematics, own: bool = False) -> float:
    """TOPP-RA's duration (s) of ``path`` (T, 5) with the gripper dwells, no jerk limit: the
    ``toppra`` package's, or ours (``own``: :func:`own_piece_duration`)."""
    pieces, _ = joint_pieces(path, config, kinematics)
    duration = own_piece_duration if own else piece_duration
    return sum(duration(piece, config) for piece in pieces) + config.gripper_time * (len(pieces) - 1)
