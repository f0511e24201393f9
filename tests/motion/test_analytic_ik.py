"""The closed-form UR5 IK against Pinocchio's forward kinematics, its branch choice, and its use as
the seed of UR5Kinematics' IK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tplfd.motion import HOME_Q, UR5Kinematics
from tplfd.motion.analytic_ik import ur_geometry
from tplfd.motion.ur5_model import FLANGE_FRAME, build_ur5_model


@pytest.fixture(scope="module")
def arm():
    model, _ = build_ur5_model()
    flange = model.getFrameId(FLANGE_FRAME)
    return model, model.createData(), flange, ur_geometry(model, flange)


def flange_pose(arm, q) -> pin.SE3:
    model, data, flange, _ = arm
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    return data.oMf[flange].copy()


def test_the_geometry_is_the_ur5s_dh_table(arm):
    geometry = arm[3]
    assert geometry is not None
    np.testing.assert_allclose([geometry.d1, geometry.a2, geometry.a3, geometry.d4, geometry.d5,
                                geometry.d6], [0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823])


def test_every_branch_puts_the_flange_at_the_pose_by_pinocchios_fk(arm):
    geometry = arm[3]
    for q in np.random.default_rng(0).uniform(-np.pi, np.pi, size=(200, 6)):
        target = flange_pose(arm, q)
        solutions = geometry.solutions(target.rotation, target.translation)
        assert 2 <= len(solutions) <= 8
        for solution in solutions:
            np.testing.assert_allclose(flange_pose(arm, solution).homogeneous, target.homogeneous,
                                       atol=1e-9)
        # the configuration the pose came from is among them, up to whole turns
        turns = (np.asarray(solutions) - q + np.pi) % (2 * np.pi) - np.pi
        assert np.abs(turns).max(axis=1).min() < 1e-7


def test_the_branch_nearest_the_seed_is_chosen(arm):
    geometry = arm[3]
    rng = np.random.default_rng(1)
    landed = 0
    for q in rng.uniform(-np.pi, np.pi, size=(100, 6)):
        target = flange_pose(arm, q)
        # a seed near q (a previous path point), some joints a whole turn away
        seed = q + rng.normal(scale=0.02, size=6) + 2 * np.pi * rng.integers(-1, 2, size=6) * [1, 1, 0, 1, 1, 1]
        own = q + np.round((seed - q) / (2 * np.pi)) * 2 * np.pi
        for start in (seed, rng.uniform(-2 * np.pi, 2 * np.pi, size=6)):   # near, then far
            chosen = geometry.nearest(target.rotation, target.translation, start)
            others = np.asarray(geometry.solutions(target.rotation, target.translation, start[5]))
            others = others + 2 * np.pi * np.round((start - others) / (2 * np.pi))
            # no solution (any branch, any whole turns) is nearer
            assert np.linalg.norm(chosen - start) <= np.linalg.norm(others - start, axis=1).min() + 1e-12
        chosen = geometry.nearest(target.rotation, target.translation, seed)
        solutions = np.asarray(geometry.solutions(target.rotation, target.translation))
        gaps = np.sort(np.linalg.norm((solutions - q + np.pi) % (2 * np.pi) - np.pi, axis=1))
        if gaps[1] > 0.2:             # q's branch is apart from the others (not near a singularity)
            np.testing.assert_allclose(chosen, own, atol=1e-7)
            landed += 1
    assert landed > 80


def test_a_pose_out_of_reach_has_no_solution(arm):
    geometry = arm[3]
    assert len(geometry.solutions(np.eye(3), np.array([1.2, 0.0, 0.3]))) == 0
    assert geometry.nearest(np.eye(3), np.array([0.0, 0.0, 2.0]), HOME_Q) is None


def test_another_arm_is_not_taken_for_a_ur5():
    model = pin.buildSampleModelManipulator()
    assert ur_geometry(model, model.nframes - 1) is None
    tilted, _ = build_ur5_model()
    tilted.jointPlacements[3].rotation = pin.rpy.rpyToMatrix(0.0, 0.1, 0.0)  # the elbow's axis turned
    assert ur_geometry(tilted, tilted.getFrameId(FLANGE_FRAME)) is None


def test_the_lengths_are_read_off_the_model():
    longer, _ = build_ur5_model()
    longer.jointPlacements[3].translation[2] += 0.01          # a longer upper arm
    geometry = ur_geometry(longer, longer.getFrameId(FLANGE_FRAME))
    assert geometry.a2 == pytest.approx(-0.435)


def test_the_ik_seeded_in_closed_form_is_the_damped_least_squares_solution(kinematics):
    numerical = UR5Kinematics()
    numerical.geometry = None                                # the damped least squares alone
    s = np.linspace(0, 1, 25)
    points = np.column_stack([0.3 + 0.4 * s, -0.3 + 0.6 * s, 0.3 - 0.28 * s])
    yaw = 0.8 * np.sin(np.pi * s)
    Q = kinematics.ik_path(points, yaw=yaw)
    np.testing.assert_allclose(Q, numerical.ik_path(points, yaw=yaw), atol=1e-8)
    for q, point, turn in zip(Q, points, yaw):
        position, rotation = kinematics.fk(q)
        np.testing.assert_allclose(position, point, atol=1e-9)
        np.testing.assert_allclose(rotation, kinematics.tool_rotation_at(turn), atol=1e-9)
