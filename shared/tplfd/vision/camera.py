"""The camera: pixel (u, v) <-> points on horizontal planes of the robot base frame.

Two models, one interface (:class:`Camera`), chosen by the keys of ``camera.json``::

    {"image_to_table": [[...], [...], [...]],   # ideal top view: 3x3, (u, v, 1) -> (x, y, 1), metres
     "table_z": 0.0}                            # height of the table plane in the base frame

    {"K": 3x3,                                  # pinhole (wins when present): OpenCV intrinsics
     "dist": [k1, k2, p1, p2, k3],              # OpenCV distortion coefficients (4, 5, 8, 12 or 14)
     "base_to_camera": 4x4,                     # x_cam = R x_base + t, metres
     "image_size": [width, height],             # optional
     "table_z": 0.0}

A pinhole's ``to_dict`` also writes ``image_to_table``: the homography of the table plane for
undistorted pixels, for readers that know only the top view (exact without lens distortion).

Every pixel is a ray (:meth:`Camera.rays`): a point on any horizontal plane z is where the ray
meets it (the pinhole undistorts the pixel first); the ideal top view's rays are vertical, so it
sees every plane alike and heights do not show (``perspective`` is False). Orientations are mapped
by the local Jacobian of the mapping, so a rotation in the image is the right rotation on the plane
even when the axes are swapped, mirrored or seen at a slant.
"""

from __future__ import annotations

import abc
import dataclasses
import json
import pathlib

import cv2
import numpy as np

from tplfd.errors import InputError

PINHOLE_KEYS = ("K", "dist", "base_to_camera", "image_size")
DIST_LENGTHS = (4, 5, 8, 12, 14)   # the distortion models OpenCV knows
_UNDISTORT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)


