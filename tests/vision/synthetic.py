"""Small synthetic top-view scenes for the vision tests: photographs warped onto a noisy table."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import skimage.data

from tplfd.vision.camera import top_view_camera

IMAGE_SIZE = (480, 640)                    # (H, W)
CAMERA = top_view_camera((0.75, 0.25), 0.0007)


def photo_patch(name: str, shape: tuple[int, int], corner: tuple[int, int] = (0, 0)) -> np.ndarray:
    """A crop of a scikit-image photograph, resized.  returns : array, shape (h, w, 3), uint8 BGR."""
    photo = getattr(skimage.data, name)()
    if photo.ndim == 2:
        photo = np.repeat(photo[:, :, None], 3, axis=2)
    v0, u0 = corner
    crop = photo[v0:v0 + photo.shape[0] // 2, u0:u0 + photo.shape[1] // 2]
    bgr = np.ascontiguousarray(crop[:, :, 2::-1])
    return cv2.resize(bgr, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)


def symmetric_patch(name: str, shape: tuple[int, int], mark: np.ndarray | None = None) -> np.ndarray:
    """A texture invariant under a half turn (left half + its 180 degree copy), with an optional mark
    pasted in the top-left corner that breaks the symmetry."""
    h, w = shape
    half = photo_patch(name, (h, w // 2))
    texture = np.concatenate([half, half[::-1, ::-1]], axis=1)
    if mark is not None:
        texture[4:4 + mark.shape[0], 4:4 + mark.shape[1]] = mark
    return np.ascontiguousarray(texture)


@dataclasses.dataclass(frozen=True)
class Placement:
    """A texture placed with its centre at ``center_uv`` (pixels), turned by ``angle`` (image radians)."""

    texture: np.ndarray
    center_uv: tuple[float, float]
    angle: float

    def object_to_image(self) -> np.ndarray:
        """Affine map, shape (2, 3), from texture-centred coordinates to image pixels."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        return np.array([[c, -s, self.center_uv[0]], [s, c, self.center_uv[1]]])

    def pose_on_table(self) -> tuple[np.ndarray, float]:
        """The object's pose on the table: centre (2,) metres and direction of its texture u axis."""
        center = CAMERA.pixel_to_table(np.array([self.center_uv]))[0]
        angle = CAMERA.angle_to_table(np.array([self.center_uv]), np.array([self.angle]))[0]
        return center, float(angle)


def render(placements: list[Placement], seed: int, background: np.ndarray | None = None) -> np.ndarray:
    """A noisy grey table with the placed textures.  returns : array, shape (H, W, 3), uint8."""
    rng = np.random.default_rng(seed)
    if background is None:
        smooth = cv2.GaussianBlur(rng.normal(0, 1, IMAGE_SIZE).astype(np.float32), (0, 0), 25)
        image = 120 + 40 * smooth / (np.abs(smooth).max() + 1e-9)
        image = np.repeat(image[:, :, None], 3, axis=2)
    else:
        image = background.astype(np.float32).copy()
    for placement in placements:
        h, w = placement.texture.shape[:2]
        M = placement.object_to_image() @ np.array([[1, 0, -(w - 1) / 2], [0, 1, -(h - 1) / 2], [0, 0, 1.0]])
        size = (IMAGE_SIZE[1], IMAGE_SIZE[0])
        warped = cv2.warpAffine(placement.texture.astype(np.float32), M, size, flags=cv2.INTER_LINEAR)
        mask = cv2.warpAffine(np.ones((h, w), np.float32), M, size, flags=cv2.INTER_LINEAR)[:, :, None]
        image = image * (1 - mask) + warped * mask
    image += rng.normal(0, 2.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def lead_in_object(placement: Placement, pos: np.ndarray, ang: float) -> np.ndarray:
    """A frame on the table (pos (2,), ang) expressed in the object's own table pose: (x, y, angle)."""
    center, angle = placement.pose_on_table()
    c, s = np.cos(angle), np.sin(angle)
    local = np.array([[c, s], [-s, c]]) @ (np.asarray(pos) - center)
    return np.array([local[0], local[1], (ang - angle + np.pi) % (2 * np.pi) - np.pi])
