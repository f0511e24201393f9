"""Jerk-limited trajectories: limits checked numerically, rest, gripper stops, tolerance, bound,
and the duration against TOPP-RA's (the ``toppra`` package) under the same velocity and
acceleration limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tplfd.errors import InputError, UnreachableError
from tplfd.motion import LimitsConfig, MotionConfig, plan_trajectory
from tplfd.motion.lower_bound import distance_time
from tplfd.motion.path_timing import SmoothedProfile
from tplfd.motion.reference import toppra_duration
from tplfd.motion.trajectory import _segment_bounds, _time_piece, joint_pieces

SLACK = 1 + 1e-6


def finite_differences(trajectory) -> list[np.ndarray]:
    """Velocity, acceleration and jerk (N - k, 6) of the sampled q by k-th differences."""
    dt = trajectory.t[1] - trajectory.t[0]
    return [np.diff(trajectory.q, n=k, axis=0) / dt**k for k in (1, 2, 3)]


def polyline_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance (N,) from each of ``points`` (N, 3) to the polyline through ``vertices`` (M, 3)."""
    a, b = vertices[:-1], vertices[1:]
    ab = b - a
    u = np.clip(np.einsum("nmd,md->nm", points[:, None] - a, ab)
                / np.maximum(np.einsum("md,md->m", ab, ab), 1e-30), 0, 1)
    closest = a + u[..., None] * ab
    return np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)


def test_sampled_motion_respects_every_limit(trajectory):
    assert_within_limits(trajectory)


def assert_within_limits(trajectory) -> None:
    limits = trajectory.limits.arrays()
    for derivative, name in zip(finite_differences(trajectory),
                                ("velocity", "acceleration", "jerk")):
        assert np.all(np.abs(derivative) <= limits[name] * SLACK), name
    for derivative, name in ((trajectory.qd, "velocity"), (trajectory.qdd, "acceleration"),
                             (trajectory.jerk, "jerk")):
        assert np.all(np.abs(derivative) <= limits[name] * SLACK), name
    assert np.all(trajectory.q >= limits["position_lower"])
    assert np.all(trajectory.q <= limits["position_upper"])


def test_derivatives_agree_with_the_sampled_positions(trajectory):
    velocity, acceleration, _ = finite_differences(trajectory)
    dt = trajectory.t[1] - trajectory.t[0]
    # Central differences are second-order accurate, the jerk bounds the error of both.
    jerk_max = trajectory.limits.arrays()["jerk"].max()
    midpoint_velocity = (trajectory.qd[1:] + trajectory.qd[:-1]) / 2
    assert np.abs(velocity - midpoint_velocity).max() <= jerk_max * dt**2
    assert np.abs(acceleration - trajectory.qdd[1:-1]).max() <= jerk_max * dt


def test_starts_and_ends_at_rest_at_the_path_ends(trajectory, path):
    for k in (0, -1):
        np.testing.assert_allclose(trajectory.qd[k], 0, atol=1e-12)
        np.testing.assert_allclose(trajectory.qdd[k], 0, atol=1e-9)
        np.testing.assert_allclose(trajectory.tool[k], path[k, 1:4], atol=1e-6)
    assert trajectory.t[-1] >= trajectory.duration > trajectory.t[-1] - 1 / 500


def test_robot_stands_still_while_the_gripper_acts(trajectory, config):
    switches = np.flatnonzero(np.diff(trajectory.g)) + 1
    assert len(switches) == 1 and trajectory.g[switches[0]] == 1 and trajectory.g[0] == 0
    # The command switches at the first sample at rest and the arm holds for the actuation time.
    dwell = slice(switches[0], switches[0] + int(config.gripper_time * config.rate))
    np.testing.assert_allclose(trajectory.qd[dwell], 0, atol=1e-12)
    np.testing.assert_allclose(trajectory.q[dwell] - trajectory.q[switches[0]], 0, atol=1e-12)
    assert np.abs(trajectory.qd[switches[0] - 1]).max() > 0


def test_tool_stays_within_the_path_tolerance(trajectory, path, config):
    distance = polyline_distance(trajectory.tool, path[:, 1:4])
    assert distance.max() <= trajectory.max_deviation + 1e-9
    assert trajectory.max_deviation <= config.path_tolerance


def test_a_tight_tolerance_is_met_by_refining_the_joint_path(path, kinematics):
    # A coarse path (5 points) bends the joint spline away from its straight chords.
    coarse = path[::10]
    loose = plan_trajectory(coarse, MotionConfig(path_tolerance=0.05), kinematics=kinematics)
    tight = plan_trajectory(coarse, MotionConfig(path_tolerance=0.0005), kinematics=kinematics)
    assert loose.max_deviation > 0.0005
    assert polyline_distance(tight.tool, coarse[:, 1:4]).max() <= 0.0005


