"""The renderer of the simulated cell: table, parts at their poses and heights, shadows, light, noise.

The camera is a pinhole over the table by default (:func:`tplfd.sim.optics.pinhole_over_table`:
about 1 m above it, tilted, with mild barrel distortion) or the ideal top view (a homography of the table
plane, ``CellConfig(projection="top_view")``). Each part is a prism: its top face, textured, at its
height; its side walls, a darker shade of its edge, wherever the camera sees them (with a lamp from
the side, ``CellConfig.side_light``, the walls that face it brighter, up to brighter than the top
face); its shadow on the table. Parts are drawn from the one farthest from the camera's nadir to the nearest, so a tall
part hides what lies behind it. Through the top view heights only show in the shadows.
"""

from __future__ import annotations

import dataclasses
import functools

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.sim import looks
from tplfd.sim.hand import draw_hand
from tplfd.sim.objects import part, part_texture
from tplfd.sim.optics import PlaneMaps, cell_camera, plane_maps, visible_bounds
from tplfd.vision.camera import Camera, top_view_camera

PROJECTIONS = ("pinhole", "top_view")
TALLEST_PART = 0.10   # m: the table bounds are where the camera sees a point this high above the table
SIDE_SHADE = 0.55     # brightness of a part's side walls relative to the edge of its top face

@dataclasses.dataclass(frozen=True)
class CellConfig:
    """The simulated work cell.

    Parameters
    ----------
    image_size : (int, int)
        (H, W) pixels of the camera, at least 32 x 32.
    metres_per_pixel : float
        m, resolution of the textures on the table (and of the ideal top view).
    origin_xy : (float, float)
        Table point (x, y) of pixel (0, 0) of the ideal top view, m in the robot base frame; its
        image u runs along -y and v along -x (as over a UR5 table). The pinhole looks at the
        centre of that view.
    table_seed : int
        Seed of the table's texture (the same table in every scene).
    shadow_slope : (float, float)
        (du, dv) shadow offset in top-view pixels per pixel of part height (light from the side).
    shadow_strength : float
        Darkening at the core of a shadow, 0..1.
    light_variation : float
        Relative spread of the brightness between scenes and across one image, in [0, 0.5).
    noise_sigma : float
        Sensor noise, grey levels (std).
    projection : {"pinhole", "top_view"}
        "pinhole": a real camera (1 m above the table, tilted 8 degrees, mild barrel distortion,
        parts seen at their heights); "top_view": the ideal camera.
    camera_height : float
        m, the pinhole's height above the table, in [0.2, 5].
    camera_tilt_deg : float
        Degrees, its optical axis' angle from the vertical, in [0, 45].
    camera_azimuth_deg : float
        Degrees, the side it leans from (direction from the view's centre to the camera, from +x).
    camera_focal_px : float
        fx = fy, pixels.
    camera_distortion : tuple of float
        OpenCV distortion coefficients (k1, k2, p1, p2, k3), 4, 5, 8, 12 or 14 of them.
    look : {"textured", "plain", "mixed"}
        The parts' look: "plain" is one matte colour each (tplfd.sim.looks).
    table : {"wood", "stone", "brick"}
        The table top.
    scene_light : float
        Spread of the light between scenes, in [0, 0.5): brightness x (1 +- it), colour
        temperature +- half of it.
    side_light : float
        Strength of a low lamp from the side, in [0, 2], at an azimuth drawn per scene: a side
        wall's brightness relative to the edge of its top face is SIDE_SHADE + side_light x cos(angle
        between the wall's outward normal and the lamp), at least SIDE_SHADE; 0 (the default) no
        lamp, 1 a wall facing the lamp 1.55 x as bright as its top face's edge.
    side_light_azimuth_deg : float or None
        Degrees, where the side lamp stands (from +x, towards +y); None (the default): drawn
        uniformly per scene.

    Raises
    ------
    InputError
        Naming the field, if one is out of range.
    """

    image_size: tuple[int, int] = (720, 960)
    metres_per_pixel: float = 0.73e-3
    origin_xy: tuple[float, float] = (0.75, 0.35)
    table_seed: int = 7
    shadow_slope: tuple[float, float] = (0.35, 0.25)
    shadow_strength: float = 0.45
    light_variation: float = 0.08
    noise_sigma: float = 2.0
    projection: str = "pinhole"
    camera_height: float = 1.0
    camera_tilt_deg: float = 8.0
    camera_azimuth_deg: float = 200.0
    camera_focal_px: float = 1200.0
    camera_distortion: tuple[float, ...] = (-0.05, 0.01, 0.0, 0.0, 0.0)
    look: str = "textured"
    table: str = "wood"
    scene_light: float = 0.1
    side_light: float = 0.0
    side_light_azimuth_deg: float | None = None

    def __post_init__(self) -> None:
        looks.check_look(self.look, self.table)
        if not 0 <= self.scene_light < 0.5:
            raise InputError(f"scene_light must be in [0, 0.5), got {self.scene_light}")
        if not 0 <= self.side_light <= 2:
            raise InputError(f"side_light must be in [0, 2], got {self.side_light}")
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
        if self.projection not in PROJECTIONS:
            raise InputError(f"projection must be one of {PROJECTIONS}, got {self.projection!r}")
        if not 0.2 <= self.camera_height <= 5.0 or not 0 <= self.camera_tilt_deg <= 45:
            raise InputError(f"camera_height must be in [0.2, 5] m and camera_tilt_deg in [0, 45], got "
                             f"{self.camera_height}, {self.camera_tilt_deg}")
        if not self.camera_focal_px > 0 or len(self.camera_distortion) not in (4, 5, 8, 12, 14):
            raise InputError(f"camera_focal_px must be > 0 and camera_distortion hold 4, 5, 8, 12 or 14 "
                             f"OpenCV coefficients, got {self.camera_focal_px}, {self.camera_distortion!r}")
        object.__setattr__(self, "image_size", tuple(int(v) for v in self.image_size))
        object.__setattr__(self, "camera_distortion", tuple(float(v) for v in self.camera_distortion))

    @property
    def camera(self) -> Camera:
        """The cell's camera: what camera.json of a simulated folder holds (the true model)."""
        return cell_camera(self)

    @property
    def table_bounds(self) -> np.ndarray:
        """Table region the camera sees, parts up to TALLEST_PART included, array (2, 2):
        [[x_min, x_max], [y_min, y_max]], metres."""
        return visible_bounds(self.camera, self.image_size, TALLEST_PART)


