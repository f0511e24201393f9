"""Jerk-limited trajectories: limits checked numerically, rest, gripper stops, tolerance, bound."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tplfd.errors import InputError, UnreachableError
from tplfd.motion import MotionConfig, plan_trajectory
from tplfd.motion.lower_bound import distance_time
from tplfd.motion.path_timing import (JerkProfile, junction_speeds, stretch_profile,
                                      transition_distance)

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
    assert trajectory.lower_bound >= length / config.max_tool_speed + config.gripper_time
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


def test_rest_to_rest_profile_matches_the_closed_form():
    # Cruise reached: duration = L / V + V / A + A / J.
    profile = stretch_profile(1.0, 0.0, 0.0, V=1.0, A=2.0, J=10.0)
    assert profile.duration == pytest.approx(1.0 + 0.5 + 0.2)
    s = profile.sample(np.linspace(0, profile.duration, 2001))
    assert s[0, -1] == pytest.approx(1.0) and np.all(np.diff(s[0]) >= 0)
    assert np.abs(s[1]).max() == pytest.approx(1.0) and np.abs(s[2]).max() == pytest.approx(2.0)


def test_transition_distance_is_what_ruckig_needs():
    for v0, v1, A, J in ((0.0, 0.4, 1.0, 20.0), (0.3, 0.05, 2.0, 5.0)):
        distance = transition_distance(v0, v1, A, J)
        profile = stretch_profile(distance * 1.0001, v0, v1, V=max(v0, v1) * 1.0001, A=A, J=J)
        # With hardly any room to spare the profile is the S-curve itself: time dv/A + A/J or
        # 2 sqrt(dv / J).
        dv = abs(v1 - v0)
        expected = dv / A + A / J if dv > A**2 / J else 2 * np.sqrt(dv / J)
        assert profile.duration == pytest.approx(expected, rel=1e-3)


def test_junction_speeds_fit_every_stretch():
    lengths = np.array([0.05, 0.01, 0.2, 0.02])
    limits = np.array([[0.5, 2.0, 20.0], [0.1, 1.0, 10.0], [0.5, 2.0, 20.0], [0.3, 1.0, 10.0]])
    speeds = junction_speeds(lengths, limits)
    assert speeds[0] == speeds[-1] == 0
    assert np.all(speeds[1:-1] <= np.minimum(limits[:-1, 0], limits[1:, 0]))
    assert np.all(transition_distance(speeds[:-1], speeds[1:], limits[:, 1], limits[:, 2])
                  <= lengths)
    profile = JerkProfile.chain([stretch_profile(length, speeds[k], speeds[k + 1], *limits[k])
                                 for k, length in enumerate(lengths)],
                                np.concatenate([[0.0], np.cumsum(lengths)[:-1]]))
    s = profile.sample(np.linspace(0, profile.duration, 5001))
    assert s[0, -1] == pytest.approx(lengths.sum())
    assert np.all(np.diff(s[0]) >= -1e-12)
    assert np.abs(np.diff(s[0])).max() < 1e-3   # continuous across the junctions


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


def test_a_sharp_bend_slows_only_itself(kinematics, config):
    path = corner_path()
    one_stretch_per_length = dataclasses.replace(config, stretch_speed_spread=1e9)
    slow = plan_trajectory(path, one_stretch_per_length, kinematics=kinematics)
    fast = plan_trajectory(path, config, kinematics=kinematics)
    assert fast.duration < 0.85 * slow.duration                               # 5.1 s vs 6.7 s when written
    assert_within_limits(fast)
    assert polyline_distance(fast.tool, path[:, 1:4]).max() <= config.path_tolerance
    with pytest.raises(InputError, match="stretch_speed_spread"):
        MotionConfig(stretch_speed_spread=1.0)
