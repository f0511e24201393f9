"""The top-view renderer of the simulated cell: table, parts at their poses, shadows, light, noise.

The camera is ideal (a homography of the table plane, :func:`tplfd.vision.camera.top_view_camera`):
a part's top face is drawn where its pose (x, y, theta) on the table says, so the pixel -> table
mapping of camera.json recovers it exactly; heights only show in the shadows.
"""

from __future__ import annotations

import dataclasses
import functools

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.sim.hand import draw_hand
from tplfd.sim.objects import part, part_texture
from tplfd.sim.textures import table_texture
from tplfd.vision.camera import Camera, top_view_camera


@dataclasses.dataclass(frozen=True)
class CellConfig:
    """The simulated work cell.

    image_size : (H, W) pixels of the top-view camera
    metres_per_pixel : its resolution on the table
    origin_xy : table point (x, y) of pixel (0, 0), metres in the robot base frame; image u runs
        along -y and v along -x (the axes are swapped, as over a UR5 table)
    table_seed : seed of the table's texture (the same table in every scene)
    shadow_slope : (du, dv) shadow offset in pixels per pixel of part height (light from the side)
    shadow_strength : darkening at the core of a shadow, 0..1
    light_variation : relative spread of the brightness between scenes and across one image
    noise_sigma : sensor noise, grey levels (std)
    """

    image_size: tuple[int, int] = (720, 960)
    metres_per_pixel: float = 0.73e-3
    origin_xy: tuple[float, float] = (0.75, 0.35)
    table_seed: int = 7
    shadow_slope: tuple[float, float] = (0.35, 0.25)
    shadow_strength: float = 0.45
    light_variation: float = 0.08
    noise_sigma: float = 2.0

    def __post_init__(self) -> None:
        H, W = self.image_size
        if H < 32 or W < 32:
            raise InputError(f"image_size must be at least 32x32 pixels, got {self.image_size!r}")
        if not 1e-5 <= self.metres_per_pixel <= 1e-2:
            raise InputError(f"metres_per_pixel must be in [1e-5, 1e-2], got {self.metres_per_pixel}")
        if not 0 <= self.shadow_strength <= 1 or not 0 <= self.light_variation < 0.5:
            raise InputError(f"shadow_strength must be in [0, 1] and light_variation in [0, 0.5), got "
                             f"{self.shadow_strength}, {self.light_variation}")
        if self.noise_sigma < 0:
            raise InputError(f"noise_sigma must be >= 0, got {self.noise_sigma}")

    @property
    def camera(self) -> Camera:
        """The cell's camera (pixel <-> table homography)."""
        return top_view_camera(self.origin_xy, self.metres_per_pixel, swap_axes=True)

    @property
    def table_bounds(self) -> np.ndarray:
        """Table region seen by the camera, array (2, 2): [[x_min, x_max], [y_min, y_max]], metres."""
        H, W = self.image_size
        corners = self.camera.pixel_to_table(np.array([[0, 0], [W - 1, H - 1]], float))
        return np.sort(corners.T, axis=1)


@functools.lru_cache(maxsize=4)
def _table(config: CellConfig) -> np.ndarray:
    table = table_texture(config.image_size, config.table_seed).astype(np.float32)
    table.setflags(write=False)
    return table


def _texture_to_image(camera: Camera, shape: tuple[int, int], size: tuple[float, float],
                      pose: np.ndarray) -> np.ndarray:
    """Homography (3, 3) from a part's texture pixels (columns +x, rows -y) to image pixels."""
    h, w = shape
    lx, ly = size[0] / w, size[1] / h
    texture_to_part = np.array([[lx, 0, -0.5 * (w - 1) * lx], [0, -ly, 0.5 * (h - 1) * ly], [0, 0, 1]])
    x, y, theta = pose
    c, s = np.cos(theta), np.sin(theta)
    part_to_table = np.array([[c, -s, x], [s, c, y], [0, 0, 1]])
    return camera.table_to_image @ part_to_table @ texture_to_part