def test_duration_is_above_its_lower_bound(trajectory, path, config):
    length = np.linalg.norm(np.diff(path[:, 1:4], axis=0), axis=1).sum()
    assert trajectory.lower_bound >= length / config.limits.tool_speed + config.gripper_time
    assert trajectory.duration >= trajectory.lower_bound


def test_an_unreachable_row_is_named(path, kinematics):
    bad = path.copy()
    bad[17, 1] = 1.5
    with pytest.raises(UnreachableError, match="path row 17: .*out of reach"):
        plan_trajectory(bad, kinematics=kinematics)


def test_bad_paths_are_input_errors(path):
    with pytest.raises(InputError, match=r"shape \(T, 5\)"):
        plan_trajectory(path[:, :4])
    backwards = path.copy()
    backwards[5, 0] = backwards[4, 0]
    with pytest.raises(InputError, match="path row 5: time"):
        plan_trajectory(backwards)


def test_q_start_must_hold_the_tool_at_the_path_start(path, kinematics):
    q_far = kinematics.ik(path[0, 1:4] + [0.05, 0, 0])
    with pytest.raises(InputError, match="50.0 mm from the robot's tool point"):
        plan_trajectory(path, q_start=q_far, kinematics=kinematics)
    q0 = kinematics.ik(path[0, 1:4])
    planned = plan_trajectory(path, q_start=q0, kinematics=kinematics)
    np.testing.assert_array_equal(planned.q[0], q0)


def test_the_knots_solved_alone_are_the_ik_of_every_row_there(path, kinematics, config):
    # Only the knots are solved (each continued from the one before); on the path's rows they
    # are the configurations the IK of every row gives, so the joint path is the same.
    turning = np.column_stack([path, 1.5 * np.sin(np.linspace(0, np.pi, len(path)))])
    for rows in (path, turning):
        every_row = kinematics.ik_path(rows[:, 1:4], yaw=rows[:, 5] if rows.shape[1] == 6 else None)
        pieces, _ = joint_pieces(rows, config, kinematics)
        assert sum(len(piece.s) for piece in pieces) < len(rows)       # fewer knots than rows
        for piece, (first, _) in zip(pieces, _segment_bounds(rows[:, 4] >= 0.5)):
            on_row = np.flatnonzero(np.isin(piece.path_s, piece.s))
            np.testing.assert_allclose(piece.configurations(piece.path_s[on_row]),
                                       every_row[first + on_row], atol=1e-8)


def test_a_stop_forced_at_a_corner_does_not_make_the_timing_jump(kinematics, config):
    # The start of a reproduced glue path (mm): a corner 3 mm in, where TOPP-RA stops. A repair
    # round once made that stop a zero speed cap when rounding left its speed at 1e-9 instead of
    # 0, and 1e-9 rad on the knots changed the duration by 0.19 s.
    mm = [[400.0, 0.0, 280.0], [402.85, -1.41, 281.2], [404.43, -2.65, 280.8],
          [404.43, -3.48, 278.84], [404.42, -4.28, 276.9], [404.41, -5.03, 275.0],
          [404.38, -5.68, 273.16], [404.35, -6.22, 271.38], [404.29, -6.61, 269.66],
          [404.2, -6.84, 267.97], [404.08, -6.9, 266.23], [403.92, -6.8, 264.33]]
    path = np.column_stack([np.arange(12.0), np.array(mm) / 1e3, np.zeros(12)])
    piece = joint_pieces(path, config, kinematics)[0][0]
    durations = [_time_piece(dataclasses.replace(
        piece, q=piece.q + np.random.default_rng(seed).normal(0, 1e-9, piece.q.shape)),
        config).duration for seed in range(8)]
    assert max(durations) - min(durations) < 1e-4


def test_averaged_profile_is_the_moving_average_of_its_reference():
    # TOPP-RA-like reference: accelerate at 1 for 1 s, brake at -1 for 1 s (s from 0 to 1).
    reference = SmoothedProfile(np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.5, 1.0]),
                                np.array([0.0, 1.0, 0.0]), np.array([1.0, -1.0]), window=0.4)
    t = np.linspace(0, reference.duration, 4001)
    s, sd, sdd, sddd = reference.sample(t)
    assert reference.duration == pytest.approx(2.4)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0)
    np.testing.assert_allclose([sd[0], sd[-1], sdd[0], sdd[-1]], 0, atol=1e-12)
    # Derivatives of each other (central differences), jerk = the jump of sdd* over the window.
    step = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(s, step)[1:-1], sd[1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(sd, step)[5:-5], sdd[5:-5], atol=2e-2)
    assert np.abs(sddd).max() == pytest.approx(2 / 0.4)
    assert np.abs(sdd).max() <= 1 + 1e-12 and sd.max() <= 1 + 1e-12
    slower = dataclasses.replace(reference, slowdown=2.0)
    s2, sd2, sdd2, sddd2 = slower.sample(2 * t)
    np.testing.assert_allclose([s2, 2 * sd2, 4 * sdd2, 8 * sddd2], [s, sd, sdd, sddd], atol=1e-12)


