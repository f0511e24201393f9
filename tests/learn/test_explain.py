"""Working points no frame explains (tplfd.learn.explain): what a failed teach names."""

import numpy as np

from tplfd.learn.explain import seen_near, unexplained_points, working_rows


def _demos(grasp_xy: np.ndarray, release_xy: np.ndarray, t: int = 40) -> np.ndarray:
    """Aligned demonstrations (M, T, 5): grasp at row 10, release at row 30, z low at both."""
    m = len(grasp_xy)
    data = np.zeros((m, t, 5))
    data[:, :, 0] = np.linspace(0, 4, t)
    data[:, :, 3] = 0.2
    data[:, 10:30, 4] = 1.0
    for k in range(m):
        data[k, :20, 1:3] = grasp_xy[k]
        data[k, 20:, 1:3] = release_xy[k]
        data[k, 8:12, 3] = data[k, 28:32, 3] = 0.01
    return data


def test_a_point_fixed_in_a_frame_is_explained_and_one_in_none_is_named():
    rng = np.random.default_rng(0)
    m = 5
    part_pos = rng.uniform(-0.2, 0.2, (m, 2))
    part_ang = rng.uniform(-1, 1, m)
    offset = np.array([0.03, -0.01])                         # the grasp, fixed on the part
    c, s = np.cos(part_ang), np.sin(part_ang)
    grasp = part_pos + np.column_stack([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
    release = rng.uniform(-0.2, 0.2, (m, 2))                 # on a part nobody saw
    data = _demos(grasp, release)
    at_parts = data[:, :, 3] < 0.07
    assert [label for label, _ in working_rows(data, at_parts)] == ["grasp", "release"]
    lost = unexplained_points(data, at_parts, part_pos[:, None], part_ang[:, None], np.array([True]), ["cube"])
    assert [p.label for p in lost] == ["release"]
    assert lost[0].spread > 0.05 and lost[0].row == 30
    np.testing.assert_allclose(lost[0].xy, release)
    # turned the wrong way the part's frame no longer holds the grasp
    wrong = unexplained_points(data, at_parts, part_pos[:, None], -part_ang[:, None], np.array([True]), ["cube"])
    assert [p.label for p in wrong] == ["grasp", "release"]
    assert wrong[0].best_frame in ("cube", "the robot base")


def test_an_orientation_less_frame_explains_points_at_a_fixed_distance_and_the_base_a_fixed_point():
    m = 4
    hand = np.array([[0.5, 0.1], [0.6, -0.1], [0.55, 0.0], [0.62, 0.2]])
    release = hand.copy()                                    # released at the hand's centre
    grasp = np.tile([0.4, 0.0], (m, 1))                      # always at one place: the base holds it
    data = _demos(grasp, release)
    at_parts = data[:, :, 3] < 0.07
    assert unexplained_points(data, at_parts, hand[:, None], np.zeros((m, 1)), np.array([False]), ["hand"]) == []
    lost = unexplained_points(data, at_parts, np.zeros((m, 0, 2)), np.zeros((m, 0)), np.zeros(0, bool), [])
    assert [(p.label, p.best_frame) for p in lost] == [("release", "the robot base")]


def test_a_trace_without_gripper_has_its_ends_as_working_points_and_seen_near_counts():
    data = _demos(np.zeros((3, 2)), np.zeros((3, 2)))
    data[:, :, 4] = 0
    at_parts = data[:, :, 3] < 0.07
    assert working_rows(data, at_parts) == [("start of the work at the parts", 8),
                                            ("end of the work at the parts", 31)]
    text = seen_near(np.array([0.0, 0.0]), np.array([[0.0, 0.0], [10.0, 0.0], [100.0, 0.0]]),
                     np.array([[0.01, 0.0]]), np.zeros((0, 2)), lambda uv: uv * 1e-3)
    assert text == "2 keypoints, 1 of them matched in every demonstration, 0 outlines within 30 mm"
