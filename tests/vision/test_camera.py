"""The camera models: pinhole with OpenCV distortion against OpenCV itself, the top view, camera.json."""

import json

import cv2
import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.vision.camera import Camera, PinholeCamera, TopViewCamera, look_at, top_view_camera

K = np.array([[1180.0, 0.0, 470.0], [0.0, 1195.0, 365.0], [0.0, 0.0, 1.0]])
DIST = np.array([-0.08, 0.02, 0.001, -0.0015, -0.003])
POSE = look_at([0.33, 0.07, 1.05], [0.5, 0.0, 0.0])


def _pinhole(dist=DIST, table_z=0.01) -> PinholeCamera:
    return PinholeCamera(K, dist, POSE, table_z, (960, 720))


def _pixels(n=400, seed=0) -> np.ndarray:
    return np.random.default_rng(seed).uniform([0, 0], [960, 720], (n, 2))


@pytest.mark.parametrize("z", [0.01, 0.045, 0.12])
def test_back_projection_round_trips_through_opencv_project_points(z):
    camera = _pinhole()
    uv = _pixels()
    xy = camera.pixel_to_table(uv, z)
    rvec, _ = cv2.Rodrigues(POSE[:3, :3])
    back, _ = cv2.projectPoints(np.column_stack([xy, np.full(len(xy), z)]), rvec, POSE[:3, 3], K, DIST)
    np.testing.assert_allclose(back.reshape(-1, 2), uv, atol=1e-6)
    np.testing.assert_allclose(camera.table_to_pixel(xy, z), uv, atol=1e-6)


def test_points_on_a_plane_come_back_from_their_projection():
    camera = _pinhole()
    xy = np.random.default_rng(1).uniform([0.3, -0.25], [0.7, 0.25], (200, 2))
    for z in (camera.table_z, 0.06):
        np.testing.assert_allclose(camera.pixel_to_table(camera.table_to_pixel(xy, z), z), xy, atol=1e-9)


def test_a_part_top_seen_on_the_table_is_magnified_about_the_nadir():
    camera = _pinhole(dist=np.zeros(5), table_z=0.0)
    top = np.array([[0.62, 0.2], [0.4, -0.22]])
    h = 0.05
    on_table = camera.pixel_to_table(camera.table_to_pixel(top, h))   # the calibrated-on-table error
    nadir, height = camera.centre[:2], camera.centre[2]
    np.testing.assert_allclose(on_table, nadir + (top - nadir) * height / (height - h), atol=1e-9)
    assert np.linalg.norm(on_table - top, axis=1).min() > 0.01


def test_orientations_follow_the_local_jacobian_on_any_plane():
    camera = _pinhole()
    for z, angle in ((0.01, 0.3), (0.08, -2.4)):
        start = np.array([[0.45, 0.1]])
        end = start + 0.01 * np.array([[np.cos(angle), np.sin(angle)]])
        uv0, uv1 = camera.table_to_pixel(start, z), camera.table_to_pixel(end, z)
        image_angle = np.arctan2(*(uv1 - uv0)[0, ::-1])
        assert camera.angle_to_table(uv0, np.array([image_angle]), z)[0] == pytest.approx(angle, abs=2e-3)
        assert camera.angle_to_image(start, np.array([angle]), z)[0] == pytest.approx(image_angle, abs=2e-3)


def test_table_homography_of_a_distortion_free_pinhole_is_exact():
    camera = _pinhole(dist=np.zeros(5))
    uv = _pixels(50)
    h = np.column_stack([uv, np.ones(len(uv))]) @ camera.image_to_table.T
    np.testing.assert_allclose(h[:, :2] / h[:, 2:], camera.pixel_to_table(uv), atol=1e-9)


def test_top_view_sees_every_height_alike():
    camera = top_view_camera((0.75, 0.35), 7e-4)
    uv = _pixels(20)
    np.testing.assert_allclose(camera.pixel_to_table(uv, 0.1), camera.pixel_to_table(uv))
    assert not camera.perspective and _pinhole().perspective
    np.testing.assert_allclose(camera.table_to_pixel(camera.pixel_to_table(uv), 0.3), uv, atol=1e-9)


def test_camera_json_round_trip_and_the_pinhole_wins(tmp_path):
    camera = _pinhole()
    camera.save(tmp_path / "camera.json")
    data = json.loads((tmp_path / "camera.json").read_text())
    assert {"K", "dist", "base_to_camera", "image_size", "table_z", "image_to_table"} <= set(data)
    loaded = Camera.load(tmp_path / "camera.json")
    assert isinstance(loaded, PinholeCamera) and loaded.image_size == (960, 720)
    np.testing.assert_allclose(loaded.pixel_to_table(_pixels(30), 0.05), camera.pixel_to_table(_pixels(30), 0.05))
    data["image_to_table"] = np.eye(3).tolist()               # a stale homography beside the pinhole
    assert isinstance(Camera.from_dict(data), PinholeCamera)
    top = Camera.from_dict({"image_to_table": np.eye(3).tolist(), "table_z": 0.2})
    assert isinstance(top, TopViewCamera) and top.table_z == 0.2


@pytest.mark.parametrize("change, message", [
    ({"K": None}, "needs \\['K'\\]"),
    ({"dist": [0.1, 0.2, 0.3]}, "dist must hold"),
    ({"K": [[1000, 0, 400], [0, -5, 300], [0, 0, 1]]}, "fx, fy > 0"),
    ({"base_to_camera": (2 * np.eye(4)).tolist()}, "rigid transform"),
    ({"base_to_camera": np.eye(4).tolist()}, "not above the table"),
    ({"image_size": [960]}, "image_size"),
    ({"K": [[1, 2], [3, 4]]}, "K must be a finite 3x3"),
    ({"dist": [float("nan")] * 5}, "dist must be a finite"),
])
def test_malformed_pinhole_fields_are_named(change, message):
    data = _pinhole().to_dict()
    for key, value in change.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    with pytest.raises(InputError, match=message):
        Camera.from_dict(data, "cam.json")


def test_pixels_that_miss_the_plane_and_points_behind_are_errors():
    steep = PinholeCamera(K, np.zeros(5), look_at([0.0, 0.0, 0.3], [1.0, 0.0, 0.25]), 0.0)  # sees the horizon
    with pytest.raises(InputError, match="does not see the plane"):
        steep.pixel_to_table(np.array([[470.0, 0.0]]))
    with pytest.raises(InputError, match="behind the camera"):
        steep.table_to_pixel(np.array([[-1.0, 0.0]]))
    with pytest.raises(InputError, match="shape \\(N, 2\\)"):
        steep.pixel_to_table(np.zeros((3, 3)))
