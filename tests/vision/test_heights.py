"""Part heights inferred from the demonstrations: the plane where the tool is rigid with the part."""

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.vision.camera import PinholeCamera, look_at, top_view_camera
from tplfd.vision.heights import frame_height, poses_at_height

CAMERA = PinholeCamera(np.array([[1200.0, 0, 479.5], [0, 1200.0, 359.5], [0, 0, 1]]), [-0.05, 0.01, 0, 0, 0],
                       look_at([0.35, -0.05, 1.0], [0.49, 0.0, 0.0]), 0.0, (960, 720))
GRASP = np.array([0.012, -0.004])     # where the tool works, in the part's frame


def _demonstrations(height, rng, m_count=5, t_count=60, noise=0.0003, camera=CAMERA):
    """The part's true poses, its frame as seen on the table plane, and tool points rigid with it
    at instants 20..29 (elsewhere the tool wanders)."""
    true = np.column_stack([rng.uniform(0.32, 0.65, m_count), rng.uniform(-0.25, 0.25, m_count),
                            rng.uniform(-1.5, 1.5, m_count)])
    seen = true.copy()
    seen[:, :2] = camera.pixel_to_table(camera.table_to_pixel(true[:, :2], height))
    tool = rng.uniform([0.3, -0.3, 0.0], [0.7, 0.3, 0.2], (m_count, t_count, 3))
    c, s = np.cos(true[:, 2]), np.sin(true[:, 2])
    grasp = true[:, :2] + np.column_stack([c * GRASP[0] - s * GRASP[1], s * GRASP[0] + c * GRASP[1]])
    tool[:, 20:30, :2] = grasp[:, None] + rng.normal(0.0, noise, (m_count, 10, 2))
    tool[:, 20:30, 2] = height / 2
    return true, seen, tool, np.ones(t_count, dtype=bool)


@pytest.mark.parametrize("height", [0.002, 0.03, 0.08])
def test_the_height_that_makes_the_tool_rigid_with_the_part_is_found(height):
    for seed in range(3):
        true, seen, tool, at_work = _demonstrations(height, np.random.default_rng(seed))
        estimate = frame_height(CAMERA, seen, tool, at_work)
        assert estimate.reason == "rigid with the tool" and estimate.instants >= 5
        assert abs(estimate.height - height) < 3e-3
        assert estimate.spread < 1e-3
        moved = poses_at_height(CAMERA, seen, estimate.height)
        assert np.abs(moved[:, :2] - true[:, :2]).max() < 1.5e-3                     # back on the part
        np.testing.assert_allclose(moved[:, 2], true[:, 2], atol=2e-5)               # angles kept
        exact = poses_at_height(CAMERA, seen, height)
        np.testing.assert_allclose(exact[:, :2], true[:, :2], atol=1e-7)


def test_a_frame_without_orientation_the_hand():
    rng = np.random.default_rng(4)
    true, seen, tool, at_work = _demonstrations(0.1, rng)
    tool[:, 20:30, :2] = true[:, None, :2] + rng.normal(0.0, 3e-4, (5, 10, 2))     # release above the hand
    estimate = frame_height(CAMERA, np.column_stack([seen[:, :2], np.zeros(5)]), tool, at_work, oriented=False)
    assert abs(estimate.height - 0.1) < 3e-3


def test_when_the_height_cannot_or_need_not_be_inferred_the_table_is_kept():
    rng = np.random.default_rng(5)
    _, seen, tool, at_work = _demonstrations(0.04, rng)
    top = frame_height(top_view_camera((0.75, 0.35), 7e-4), seen, tool, at_work)
    assert top.height == 0.0 and "top view" in top.reason
    still = np.tile(seen[:1], (5, 1))
    assert "barely moves" in frame_height(CAMERA, still, tool, at_work).reason
    wandering = rng.uniform([0.3, -0.3, 0.0], [0.7, 0.3, 0.2], tool.shape)
    nowhere = frame_height(CAMERA, seen, wandering, at_work)
    assert nowhere.height == 0.0 and "nowhere rigid" in nowhere.reason
    assert frame_height(CAMERA, seen[:2], tool[:2], at_work).height == 0.0
    with pytest.raises(InputError, match="poses \\(M, 3\\)"):
        frame_height(CAMERA, seen, tool[:, :, :2], at_work)