@functools.lru_cache(maxsize=2)
def _table(config: CellConfig) -> np.ndarray:
    """The bare table as the camera sees it (float32, read-only): its texture laid on the table plane."""
    maps = plane_maps(config)
    s = config.metres_per_pixel
    x_max, y_max = maps.p0[..., 0].max() + 2 * s, maps.p0[..., 1].max() + 2 * s
    shape = (int(np.ceil((x_max - maps.p0[..., 0].min()) / s)) + 2,
             int(np.ceil((y_max - maps.p0[..., 1].min()) / s)) + 2)
    if config.projection == "top_view":   # the texture's frame is the image itself, as it always was
        x_max, y_max, shape = *config.origin_xy, config.image_size
    texture = looks.table_look(config.table, shape, config.table_seed).astype(np.float32)
    frame = top_view_camera((x_max, y_max), s)
    table = _remap(texture, frame.table_to_pixel(maps.p0.reshape(-1, 2)).reshape(maps.p0.shape),
                   cv2.BORDER_REFLECT)
    table.setflags(write=False)
    return table


def _remap(texture: np.ndarray, coords: np.ndarray, border: int, value: float = 0.0) -> np.ndarray:
    """Texture looked up at pixel coordinates (h, w, 2) (column, row), bilinear."""
    return cv2.remap(texture, coords[..., 0].astype(np.float32), coords[..., 1].astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=border, borderValue=value)


def _texture_coords(points: np.ndarray, shape: tuple[int, int], size: tuple[float, float],
                    pose: np.ndarray) -> np.ndarray:
    """Texture pixels (column, row) (..., 2) of table points (..., 2) on a part at ``pose``
    (texture columns along the part's +x, rows along its -y)."""
    h, w = shape
    x, y, theta = pose
    c, s = np.cos(theta), np.sin(theta)
    dx, dy = points[..., 0] - x, points[..., 1] - y
    local_x, local_y = c * dx + s * dy, -s * dx + c * dy
    return np.stack([local_x * w / size[0] + 0.5 * (w - 1), -local_y * h / size[1] + 0.5 * (h - 1)], axis=-1)


@dataclasses.dataclass
class _Layer:
    """A part as the camera sees it, in an image window.

    window : (rows, cols) slices;  colour : (h, w, 3) premultiplied by coverage;  coverage : (h, w);
    top : (h, w) coverage of the top face alone;  shadow : (h, w) its shadow on the table
    """

    window: tuple[slice, slice]
    colour: np.ndarray
    coverage: np.ndarray
    shadow: np.ndarray


