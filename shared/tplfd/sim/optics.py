"""Where each pixel of the simulated camera looks: the cell's camera and its rays on horizontal planes.

Every camera of :mod:`tplfd.vision.camera` is central (a pixel is a ray), so the point a pixel sees
on the horizontal plane at height h is affine in h: ``p(h) = p0 + h * dp`` with p0 on the table.
:class:`PlaneMaps` holds p0 and dp for every pixel, computed once per camera; the renderer then
draws a part's top face at its height, its side walls between the table and the top, and its
shadow on the table, each by looking up textures at those points (cv2.remap), lens distortion
included. With the ideal top view dp is zero: every height is seen alike.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from tplfd.vision.camera import Camera, PinholeCamera, look_at, top_view_camera

PLANE_STEP = 0.1   # m between the two planes p0 and dp are measured on


@dataclasses.dataclass(frozen=True)
class PlaneMaps:
    """Per pixel, the point seen on the table and its drift per metre of height.

    p0 : array, shape (H, W, 2)   table point (x, y) of each pixel, metres (base frame)
    dp : array, shape (H, W, 2)   d(x, y)/dh of the point seen on the plane h above the table
    """

    p0: np.ndarray
    dp: np.ndarray

    def at(self, height: float, window: tuple[slice, slice] = (slice(None), slice(None))) -> np.ndarray:
        """Points (h, w, 2) seen by the pixels of ``window`` on the plane ``height`` above the table."""
        return self.p0[window] + height * self.dp[window]


def pinhole_over_table(image_size: tuple[int, int], target_xy: tuple[float, float], height: float,
                       tilt_deg: float, azimuth_deg: float, focal_px: float,
                       distortion: tuple[float, ...], table_z: float = 0.0) -> PinholeCamera:
    """A pinhole camera looking at table point ``target_xy`` from ``height`` above the table,
    its optical axis tilted ``tilt_deg`` from the vertical, leaning from the side ``azimuth_deg``
    (direction from the target towards the camera, from +x), image u along -y as over a UR5 table.

    image_size : (H, W) pixels;  focal_px : fx = fy;  distortion : OpenCV coefficients
    """
    H, W = image_size
    lean = height * np.tan(np.radians(tilt_deg))
    a = np.radians(azimuth_deg)
    target = np.array([*target_xy, table_z])
    eye = target + [lean * np.cos(a), lean * np.sin(a), height]
    K = np.array([[focal_px, 0.0, (W - 1) / 2], [0.0, focal_px, (H - 1) / 2], [0.0, 0.0, 1.0]])
    return PinholeCamera(K, np.asarray(distortion, float), look_at(eye, target), table_z, (W, H))


def cell_camera(config) -> Camera:
    """The camera of a :class:`tplfd.sim.scene.CellConfig` (pinhole or the ideal top view)."""
    if config.projection == "top_view":
        return top_view_camera(config.origin_xy, config.metres_per_pixel, swap_axes=True)
    return pinhole_over_table(config.image_size, view_centre(config), config.camera_height,
                              config.camera_tilt_deg, config.camera_azimuth_deg,
                              config.camera_focal_px, config.camera_distortion)


def view_centre(config) -> tuple[float, float]:
    """The table point at the centre of the ideal top view's image, metres."""
    H, W = config.image_size
    x0, y0 = config.origin_xy
    s = config.metres_per_pixel
    return x0 - 0.5 * (H - 1) * s, y0 - 0.5 * (W - 1) * s


@functools.lru_cache(maxsize=2)
def plane_maps(config) -> PlaneMaps:
    """The :class:`PlaneMaps` of a cell's camera (cached: 0.5 s for a pinhole at 960 x 720)."""
    camera = cell_camera(config)
    H, W = config.image_size
    vv, uu = np.mgrid[0:H, 0:W]
    uv = np.column_stack([uu.ravel(), vv.ravel()]).astype(float)
    p0 = camera.pixel_to_table(uv).reshape(H, W, 2)
    p1 = camera.pixel_to_table(uv, camera.table_z + PLANE_STEP).reshape(H, W, 2)
    maps = PlaneMaps(p0, (p1 - p0) / PLANE_STEP)
    maps.p0.setflags(write=False)
    maps.dp.setflags(write=False)
    return maps


def visible_bounds(camera: Camera, image_size: tuple[int, int], z: float) -> np.ndarray:
    """The largest axis-aligned table rectangle the image sees on the plane ``z``, for a camera whose
    image edges lie roughly along the table's axes.

    returns : array (2, 2): [[x_min, x_max], [y_min, y_max]], metres
    """
    H, W = image_size
    s = np.linspace(0.0, 1.0, 33)
    edges = [np.column_stack([s * (W - 1), np.zeros_like(s)]), np.column_stack([s * (W - 1), np.full_like(s, H - 1)]),
             np.column_stack([np.zeros_like(s), s * (H - 1)]), np.column_stack([np.full_like(s, W - 1), s * (H - 1)])]
    centre = camera.pixel_to_table(np.array([[(W - 1) / 2, (H - 1) / 2]]), z)[0]
    bounds = np.array([[-np.inf, np.inf], [-np.inf, np.inf]])
    for edge in edges:
        xy = camera.pixel_to_table(edge, z)
        d = xy.mean(axis=0) - centre
        axis = int(np.argmax(np.abs(d)))
        if d[axis] > 0:
            bounds[axis, 1] = min(bounds[axis, 1], xy[:, axis].min())
        else:
            bounds[axis, 0] = max(bounds[axis, 0], xy[:, axis].max())
    return bounds
