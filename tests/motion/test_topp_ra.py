"""Our closed-form TOPP-RA against the ``toppra`` package on the same joint path and grid."""

from __future__ import annotations

import numpy as np
import pytest
import toppra
import toppra.algorithm
import toppra.constraint

from tplfd.errors import TrajectoryError
from tplfd.motion import MotionConfig
from tplfd.motion.topp_ra import _creep_across_stops, acceleration_bands, maximum_velocity_curve, parametrize
from tplfd.motion.trajectory import joint_pieces


def toppra_profile(piece, grid, velocity, acceleration):
    constraints = [toppra.constraint.JointVelocityConstraint(np.column_stack([-velocity, velocity])),
                   toppra.constraint.JointAccelerationConstraint(
                       np.column_stack([-acceleration, acceleration]))]
    solver = toppra.algorithm.TOPPRA(constraints, toppra.SplineInterpolator(piece.s, piece.q),
                                     gridpoints=grid, parametrizer="ParametrizeConstAccel")
    _, sd, _ = solver.compute_parameterization(0.0, 0.0)
    return sd


def test_same_speeds_as_toppra_on_the_same_grid(path, kinematics):
    config = MotionConfig()
    piece = joint_pieces(path, config, kinematics)[0][0]
    limits = config.limits.arrays()
    grid = np.linspace(0, piece.length, 301)
    _, dq, ddq, _ = piece.derivatives(grid)
    x_cap = ((limits["velocity"] / np.maximum(np.abs(dq), 1e-12)) ** 2).min(axis=1)
    ours = parametrize(grid, dq, ddq, limits["acceleration"], x_cap)
    theirs = toppra_profile(piece, grid, limits["velocity"], limits["acceleration"])
    assert ours.sd.max() > 0.1
    np.testing.assert_allclose(ours.sd, theirs, atol=0.02 * theirs.max())
    np.testing.assert_allclose(ours.times()[-1], (2 * np.diff(grid) / (theirs[:-1] + theirs[1:])).sum(),
                               rtol=0.02)
    # TOPP-RA's own guarantees on the grid: within the caps and the acceleration bands.
    assert np.all(ours.x <= x_cap * (1 + 1e-9))
    accel = dq[:-1] * ours.u[:, None] + ddq[:-1] * ours.x[:-1, None]
    assert np.all(np.abs(accel) <= limits["acceleration"] * (1 + 1e-6))


def test_bands_of_a_joint_that_does_not_move_cap_the_speed_by_its_curvature():
    dq = np.array([[1.0, 0.0]])
    ddq = np.array([[0.0, 4.0]])
    k, h, still_cap = acceleration_bands(np.pad(dq, ((0, 0), (0, 4))), np.pad(ddq, ((0, 0), (0, 4))),
                                         np.full(6, 2.0))
    assert still_cap[0] == pytest.approx(0.5)            # 4 x <= 2
    assert h[0, 0] == pytest.approx(2.0) and np.isinf(h[0, 1])
    # Two joints pulling u opposite ways with x: bands k x +- h overlap up to x = (h1 + h2) / (k1 - k2).
    k = np.array([[1.0, -1.0]])
    h = np.array([[1.0, 1.0]])
    assert maximum_velocity_curve(k, h)[0] == pytest.approx(1.0)


def test_a_zero_speed_cap_inside_the_path_is_an_error():
    grid = np.linspace(0, 1, 11)
    dq, ddq = np.ones((11, 6)), np.zeros((11, 6))
    x_cap = np.ones(11)
    x_cap[5:7] = 0.0           # standing still at one point is possible, moving from it is not
    with pytest.raises(TrajectoryError, match="cannot be followed past s = 0.5000"):
        parametrize(grid, dq, ddq, np.ones(6), x_cap).times()



def test_an_interval_between_two_forced_stops_is_crept_across_within_the_limits():
    # The forward pass of a cusp near the end (the path turns back: q'' huge) stops at s = 0.9, one
    # point before the end where it rests too: the last interval must be crossed all the same.
    grid = np.linspace(0, 1, 11)
    dq, ddq = np.ones((11, 6)), np.zeros((11, 6))
    ddq[9:, 0] = 50.0
    amax = np.ones(6)
    x = np.concatenate([np.linspace(0, 0.2, 10) * (1 - np.linspace(0, 1, 10)), [0.0]])
    x[9] = 1e-14                          # what rounding leaves of a stop: 0.1 um/s, a mm in 10^4 s
    u = np.diff(x) / (2 * np.diff(grid))
    profile = _creep_across_stops(grid, x, u, dq, ddq, amax, np.ones(11))
    times = profile.times()                                   # no longer "cannot be followed"
    assert np.all(np.isfinite(times)) and np.all(np.diff(times) > 0)
    assert len(profile.s) == 12 and profile.s[10] == pytest.approx(0.95)
    assert profile.x[10] > 0 and profile.u[9] == -profile.u[10] > 0
    for end in (9, 10):                                       # collocation at both ends of the creep
        accel = dq[end] * profile.u[9] + ddq[end] * profile.x[10]
        assert np.all(np.abs(accel) <= amax * (1 + 1e-9))