class Camera(abc.ABC):
    """A calibrated camera over the table; ``table_z`` is the table plane's height (base frame, m).

    Subclasses give :meth:`rays`, :meth:`point_to_pixel` and :meth:`to_dict`; everything else is
    built on them, so callers never ask which model they hold.
    """

    table_z: float

    #: True when the image of a point depends on its height (a pinhole), False for the top view
    perspective: bool = False

    @abc.abstractmethod
    def rays(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rays of pixels, in the base frame.

        Parameters
        ----------
        uv : ndarray, shape (N, 2)
            Pixels.

        Returns
        -------
        origins : ndarray, shape (N, 3)
            m.
        directions : ndarray, shape (N, 3)
            Unit vectors.
        """

    @abc.abstractmethod
    def point_to_pixel(self, xyz: np.ndarray) -> np.ndarray:
        """Project base-frame points into the image.

        Parameters
        ----------
        xyz : ndarray, shape (N, 3)
            m, base frame.

        Returns
        -------
        ndarray, shape (N, 2)
            Pixels.
        """

    @abc.abstractmethod
    def to_dict(self) -> dict:
        """The camera as JSON types.

        Returns
        -------
        dict
            The layout of ``camera.json`` (docs/camera.md).
        """

    def _plane(self, z: float | None) -> float:
        z = self.table_z if z is None else float(z)
        if not np.isfinite(z):
            raise InputError(f"plane height z must be finite, got {z!r}")
        return z

    def pixel_to_table(self, uv: np.ndarray, z: float | None = None) -> np.ndarray:
        """Points seen at pixels on the horizontal plane at height ``z``.

        Parameters
        ----------
        uv : ndarray, shape (N, 2)
            Pixels.
        z : float or None
            m, the plane's height in the base frame; None: the table.

        Returns
        -------
        ndarray, shape (N, 2)
            x, y on the plane, m.

        Raises
        ------
        InputError
            If ``z`` is not finite or a pixel's ray does not meet the plane in front of the camera.
        """
        z = self._plane(z)
        origin, direction = self.rays(_points(uv, 2, "pixels"))
        dz = direction[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = (z - origin[:, 2]) / dz
        bad = ~(np.isfinite(scale) & (scale > 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(f"pixel {np.round(_points(uv, 2, 'pixels')[k], 2).tolist()} does not see the "
                             f"plane z = {z:.4f} m in front of the camera")
        return origin[:, :2] + scale[:, None] * direction[:, :2]

    def table_to_pixel(self, xy: np.ndarray, z: float | None = None) -> np.ndarray:
        """Pixels of points on the horizontal plane at ``z``.

        Parameters
        ----------
        xy : ndarray, shape (N, 2)
            m on the plane.
        z : float or None
            As in :meth:`pixel_to_table`.

        Returns
        -------
        ndarray, shape (N, 2)
            Pixels.
        """
        xy = _points(xy, 2, "points")
        return self.point_to_pixel(np.column_stack([xy, np.full(len(xy), self._plane(z))]))

    def angle_to_table(self, uv: np.ndarray, angle: np.ndarray, z: float | None = None) -> np.ndarray:
        """Map image orientations to orientations on the plane at ``z``.

        Parameters
        ----------
        uv : ndarray, shape (N, 2)
            Where the orientations are measured, pixels.
        angle : ndarray, shape (N,)
            Direction in the image, rad, atan2(dv, du).
        z : float or None
            m, the plane's height; None: the table.

        Returns
        -------
        ndarray, shape (N,)
            Direction on the plane, rad, atan2(dy, dx).
        """
        uv = _points(uv, 2, "pixels")
        direction = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        step = 1e-3 * max(1.0, float(np.abs(uv).max(initial=1.0)))
        d = self.pixel_to_table(uv + step * direction, z) - self.pixel_to_table(uv, z)
        return np.arctan2(d[:, 1], d[:, 0])

    def angle_to_image(self, xy: np.ndarray, angle: np.ndarray, z: float | None = None) -> np.ndarray:
        """Inverse of :meth:`angle_to_table`.

        Parameters
        ----------
        xy : ndarray, shape (N, 2)
            Points on the plane, m.
        angle : ndarray, shape (N,)
            Direction on the plane, rad, atan2(dy, dx).
        z
            As in :meth:`angle_to_table`.

        Returns
        -------
        ndarray, shape (N,)
            Direction in the image, rad, atan2(dv, du).
        """
        xy = _points(xy, 2, "points")
        direction = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        d = self.table_to_pixel(xy + 1e-4 * direction, z) - self.table_to_pixel(xy, z)
        return np.arctan2(d[:, 1], d[:, 0])

    def metres_per_pixel(self, uv: np.ndarray | None = None, z: float | None = None) -> float:
        """Mean scale of the mapping near some pixels on the plane at ``z``.

        Parameters
        ----------
        uv : ndarray, shape (N, 2), or None
            Pixels; None: the origin pixel.
        z : float or None
            m, the plane's height; None: the table.

        Returns
        -------
        float
            m per pixel (the square root of the mapping's Jacobian determinant, averaged).
        """
        uv = np.zeros((1, 2)) if uv is None else _points(uv, 2, "pixels")
        xy = self.pixel_to_table(uv, z)
        J = np.stack([self.pixel_to_table(uv + [1.0, 0.0], z) - xy,
                      self.pixel_to_table(uv + [0.0, 1.0], z) - xy], axis=-1)
        return float(np.sqrt(np.abs(np.linalg.det(J))).mean())

    @property
    @abc.abstractmethod
    def table_to_image(self) -> np.ndarray:
        """Homography (3, 3) of the table plane: (x, y, 1) -> (u, v, 1) (undistorted pixels)."""

    @classmethod
    def from_dict(cls, data: dict, source: str = "camera") -> "Camera":
        """The camera of the ``camera.json`` layout.

        Parameters
        ----------
        data : dict
            A pinhole camera when its keys (K, dist, base_to_camera, image_size) are present,
            else the top view.
        source : str
            Names the origin in error messages.

        Returns
        -------
        Camera
            A PinholeCamera or a TopViewCamera.

        Raises
        ------
        InputError
            Naming ``source``, if ``data`` is no object or a field is missing or malformed.
        """
        if not isinstance(data, dict):
            raise InputError(f"{source}: a camera must be a JSON object, got {type(data).__name__}")
        try:
            if any(key in data for key in PINHOLE_KEYS):
                return PinholeCamera._from_dict(data)
            return TopViewCamera._from_dict(data)
        except InputError as error:
            raise InputError(f"{source}: {error}") from None

    @classmethod
    def load(cls, path: str | pathlib.Path) -> "Camera":
        """Read ``camera.json``.

        Parameters
        ----------
        path : str or pathlib.Path
            The file.

        Returns
        -------
        Camera

        Raises
        ------
        InputError
            Naming the file, if it is missing, not JSON or malformed.
        """
        path = pathlib.Path(path)
        if not path.is_file():
            raise InputError(f"{path}: camera file not found")
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError, UnicodeDecodeError) as error:
            raise InputError(f"{path}: not valid JSON: {error}") from None
        return Camera.from_dict(data, source=str(path))

    def save(self, path: str | pathlib.Path) -> None:
        """Write ``camera.json``.

        Parameters
        ----------
        path : str or pathlib.Path
            The file (overwritten).

        Raises
        ------
        InputError
            If the file cannot be written, naming it and the cause.
        """
        try:
            pathlib.Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        except OSError as error:
            raise InputError(f"{path}: cannot write the camera: {error.strerror or error}") from None


@dataclasses.dataclass(frozen=True)
class TopViewCamera(Camera):
    """An ideal top-view camera: a homography of the table plane, vertical rays.

    image_to_table : array, shape (3, 3)
        Homography from homogeneous pixels (u, v, 1) to homogeneous table points (x, y, 1).
    table_z : float
        Height of the table plane in the robot base frame, metres.
    """

    image_to_table: np.ndarray
    table_z: float = 0.0

    def __post_init__(self) -> None:
        H = np.asarray(self.image_to_table, dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)):
            raise InputError(f"image_to_table must be a finite 3x3 matrix, got {H.tolist()!r}")
        if abs(np.linalg.det(H)) < 1e-15:
            raise InputError("image_to_table is singular: it does not map the image onto the table")
        _check_table_z(self.table_z)
        object.__setattr__(self, "image_to_table", H)
        object.__setattr__(self, "table_z", float(self.table_z))

    @property
    def table_to_image(self) -> np.ndarray:
        return np.linalg.inv(self.image_to_table)

    def rays(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = _apply_homography(self.image_to_table, _points(uv, 2, "pixels"))
        origin = np.column_stack([xy, np.full(len(xy), self.table_z + 1.0)])
        return origin, np.tile([0.0, 0.0, -1.0], (len(xy), 1))

    def point_to_pixel(self, xyz: np.ndarray) -> np.ndarray:
        return _apply_homography(self.table_to_image, _points(xyz, 3, "points")[:, :2])

    def to_dict(self) -> dict:
        return {"image_to_table": self.image_to_table.tolist(), "table_z": float(self.table_z)}

    @classmethod
    def _from_dict(cls, data: dict) -> "TopViewCamera":
        if "image_to_table" not in data:
            raise InputError("needs a key 'image_to_table' (3x3 homography pixel -> table) or a pinhole "
                             "model (K, dist, base_to_camera)")
        try:
            H = np.asarray(data["image_to_table"], dtype=float)
            table_z = float(data.get("table_z", 0.0))
        except (TypeError, ValueError) as error:
            raise InputError(f"image_to_table/table_z are not numbers: {error}") from None
        return cls(H, table_z)


@dataclasses.dataclass(frozen=True)
class PinholeCamera(Camera):
    """A pinhole camera with OpenCV's lens distortion, placed in the robot base frame.

    K : array, shape (3, 3)               intrinsics [[fx, s, cx], [0, fy, cy], [0, 0, 1]], pixels
    dist : array, shape (D,)              distortion (k1, k2, p1, p2[, k3[, ...]]), D in 4, 5, 8, 12, 14
    base_to_camera : array, shape (4, 4)  rigid transform, x_cam = R x_base + t, metres
    table_z : float                       height of the table plane in the base frame, metres
    image_size : (width, height) or None  pixels
    """

    K: np.ndarray
    dist: np.ndarray
    base_to_camera: np.ndarray
    table_z: float = 0.0
    image_size: tuple[int, int] | None = None
    perspective = True

    def __post_init__(self) -> None:
        K = _finite(self.K, (3, 3), "K")
        if not (K[0, 0] > 0 and K[1, 1] > 0 and np.allclose(K[2], [0, 0, 1]) and K[1, 0] == 0):
            raise InputError(f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, got {K.tolist()}")
        dist = _finite(self.dist, None, "dist").reshape(-1)
        if len(dist) not in DIST_LENGTHS:
            raise InputError(f"dist must hold {', '.join(map(str, DIST_LENGTHS))} OpenCV coefficients "
                             f"(k1, k2, p1, p2, k3, ...), got {len(dist)}")
        T = _finite(self.base_to_camera, (4, 4), "base_to_camera")
        R = T[:3, :3]
        if not (np.allclose(T[3], [0, 0, 0, 1]) and np.allclose(R @ R.T, np.eye(3), atol=1e-6)
                and np.linalg.det(R) > 0):
            raise InputError("base_to_camera must be a rigid transform [[R, t], [0, 0, 0, 1]] with R a "
                             "rotation (orthonormal, det +1)")
        _check_table_z(self.table_z)
        size = self.image_size
        if size is not None:
            size = tuple(int(v) for v in np.asarray(size).reshape(-1))
            if len(size) != 2 or min(size) < 1:
                raise InputError(f"image_size must be [width, height] > 0, got {self.image_size!r}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "base_to_camera", T)
        object.__setattr__(self, "table_z", float(self.table_z))
        object.__setattr__(self, "image_size", size)
        if self.centre[2] <= self.table_z:
            raise InputError(f"the camera centre {np.round(self.centre, 4).tolist()} is not above the table "
                             f"plane z = {self.table_z}")

    @property
    def rotation(self) -> np.ndarray:
        """R (3, 3) of base_to_camera."""
        return self.base_to_camera[:3, :3]

    @property
    def centre(self) -> np.ndarray:
        """The optical centre in the base frame, (3,): -R^T t."""
        return -self.rotation.T @ self.base_to_camera[:3, 3]

    @property
    def image_to_table(self) -> np.ndarray:
        """Homography (3, 3) of the table plane: (u, v, 1) -> (x, y, 1) (undistorted pixels)."""
        return np.linalg.inv(self.table_to_image)

    @property
    def table_to_image(self) -> np.ndarray:
        R, t = self.rotation, self.base_to_camera[:3, 3]
        H = self.K @ np.column_stack([R[:, 0], R[:, 1], R[:, 2] * self.table_z + t])
        return H / H[2, 2]

    def rays(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        uv = _points(uv, 2, "pixels")
        normalised = cv2.undistortPointsIter(uv.reshape(-1, 1, 2), self.K, self.dist, None, None,
                                             _UNDISTORT).reshape(-1, 2)
        direction = np.column_stack([normalised, np.ones(len(uv))]) @ self.rotation  # R^T d, row-wise
        return np.tile(self.centre, (len(uv), 1)), direction

    def point_to_pixel(self, xyz: np.ndarray) -> np.ndarray:
        xyz = _points(xyz, 3, "points")
        depth = xyz @ self.rotation[2] + self.base_to_camera[2, 3]
        if np.any(depth <= 0):
            k = int(np.flatnonzero(depth <= 0)[0])
            raise InputError(f"point {np.round(xyz[k], 4).tolist()} is behind the camera")
        rvec, _ = cv2.Rodrigues(self.rotation)
        uv, _ = cv2.projectPoints(xyz.reshape(-1, 1, 3), rvec, self.base_to_camera[:3, 3], self.K, self.dist)
        return uv.reshape(-1, 2)

    def to_dict(self) -> dict:
        data = {"K": self.K.tolist(), "dist": self.dist.tolist(), "base_to_camera": self.base_to_camera.tolist(),
                "table_z": self.table_z, "image_to_table": self.image_to_table.tolist()}
        if self.image_size is not None:
            data["image_size"] = list(self.image_size)
        return data

    @classmethod
    def _from_dict(cls, data: dict) -> "PinholeCamera":
        missing = [key for key in ("K", "base_to_camera") if key not in data]
        if missing:
            raise InputError(f"a pinhole camera needs {missing} (and optionally dist, image_size)")
        try:
            return cls(K=np.asarray(data["K"], dtype=float),
                       dist=np.asarray(data.get("dist", [0.0] * 5), dtype=float),
                       base_to_camera=np.asarray(data["base_to_camera"], dtype=float),
                       table_z=float(data.get("table_z", 0.0)), image_size=data.get("image_size"))
        except (TypeError, ValueError) as error:
            raise InputError(f"pinhole camera fields are not numbers of the right shape: {error}") from None


def top_view_camera(origin_xy: tuple[float, float], metres_per_pixel: float,
                    swap_axes: bool = True, table_z: float = 0.0) -> TopViewCamera:
    """An ideal top-view camera: pixel (0, 0) at table point ``origin_xy``.

    Parameters
    ----------
    origin_xy : (float, float)
        m, the table point seen at pixel (0, 0).
    metres_per_pixel : float
        m, the scale.
    swap_axes : bool
        True (the usual mounting over a UR5 table): image u runs along -y of the base and image v
        along -x, i.e. the axes of image and table are swapped and mirrored.
    table_z : float
        m, the table plane's height in the base frame.

    Returns
    -------
    TopViewCamera
    """
    s = float(metres_per_pixel)
    x0, y0 = origin_xy
    if swap_axes:
        H = np.array([[0.0, -s, x0], [-s, 0.0, y0], [0.0, 0.0, 1.0]])
    else:
        H = np.array([[s, 0.0, x0], [0.0, s, y0], [0.0, 0.0, 1.0]])
    return TopViewCamera(H, table_z)


def look_at(eye: np.ndarray, target: np.ndarray, image_right: np.ndarray = (0.0, -1.0, 0.0)) -> np.ndarray:
    """base_to_camera (4, 4) of a camera at ``eye`` (3,) looking at ``target`` (3,), base frame.

    image_right : base direction (3,) the image's u axis leans towards (default -y: over a UR5
        table, u along -y and v along -x, as :func:`top_view_camera` with ``swap_axes``)
    """
    eye, target, right = (np.asarray(v, dtype=float) for v in (eye, target, image_right))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    x_axis = right - (right @ forward) * forward
    if np.linalg.norm(x_axis) < 1e-9:
        raise InputError("image_right must not be parallel to the viewing direction")
    x_axis /= np.linalg.norm(x_axis)
    R = np.stack([x_axis, np.cross(forward, x_axis), forward])       # rows: camera axes in the base
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, -R @ eye
    return T


MAX_TABLE_Z = 10.0   # m: a table plane farther from the robot base is a typo, not a cell


def _check_table_z(table_z: float) -> None:
    if not (np.isfinite(table_z) and abs(table_z) <= MAX_TABLE_Z):
        raise InputError(f"table_z must be a finite height within {MAX_TABLE_Z} m of the robot base, "
                         f"got {table_z!r}")


def _finite(value, shape: tuple[int, ...] | None, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if (shape is not None and array.shape != shape) or not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be a finite {'x'.join(map(str, shape or ('N',)))} array, got "
                         f"{array.tolist()!r}")
    return array


def _points(points: np.ndarray, width: int, name: str) -> np.ndarray:
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if p.ndim != 2 or p.shape[-1] != width:
        raise InputError(f"{name} must have shape (N, {width}), got {p.shape}")
    return p


def _apply_homography(H: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a homography. points : array, shape (N, 2) -> array, shape (N, 2)."""
    h = points @ H[:, :2].T + H[:, 2]
    return h[:, :2] / h[:, 2:3]
