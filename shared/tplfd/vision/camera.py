"""The top-view camera: pixel (u, v) <-> table (x, y) in the robot base frame, by a homography.

``camera.json`` of a demonstration folder holds::

    {"image_to_table": [[...], [...], [...]],   # 3x3, (u, v, 1) -> (x, y, 1) up to scale, metres
     "table_z": 0.0}                            # height of the table plane in the base frame

Orientations are mapped by the local Jacobian of the homography, so a rotation in the image is the
right rotation on the table even when the axes are swapped or mirrored.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np

from tplfd.errors import InputError


@dataclasses.dataclass(frozen=True)
class Camera:
    """A calibrated top-view camera.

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
        if not np.isfinite(self.table_z):
            raise InputError(f"table_z must be finite, got {self.table_z!r}")
        object.__setattr__(self, "image_to_table", H)

    @property
    def table_to_image(self) -> np.ndarray:
        """Inverse homography, shape (3, 3): table (x, y, 1) -> pixel (u, v, 1)."""
        return np.linalg.inv(self.image_to_table)

    def pixel_to_table(self, uv: np.ndarray) -> np.ndarray:
        """Map pixels to table points.  uv : array, shape (N, 2) -> xy : array, shape (N, 2)."""
        return _apply_homography(self.image_to_table, uv)

    def table_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Map table points to pixels.  xy : array, shape (N, 2) -> uv : array, shape (N, 2)."""
        return _apply_homography(self.table_to_image, xy)

    def angle_to_table(self, uv: np.ndarray, angle: np.ndarray) -> np.ndarray:
        """Map image orientations to table orientations.

        uv : array, shape (N, 2)      where the orientations are measured, pixels
        angle : array, shape (N,)     direction in the image, radians, atan2(dv, du)
        returns : array, shape (N,)   direction on the table, radians, atan2(dy, dx)
        """
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        direction = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        step = 1e-3 * max(1.0, float(np.abs(uv).max(initial=1.0)))
        xy0 = self.pixel_to_table(uv)
        xy1 = self.pixel_to_table(uv + step * direction)
        d = xy1 - xy0
        return np.arctan2(d[:, 1], d[:, 0])

    def angle_to_image(self, xy: np.ndarray, angle: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`angle_to_table`: xy (N, 2) table points, angle (N,) -> (N,) image radians."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        direction = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        uv0 = self.table_to_pixel(xy)
        uv1 = self.table_to_pixel(xy + 1e-4 * direction)
        d = uv1 - uv0
        return np.arctan2(d[:, 1], d[:, 0])

    def metres_per_pixel(self, uv: np.ndarray | None = None) -> float:
        """Mean scale of the mapping near ``uv`` (default: the origin pixel), metres per pixel."""
        uv = np.zeros((1, 2)) if uv is None else np.atleast_2d(np.asarray(uv, dtype=float))
        J = np.stack([self.pixel_to_table(uv + [1.0, 0.0]) - self.pixel_to_table(uv),
                      self.pixel_to_table(uv + [0.0, 1.0]) - self.pixel_to_table(uv)], axis=-1)
        return float(np.sqrt(np.abs(np.linalg.det(J))).mean())

    def to_dict(self) -> dict:
        """JSON-serialisable form, the layout of ``camera.json``."""
        return {"image_to_table": self.image_to_table.tolist(), "table_z": float(self.table_z)}

    @classmethod
    def from_dict(cls, data: dict, source: str = "camera") -> "Camera":
        """Build from the ``camera.json`` layout; ``source`` names the origin in error messages."""
        if not isinstance(data, dict) or "image_to_table" not in data:
            raise InputError(f"{source}: needs a key 'image_to_table' (3x3 homography pixel -> table)")
        try:
            H = np.asarray(data["image_to_table"], dtype=float)
            table_z = float(data.get("table_z", 0.0))
        except (TypeError, ValueError) as error:
            raise InputError(f"{source}: image_to_table/table_z are not numbers: {error}") from None
        try:
            return cls(H, table_z)
        except InputError as error:
            raise InputError(f"{source}: {error}") from None

    @classmethod
    def load(cls, path: str | pathlib.Path) -> "Camera":
        """Read ``camera.json``; a missing or malformed file is an InputError naming it."""
        path = pathlib.Path(path)
        if not path.is_file():
            raise InputError(f"{path}: camera file not found (a demonstration folder needs camera.json)")
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise InputError(f"{path}: not valid JSON: {error}") from None
        return cls.from_dict(data, source=str(path))

    def save(self, path: str | pathlib.Path) -> None:
        """Write ``camera.json``."""
        pathlib.Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")


def top_view_camera(origin_xy: tuple[float, float], metres_per_pixel: float,
                    swap_axes: bool = True, table_z: float = 0.0) -> Camera:
    """An ideal top-view camera: pixel (0, 0) at table point ``origin_xy``.

    With ``swap_axes`` (the usual mounting over a UR5 table) image u runs along -y of the base and
    image v along -x, i.e. the axes of image and table are swapped and mirrored.
    """
    s = float(metres_per_pixel)
    x0, y0 = origin_xy
    if swap_axes:
        H = np.array([[0.0, -s, x0], [-s, 0.0, y0], [0.0, 0.0, 1.0]])
    else:
        H = np.array([[s, 0.0, x0], [0.0, s, y0], [0.0, 0.0, 1.0]])
    return Camera(H, table_z)


def _apply_homography(H: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a homography. points : array, shape (N, 2) -> array, shape (N, 2)."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if p.shape[-1] != 2:
        raise InputError(f"points must have shape (N, 2), got {p.shape}")
    h = p @ H[:, :2].T + H[:, 2]
    return h[:, :2] / h[:, 2:3]
