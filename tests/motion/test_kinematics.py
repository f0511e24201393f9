"""UR5 kinematics: the URDF model against the UR5's DH parameters, IK round trips, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tplfd.errors import InputError, UnreachableError
from tplfd.motion import HOME_Q, LimitsConfig, MotionConfig, UR5Kinematics

# The UR5's Denavit-Hartenberg parameters (Universal Robots' published table), an independent
# description of the same arm; its base frame is the URDF's base_link turned by pi about z.
DH_D = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
DH_A = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
DH_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
RZ_PI = np.diag([-1.0, -1.0, 1.0])
DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def dh_flange(q: np.ndarray) -> np.ndarray:
    """The flange pose (4, 4) of the UR5 from its DH table, in the DH base frame."""
    T = np.eye(4)
    for qi, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d], [0, 0, 0, 1]])
    return T


def workspace_grid() -> np.ndarray:
    """Tool points (n, 3) over the parts' region of the table: all of x 0.25..0.75, y -0.35..0.35
    up to 0.2 m high, and at 0.35 m high within 0.75 m of the base axis (the far corners of the
    region are beyond a UR5 with a 0.15 m tool pointing down that high)."""
    x, y, z = np.meshgrid(np.linspace(0.25, 0.75, 5), np.linspace(-0.35, 0.35, 5),
                          [0.01, 0.1, 0.2, 0.35], indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    return points[(points[:, 2] <= 0.2) | (np.hypot(points[:, 0], points[:, 1]) <= 0.75)]


def narrow_pan() -> UR5Kinematics:
    """The kinematics with the shoulder pan joint limited to +-0.3 rad."""
    wide = LimitsConfig()
    limits = dataclasses.replace(wide, position_lower=(-0.3, *wide.position_lower[1:]),
                                 position_upper=(0.3, *wide.position_upper[1:]))
    return UR5Kinematics.from_config(MotionConfig(limits=limits))


def test_flange_forward_kinematics_matches_the_dh_table():
    flange = UR5Kinematics(tool_offset=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(20, 6)):
        position, rotation = flange.fk(q)
        T = dh_flange(q)
        np.testing.assert_allclose(position, RZ_PI @ T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(rotation, RZ_PI @ T[:3, :3], atol=1e-9)


def test_tool_offset_is_along_the_flange_axis():
    flange, tool = UR5Kinematics(tool_offset=(0, 0, 0)), UR5Kinematics(tool_offset=(0, 0, 0.2))
    q = np.random.default_rng(1).uniform(-2, 2, 6)
    p_flange, R = flange.fk(q)
    np.testing.assert_allclose(tool.fk(q)[0], p_flange + 0.2 * R[:, 2], atol=1e-12)


def test_fk_path_of_many_configurations_is_pinocchios_pose_by_pose():
    tool = UR5Kinematics(tool_offset=(0.01, -0.02, 0.15))
    Q = np.random.default_rng(2).uniform(-2 * np.pi, 2 * np.pi, size=(50, 6))
    assert tool.chain is not None                           # the UR5 is a chain numpy computes at once
    np.testing.assert_allclose(tool.fk_path(Q), [tool.fk(q)[0] for q in Q], atol=1e-12)
    assert tool.fk_path(np.zeros((0, 6))).shape == (0, 3)


def test_jacobians_of_many_configurations_are_pinocchios_one_by_one():
    tool = UR5Kinematics(tool_offset=(0.01, -0.02, 0.15))
    Q = np.random.default_rng(3).uniform(-2 * np.pi, 2 * np.pi, size=(30, 6))
    np.testing.assert_allclose(tool.jacobians(Q), [tool.jacobian(q) for q in Q], atol=1e-12)


def test_ik_of_chosen_rows_is_the_ik_of_every_row_there(kinematics):
    s = np.linspace(0, 1, 40)
    points = np.column_stack([0.3 + 0.4 * s, -0.3 + 0.6 * s, 0.3 - 0.28 * s])
    yaw = 0.8 * np.sin(np.pi * s)
    rows = np.array([0, 7, 8, 25, 39])
    np.testing.assert_allclose(kinematics.ik_path(points, yaw=yaw, rows=rows),
                               kinematics.ik_path(points, yaw=yaw)[rows], atol=1e-8)
    with pytest.raises(InputError, match="rows must be increasing"):
        kinematics.ik_path(points, rows=[0, 7, 7])


def test_a_failure_between_chosen_rows_names_the_first_row_that_fails():
    narrow = narrow_pan()
    points = np.column_stack([np.full(21, 0.5), np.linspace(0.0, 0.4, 21), np.full(21, 0.1)])
    with pytest.raises(UnreachableError) as every_row:
        narrow.ik_path(points)
    with pytest.raises(UnreachableError) as ends_only:
        narrow.ik_path(points, rows=[0, 20])
    assert str(ends_only.value) == str(every_row.value)
    assert str(ends_only.value).startswith("path row 14: ")  # a row between the ends fails first


def test_checked_configurations_name_the_row_of_a_joint_limit_or_a_singularity(kinematics):
    points = np.array([[0.5, 0.0, 0.1], [0.5, 0.1, 0.1], [0.5, 0.2, 0.1]])
    Q = kinematics.ik_path(points)
    kinematics.check_configurations(points, Q, [10, 11, 12])
    beyond = Q.copy()
    beyond[1, 2] = 3.5                                        # the elbow past pi
    with pytest.raises(UnreachableError, match=r"path row 11: .*joint limit: elbow_joint"):
        kinematics.check_configurations(points, beyond, [10, 11, 12])
    stretched = Q.copy()
    stretched[2, 2] = 0.0                                     # elbow straight: singular
    with pytest.raises(UnreachableError, match=r"path row 12: .*is singular"):
        kinematics.check_configurations(points, stretched, [10, 11, 12])


def test_home_points_the_tool_down_above_the_table(kinematics):
    position, rotation = kinematics.fk(HOME_Q)
    np.testing.assert_allclose(rotation, DOWN, atol=1e-9)
    assert 0.25 <= position[0] <= 0.75 and -0.35 <= position[1] <= 0.35 and position[2] > 0.2


def test_ik_round_trip_over_the_workspace(kinematics):
    for point in workspace_grid():
        q = kinematics.ik(point)
        position, rotation = kinematics.fk(q)
        np.testing.assert_allclose(position, point, atol=1e-8)
        np.testing.assert_allclose(rotation, DOWN, atol=1e-8)


def test_ik_path_is_continuous_on_one_branch(kinematics):
    s = np.linspace(0, 1, 60)[:, None]
    points = np.array([0.3, -0.3, 0.3]) + s * np.array([0.4, 0.6, -0.28])
    Q = kinematics.ik_path(points)
    np.testing.assert_allclose(kinematics.fk_path(Q), points, atol=1e-8)
    # Cartesian steps of ~1.4 cm move no joint by more than a few centiradians, and the elbow
    # and the wrist keep their sign: no flip.
    assert np.abs(np.diff(Q, axis=0)).max() < 0.05
    assert np.all(np.sign(Q[:, 2]) == np.sign(HOME_Q[2]))
    assert np.all(np.sign(Q[:, 4]) == np.sign(HOME_Q[4]))


def test_a_point_out_of_reach_names_its_row(kinematics):
    points = np.array([[0.5, 0.0, 0.2], [0.6, 0.0, 0.2], [1.6, 0.0, 0.2]])
    with pytest.raises(UnreachableError,
                       match=r"path row 2: point \[1.6, 0.0, 0.2\] is out of reach"):
        kinematics.ik_path(points)


def test_a_point_just_beyond_the_arm_with_the_tool_down_is_out_of_reach(kinematics):
    with pytest.raises(UnreachableError, match="out of reach"):
        kinematics.ik((0.85, 0.35, 0.35))


def test_a_path_over_the_shoulder_axis_is_singular(kinematics):
    # Across the base axis the wrist passes over the shoulder: the shoulder singularity.
    points = np.linspace([0.3, 0.0, 0.3], [-0.3, 0.0, 0.3], 61)
    with pytest.raises(UnreachableError, match=r"path row \d+: point .* is singular"):
        kinematics.ik_path(points)


def test_a_joint_limit_names_the_joint_and_the_row():
    narrow = narrow_pan()
    points = np.column_stack([np.full(5, 0.5), np.linspace(0.0, 0.4, 5), np.full(5, 0.1)])
    with pytest.raises(UnreachableError, match=r"path row \d: .*joint limit: shoulder_pan_joint"):
        narrow.ik_path(points)


def test_bad_points_are_input_errors(kinematics):
    with pytest.raises(InputError, match=r"shape \(T, 3\)"):
        kinematics.ik_path(np.zeros((4, 2)))
    with pytest.raises(InputError, match="row 1 is not finite"):
        kinematics.ik_path([[0.5, 0, 0.1], [np.nan, 0, 0.1]])
    with pytest.raises(InputError, match="q_seed"):
        kinematics.ik((0.5, 0, 0.1), q_seed=[0.0] * 5)


def test_configs_reject_bad_values():
    with pytest.raises(InputError, match="velocity must be > 0"):
        LimitsConfig(velocity=(1, 1, 1, 1, 1, -1))
    with pytest.raises(InputError, match="position_lower"):
        LimitsConfig(position_lower=(0,) * 6, position_upper=(0,) * 6)
    with pytest.raises(InputError, match="rate"):
        MotionConfig(rate=0)
    with pytest.raises(InputError, match="tool_offset"):
        MotionConfig(tool_offset=(0, 0))