def _part_layer(kind: str, pose: np.ndarray, config: CellConfig, maps: PlaneMaps,
                lamp: np.ndarray | None = None) -> _Layer | None:
    """Part ``kind`` at ``pose`` (x, y, theta) drawn through the camera, or None if out of view.

    lamp : (2,) unit vector on the table towards the side lamp (``config.side_light``), or None
    """
    spec = part(kind)
    texture, alpha = part_texture(kind, config.metres_per_pixel, config.look)
    size = (spec.length, spec.width)
    window = _window(spec, pose, config, maps)
    if window is None:
        return None
    top = _remap(alpha, _texture_coords(maps.at(spec.height, window), alpha.shape, size, pose), cv2.BORDER_CONSTANT)
    colour = _remap(texture.astype(np.float32), _texture_coords(maps.at(spec.height, window), alpha.shape, size, pose),
                    cv2.BORDER_REPLICATE) * top[..., None]
    drift = np.abs(maps.dp[window]).max(initial=0.0) * spec.height / config.metres_per_pixel
    sides = np.zeros_like(top)
    slope = _alpha_slope(alpha) if lamp is not None else None
    inward = np.zeros((*top.shape, 2), np.float32)      # the alpha's slope summed over the wall's heights
    for h in np.linspace(0.0, spec.height, int(np.ceil(drift)) + 1)[:-1] if drift > 0.25 else []:
        coords = _texture_coords(maps.at(h, window), alpha.shape, size, pose)
        sides = np.maximum(sides, _remap(alpha, coords, cv2.BORDER_CONSTANT))
        if slope is not None:
            inward += _remap(slope, coords, cv2.BORDER_CONSTANT)
    sides *= 1.0 - top
    shade = SIDE_SHADE if slope is None else _wall_shade(inward, pose[2], lamp, config.side_light)
    colour += (sides * shade)[..., None] * _edge_colour(texture, alpha)
    # the shadow: the footprint moved away from the light, on the table
    shift = spec.height * np.array([-config.shadow_slope[1], -config.shadow_slope[0]])
    shadow = _remap(alpha, _texture_coords(maps.p0[window] - shift, alpha.shape, size, pose), cv2.BORDER_CONSTANT)
    return _Layer(window, colour, top + sides, shadow)


def _alpha_slope(alpha: np.ndarray) -> np.ndarray:
    """The slope of the (blurred) footprint along the part's local x and y, (h, w, 2) float32: it points
    inwards, across the outline (texture columns run along +x, rows along -y)."""
    outside = cv2.BORDER_CONSTANT           # nothing beyond the texture (a box's alpha fills it)
    soft = cv2.GaussianBlur(alpha.astype(np.float32), (0, 0), 1.5, borderType=outside)
    return np.dstack([cv2.Sobel(soft, cv2.CV_32F, 1, 0, borderType=outside),
                      -cv2.Sobel(soft, cv2.CV_32F, 0, 1, borderType=outside)])


def _wall_shade(inward: np.ndarray, theta: float, lamp: np.ndarray, strength: float) -> np.ndarray:
    """Brightness (h, w) of side-wall pixels relative to the top face's edge under a lamp from the side:
    SIDE_SHADE + strength x max(0, cos) of the angle between the wall's outward normal (minus
    ``inward``, (h, w, 2) in the part's frame) and ``lamp`` (2,) on the table."""
    c, s = np.cos(theta), np.sin(theta)
    nx, ny = -(c * inward[..., 0] - s * inward[..., 1]), -(s * inward[..., 0] + c * inward[..., 1])
    facing = (nx * lamp[0] + ny * lamp[1]) / np.maximum(np.hypot(nx, ny), 1e-6)
    return SIDE_SHADE + strength * np.maximum(facing, 0.0)