def _warp_part(name: str, pose: np.ndarray, config: CellConfig, camera: Camera):
    """A part's texture and alpha warped into its image window.

    returns : (v0, u0) window origin, texture (h, w, 3) float32, alpha (h, w) float32, or None if
        the part lies outside the image
    """
    spec = part(name)
    texture, alpha = part_texture(name, config.metres_per_pixel)
    M = _texture_to_image(camera, alpha.shape, (spec.length, spec.width), pose)
    corners = camera.table_to_pixel(spec.corners(pose))
    H, W = config.image_size
    pad = 3
    u0, v0 = np.floor(corners.min(axis=0)).astype(int) - pad
    u1, v1 = np.ceil(corners.max(axis=0)).astype(int) + pad
    u0, v0, u1, v1 = max(0, u0), max(0, v0), min(W, u1), min(H, v1)
    if u0 >= u1 or v0 >= v1:
        return None
    window = np.array([[1, 0, -u0], [0, 1, -v0], [0, 0, 1]]) @ M
    size = (int(u1 - u0), int(v1 - v0))
    warped = cv2.warpPerspective(texture, window, size, flags=cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
    mask = cv2.warpPerspective(alpha, window, size, flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return (v0, u0), warped, mask


def render_scene(task, poses: dict[str, np.ndarray], rng: np.random.Generator,
                 config: CellConfig = CellConfig()) -> np.ndarray:
    """Render the scene of ``task`` with its parts at ``poses``.

    task : tplfd.sim.tasks.Task            which parts (and clutter) the scene holds
    poses : dict name -> (3,) x, y, theta  the pose of every part and clutter item of the task
    rng : numpy Generator                  lighting, noise, the hand's finger pose
    returns : image, shape (H, W, 3), uint8 BGR
    """
    missing = [name for name in task.part_names if name not in poses]
    if missing:
        raise InputError(f"poses lack part(s) {missing} of task {task.name!r}")
    camera = config.camera
    H, W = config.image_size
    image = _table(config).copy()
    shadow = np.zeros((H, W), np.float32)
    layers = []
    hands = []
    for name, kind in task.kinds.items():
        pose = np.asarray(poses[name], dtype=float)
        spec = part(kind)
        if spec.shape == "hand":
            hands.append((pose, spec))
            continue
        warped = _warp_part(kind, pose, config, camera)
        if warped is None:
            continue
        layers.append(warped)
        (v0, u0), _, mask = warped
        # shadow: the footprint shifted away from the light, softer for taller parts
        lift = spec.height / config.metres_per_pixel
        du, dv = (int(round(lift * k)) for k in config.shadow_slope)
        h, w = mask.shape
        sv0, su0 = min(H, max(0, v0 + dv)), min(W, max(0, u0 + du))
        sv1, su1 = min(H, v0 + dv + h), min(W, u0 + du + w)
        if sv0 < sv1 and su0 < su1:
            piece = mask[sv0 - v0 - dv:sv1 - v0 - dv, su0 - u0 - du:su1 - u0 - du]
            shadow[sv0:sv1, su0:su1] = np.maximum(shadow[sv0:sv1, su0:su1], piece)
    shadow = cv2.GaussianBlur(shadow, (0, 0), 4.0)
    image *= 1.0 - config.shadow_strength * shadow[:, :, None]
    for (v0, u0), warped, mask in layers:
        h, w = mask.shape
        region = image[v0:v0 + h, u0:u0 + w]
        region += mask[:, :, None] * (warped - region)
    canvas = np.clip(image, 0, 255).astype(np.uint8)
    for pose, spec in hands:
        centre = camera.table_to_pixel(pose[None, :2])[0]
        angle = float(camera.angle_to_image(pose[None, :2], np.array([pose[2]]))[0])
        draw_hand(canvas, centre, spec.length / config.metres_per_pixel, angle, rng=rng)
    return _light_and_noise(canvas, rng, config)


def label_image(task, poses: dict[str, np.ndarray], config: CellConfig = CellConfig()) -> np.ndarray:
    """Which part covers each pixel: the ground truth of a rendered scene.

    returns : array, shape (H, W), int16: the index into ``task.part_names`` of the part seen at
        each pixel (more than half covered), -1 for the table. The hand is left out (it has no
        fixed outline; :func:`tplfd.sim.hand.draw_hand` returns its box).
    """
    camera = config.camera
    labels = np.full(config.image_size, -1, np.int16)
    for index, (name, kind) in enumerate(task.kinds.items()):
        if part(kind).shape == "hand":
            continue
        warped = _warp_part(kind, np.asarray(poses[name], dtype=float), config, camera)
        if warped is None:
            continue
        (v0, u0), _, mask = warped
        h, w = mask.shape
        labels[v0:v0 + h, u0:u0 + w][mask > 0.5] = index
    return labels


def _light_and_noise(canvas: np.ndarray, rng: np.random.Generator, config: CellConfig) -> np.ndarray:
    """Scene-to-scene brightness, a smooth light gradient, a faint vignette and sensor noise."""
    H, W = config.image_size
    vv, uu = np.mgrid[0:H, 0:W].astype(np.float32)
    direction = rng.normal(size=2)
    direction /= np.linalg.norm(direction) + 1e-12
    ramp = (direction[0] * (uu / W - 0.5) + direction[1] * (vv / H - 0.5))
    vignette = ((uu / W - 0.5) ** 2 + (vv / H - 0.5) ** 2)
    gain = (1.0 + config.light_variation * (rng.uniform(-1, 1) + ramp) - 0.15 * vignette)
    image = canvas.astype(np.float32) * gain[:, :, None]
    image += rng.normal(0.0, config.noise_sigma, image.shape).astype(np.float32)
    return np.clip(image, 0, 255).astype(np.uint8)