def test_distance_time_closed_form():
    np.testing.assert_allclose(distance_time(np.array([1.0, 0.01]), np.array([1.0, 1.0]),
                                             np.array([2.0, 1.0])), [1.5, 0.2])


def test_a_faster_rate_samples_the_same_motion(path, kinematics):
    fast = plan_trajectory(path, dataclasses.replace(MotionConfig(), rate=1000.0),
                           kinematics=kinematics)
    slow = plan_trajectory(path, kinematics=kinematics)
    assert fast.duration == pytest.approx(slow.duration)
    np.testing.assert_allclose(fast.q[::2][:len(slow.q)], slow.q[:len(fast.q[::2])], atol=1e-9)


def test_gripper_events_at_one_point_stand_still_in_between(kinematics, config):
    # Down, close, open again at the same point (with sub-micrometre jitter), up.
    s = np.linspace(0, 1, 15)[:, None]
    down = np.array([0.5, 0.0, 0.2]) + s * [0.0, 0.0, -0.18]
    still = down[-1] + np.random.default_rng(3).normal(scale=1e-7, size=(4, 3))
    up = down[::-1]
    points = np.vstack([down, still, up])
    g = np.r_[np.zeros(15), [1, 1, 0, 0], np.zeros(15)]
    path = np.column_stack([np.arange(len(points)) * 0.1, points, g])
    trajectory = plan_trajectory(path, config, kinematics=kinematics)
    limits = trajectory.limits.arrays()
    for derivative, name in zip(finite_differences(trajectory),
                                ("velocity", "acceleration", "jerk")):
        assert np.all(np.abs(derivative) <= limits[name] * SLACK), name
    assert len(np.flatnonzero(np.diff(trajectory.g))) == 2
    np.testing.assert_allclose(trajectory.tool[-1], points[-1], atol=1e-6)
    # Two gripper actuations while standing at the part.
    at_part = np.linalg.norm(trajectory.tool - down[-1], axis=1) < 1e-6
    assert at_part.sum() >= 2 * config.gripper_time * config.rate


def corner_path() -> np.ndarray:
    """A path (T, 5) with the demonstrator's corners: across at 0.25 m, straight down to 0.02 m, back up."""
    corners = np.array([[0.35, -0.15, 0.25], [0.55, 0.05, 0.25], [0.55, 0.05, 0.02], [0.55, 0.05, 0.25]])
    pieces = [np.linspace(a, b, 30, endpoint=False) for a, b in zip(corners[:-1], corners[1:])]
    points = np.vstack(pieces + [corners[-1:]])
    return np.column_stack([np.arange(len(points)) * 0.05, points, np.zeros(len(points))])


@pytest.mark.parametrize("name", ["pick and place", "corners"])
def test_duration_is_near_toppras_and_within_every_limit(name, path, kinematics, config):
    # The goal of issue 13: at most 1.25x TOPP-RA's velocity + acceleration optimum on the same
    # joint path, with the jerk limit met.
    path = {"pick and place": path, "corners": corner_path()}[name]
    trajectory = plan_trajectory(path, config, kinematics=kinematics)
    reference = toppra_duration(path, config, kinematics)
    assert trajectory.duration <= 1.25 * reference
    assert trajectory.duration >= 0.99 * reference          # no faster than the optimum
    assert_within_limits(trajectory)
    assert polyline_distance(trajectory.tool, path[:, 1:4]).max() <= config.path_tolerance
    tool_speed = np.linalg.norm(np.diff(trajectory.tool, axis=0), axis=1) * config.rate
    assert tool_speed.max() <= config.limits.tool_speed * 1.01


def test_a_lower_jerk_limit_takes_longer_and_is_met(path, kinematics):
    soft = MotionConfig(limits=LimitsConfig(jerk=(10.0,) * 6))
    gentle = plan_trajectory(path, soft, kinematics=kinematics)
    default = plan_trajectory(path, kinematics=kinematics)
    assert gentle.duration > default.duration
    assert_within_limits(gentle)


def test_bad_motion_settings_are_named():
    with pytest.raises(InputError, match="timing_grid_spacing"):
        MotionConfig(timing_grid_spacing=0.0)
    with pytest.raises(InputError, match="tool_speed"):
        LimitsConfig(tool_speed=-1.0)
    limits = LimitsConfig(tool_speed=0.3)
    assert LimitsConfig.from_json(limits.to_json()) == limits