def _edge_colour(texture: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Mean colour (3,) of the texture along the outline of its top face."""
    inner = cv2.erode((alpha > 0.5).astype(np.uint8), np.ones((5, 5), np.uint8))
    rim = (alpha > 0.5) & (inner == 0)
    return texture[rim].mean(axis=0) if rim.any() else texture.reshape(-1, 3).mean(axis=0)


def _window(spec, pose: np.ndarray, config: CellConfig, maps: PlaneMaps) -> tuple[slice, slice] | None:
    """Image window (rows, cols) that holds the part, its sides and its shadow, or None."""
    camera = config.camera
    shift = spec.height * (1.0 + np.abs(np.array(config.shadow_slope)).max())
    corners = spec.corners(pose)
    grown = np.concatenate([corners + [dx, dy] for dx in (-shift, shift) for dy in (-shift, shift)])
    z = camera.table_z
    try:
        uv = np.concatenate([camera.table_to_pixel(grown, z), camera.table_to_pixel(corners, z + spec.height)])
    except InputError:   # behind the camera: not seen
        return None
    H, W = config.image_size
    pad = 3
    u0, v0 = np.floor(uv.min(axis=0)).astype(int) - pad
    u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + pad
    u0, v0, u1, v1 = max(0, u0), max(0, v0), min(W, u1), min(H, v1)
    if u0 >= u1 or v0 >= v1:
        return None
    return slice(v0, v1), slice(u0, u1)


def _layers(task, poses: dict[str, np.ndarray], config: CellConfig,
            lamp: np.ndarray | None = None) -> list[tuple[int, _Layer]]:
    """(index in task.part_names, layer) of every rigid part in view, the farthest from the nadir first
    (``lamp``: as :func:`_part_layer`)."""
    maps = plane_maps(config)
    camera = config.camera
    found = []
    for index, (name, kind) in enumerate(task.kinds.items()):
        pose = np.asarray(poses[name], dtype=float)
        if part(kind).shape == "hand":
            continue
        layer = _part_layer(kind, pose, config, maps, lamp)
        if layer is None:
            continue
        # |dp| grows with the distance from the nadir: the farthest part is drawn first
        u, v = np.clip(np.round(camera.table_to_pixel(pose[None, :2])[0]), 0, np.array(config.image_size[::-1]) - 1)
        found.append((-float(np.linalg.norm(maps.dp[int(v), int(u)])), index, layer))
    return [(index, layer) for _, index, layer in sorted(found, key=lambda f: (f[0], f[1]))]


def render_scene(task, poses: dict[str, np.ndarray], rng: np.random.Generator,
                 config: CellConfig = CellConfig(), hand_boxes: list | None = None) -> np.ndarray:
    """Render the scene of ``task`` with its parts at ``poses``.

    Parameters
    ----------
    task : Task
        Which parts (and clutter) the scene holds.
    poses : dict of str to ndarray, shape (3,)
        The pose (x, y in m, theta in rad) of every part and clutter item of the task.
    rng : numpy.random.Generator
        Lighting, noise, the hand's finger pose.
    config : CellConfig
        The cell: camera, table, looks, light.
    hand_boxes : list or None
        If a list, the box (u0, v0, u1, v1), ndarray shape (4,), pixels, of every hand drawn is
        appended to it: the hand detector's ground truth (:func:`tplfd.sim.hand.draw_hand`'s box of
        the skin pixels).

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        The image, BGR.

    Raises
    ------
    InputError
        If ``poses`` lacks one of the task's items.
    """
    missing = [name for name in task.part_names if name not in poses]
    if missing:
        raise InputError(f"poses lack part(s) {missing} of task {task.name!r}")
    camera = config.camera
    H, W = config.image_size
    image = _table(config).copy()
    lamp = None
    if config.side_light > 0:              # its own generator: the scene's other draws are unchanged
        azimuth = (np.radians(config.side_light_azimuth_deg) if config.side_light_azimuth_deg is not None
                   else rng.spawn(1)[0].uniform(0.0, 2 * np.pi))
        lamp = np.array([np.cos(azimuth), np.sin(azimuth)])
    layers = _layers(task, poses, config, lamp)
    shadow = np.zeros((H, W), np.float32)
    for _, layer in layers:
        shadow[layer.window] = np.maximum(shadow[layer.window], layer.shadow)
    shadow = cv2.GaussianBlur(shadow, (0, 0), 4.0)
    image *= 1.0 - config.shadow_strength * shadow[:, :, None]
    for _, layer in layers:
        region = image[layer.window]
        region *= 1.0 - layer.coverage[..., None]
        region += layer.colour
    canvas = np.clip(image, 0, 255).astype(np.uint8)
    for name, kind in task.kinds.items():
        spec = part(kind)
        if spec.shape != "hand":
            continue
        pose = np.asarray(poses[name], dtype=float)
        z = camera.table_z + spec.height
        centre = camera.table_to_pixel(pose[None, :2], z)[0]
        angle = float(camera.angle_to_image(pose[None, :2], np.array([pose[2]]), z)[0])
        box = draw_hand(canvas, centre, spec.length / camera.metres_per_pixel(centre[None], z), angle, rng=rng)
        if hand_boxes is not None:
            hand_boxes.append(box)
    return _light_and_noise(canvas, rng, config)


def label_image(task, poses: dict[str, np.ndarray], config: CellConfig = CellConfig()) -> np.ndarray:
    """Which part covers each pixel: the ground truth of a rendered scene.

    Parameters
    ----------
    task, poses, config
        As in :func:`render_scene`.

    Returns
    -------
    ndarray of int16, shape (H, W)
        The index into ``task.part_names`` of the part seen at each pixel (more than half
        covered, its top face or its sides), -1 for the table. The hand is left out (it has no
        fixed outline; :func:`tplfd.sim.hand.draw_hand` returns its box).
    """
    labels = np.full(config.image_size, -1, np.int16)
    for index, layer in _layers(task, poses, config):
        labels[layer.window][layer.coverage > 0.5] = index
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
    image = looks.scene_light(canvas.astype(np.float32) * gain[:, :, None], rng, config.scene_light)
    image += rng.normal(0.0, config.noise_sigma, image.shape).astype(np.float32)
    return np.clip(image, 0, 255).astype(np.uint8)
