"""The calibration scene of the simulated cell: a ChArUco board seen through the cell's camera.

    summary = simulate_calibration("calib", n_views=8, seed=0)
    tplfd calibrate calib/table.png calib/view_*.png --board calib/board.json --touched calib/touched.csv

The board is held at a slant in front of the camera for the intrinsics (``view_XX.png``), then laid
flat on the table (``table.png``) where the tool touches some of its corners in teach mode
(``touched.csv``: corner id and tool point, with the touch's error). The folder's ``camera.json``
is the true camera, ``placement.json`` the board's true origin on the table.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import pathlib

import cv2
import numpy as np

from tplfd.calibration import board_on_table
from tplfd.demos import write_image, writing
from tplfd.errors import InputError
from tplfd.sim.optics import plane_maps, view_centre
from tplfd.sim.scene import CellConfig, _light_and_noise, _remap, _table
from tplfd.vision.board import BoardSpec

PAPER_MARGIN = 0.02      # m of white paper around the squares
TEXELS_PER_SQUARE = 80
TOUCH_NOISE = 0.0002     # m, std of a touched point (the tool placed on a corner by hand)


@dataclasses.dataclass(frozen=True)
class _Paper:
    """The printed board with its white margin: texture (h, w) float32 and its texels per metre."""

    texture: np.ndarray
    per_metre: float


def _paper(spec: BoardSpec) -> _Paper:
    margin = int(round(PAPER_MARGIN / spec.square_m * TEXELS_PER_SQUARE))
    printed = cv2.copyMakeBorder(spec.image(TEXELS_PER_SQUARE), margin, margin, margin, margin,
                                 cv2.BORDER_CONSTANT, value=255)
    printed = cv2.GaussianBlur(printed.astype(np.float32), (0, 0), 0.6)   # the print's own blur
    return _Paper(printed * 0.9 + 10.0, TEXELS_PER_SQUARE / spec.square_m)


def render_board(board_to_base: np.ndarray, rng: np.random.Generator, spec: BoardSpec = BoardSpec(),
                 config: CellConfig = CellConfig()) -> np.ndarray:
    """The board at pose ``board_to_base`` (4, 4) over the table, as the cell's camera sees it.

    returns : image, shape (H, W, 3), uint8 BGR
    """
    maps = plane_maps(config)
    paper = _paper(spec)
    image = _table(config).copy()
    window = _board_window(board_to_base, spec, config)
    if window is not None:
        R, c = board_to_base[:3, :3], board_to_base[:3, 3]
        normal = R[:, 2]
        # each pixel's ray: the table point p0 and, per metre up, dp (tplfd.sim.optics)
        p0 = maps.p0[window]
        origin = np.dstack([p0, np.full(p0.shape[:2], config.camera.table_z)])
        direction = np.dstack([maps.dp[window], np.ones(p0.shape[:2])])
        with np.errstate(divide="ignore", invalid="ignore"):
            s = ((c - origin) @ normal) / (direction @ normal)
        local = (origin + s[..., None] * direction - c) @ R                   # (h, w, 3) board frame
        coords = local[..., :2] * paper.per_metre + (PAPER_MARGIN * paper.per_metre - 0.5)
        coords[~np.isfinite(coords)] = -1e6
        grey = _remap(paper.texture, coords, cv2.BORDER_CONSTANT, -1.0)
        region = image[window]
        on_board = grey >= 0
        region[on_board] = grey[on_board, None]
    return _light_and_noise(np.clip(image, 0, 255).astype(np.uint8), rng, config)


def _board_window(board_to_base: np.ndarray, spec: BoardSpec, config: CellConfig) -> tuple[slice, slice] | None:
    """Image window (rows, cols) that holds the board's paper, or None when it is out of view."""
    sides = [(-PAPER_MARGIN, spec.size[0] + PAPER_MARGIN), (-PAPER_MARGIN, spec.size[1] + PAPER_MARGIN)]
    edge = np.linspace(0.0, 1.0, 9)
    outline = [(x, y) for x in sides[0] for y in sides[1]]
    outline += [(sides[0][0] + f * (sides[0][1] - sides[0][0]), y) for f in edge for y in sides[1]]
    outline += [(x, sides[1][0] + f * (sides[1][1] - sides[1][0])) for f in edge for x in sides[0]]
    points = np.array([[x, y, 0.0, 1.0] for x, y in outline]) @ board_to_base.T
    uv = config.camera.point_to_pixel(points[:, :3])
    H, W = config.image_size
    u0, v0 = np.maximum(np.floor(uv.min(axis=0)).astype(int) - 4, 0)
    u1, v1 = np.minimum(np.ceil(uv.max(axis=0)).astype(int) + 4, [W, H])
    if u0 >= u1 or v0 >= v1:
        return None
    return slice(v0, v1), slice(u0, u1)


def _held_pose(rng: np.random.Generator, spec: BoardSpec, config: CellConfig) -> np.ndarray:
    """A board held at a slant (15-40 degrees) above the table, anywhere in view: partly out of the
    image too (ChArUco corners are identified one by one), so the views reach the image's corners,
    where the distortion is strongest."""
    camera = config.camera
    W, H = config.image_size[1], config.image_size[0]
    cx, cy = view_centre(config)
    corners = np.column_stack([spec.corners(), np.ones(len(spec.corners()))])
    for _ in range(500):
        T = board_on_table((0.0, 0.0), rng.uniform(-np.pi, np.pi), camera.table_z)
        axis = rng.normal(size=2)
        axis = np.array([*axis / np.linalg.norm(axis), 0.0])
        tilt = cv2.Rodrigues(axis * np.radians(rng.uniform(15, 40)))[0]
        T[:3, :3] = tilt @ T[:3, :3]
        centre = np.array([cx + rng.uniform(-0.2, 0.2), cy + rng.uniform(-0.26, 0.26), camera.table_z
                           + rng.uniform(0.08, 0.3)])
        T[:3, 3] = centre - T[:3, :3] @ np.array([*spec.size, 0.0]) / 2
        points = corners @ T.T
        if points[:, 2].min() < camera.table_z + 0.03:
            continue
        uv = camera.point_to_pixel(points[:, :3])
        inside = (uv.min(axis=1) > 5) & (uv[:, 0] < W - 5) & (uv[:, 1] < H - 5)
        if inside.mean() >= 0.5:
            return T
    raise InputError("no slanted board pose fits in the camera's view: is the board larger than the view?")


@dataclasses.dataclass(frozen=True)
class CalibrationScene:
    """What :func:`simulate_calibration` wrote: the folder, the images, the board's true placement."""

    out_dir: pathlib.Path
    views: list[str]
    table: str
    placement: tuple[float, float, float]

    def __str__(self) -> str:
        x, y, theta = self.placement
        return (f"calibration: {len(self.views)} slanted views and the board on the table at ({x:.3f}, {y:.3f}) m, "
                f"{np.degrees(theta):.1f} deg, 4 touched corners -> {self.out_dir}")


def simulate_calibration(out_dir: str | pathlib.Path, n_views: int = 12, seed: int = 0,
                         config: CellConfig = CellConfig(), spec: BoardSpec = BoardSpec()) -> CalibrationScene:
    """Write the calibration folder (see the module's docstring); deterministic for a seed.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The folder (made if missing): view_XX.png, table.png, touched.csv, board.json,
        placement.json, camera.json.
    n_views : int
        Slanted views of the board, for the intrinsics.
    seed : int
        The board's poses, the touches' noise and the images' noise.
    config : CellConfig
        The simulated cell: its camera renders the board and is written as camera.json.
    spec : BoardSpec
        The ChArUco board.

    Returns
    -------
    CalibrationScene
        The folder, the image names and the board's true placement (x, y in m, theta in rad).

    Raises
    ------
    InputError
        If ``n_views`` is negative, no slanted pose fits in the view, or the folder or a file
        cannot be written (naming it and the cause).
    """
    if n_views < 0:
        raise InputError(f"n_views must be >= 0, got {n_views}")
    out = pathlib.Path(out_dir)
    with writing(out, "the folder"):
        out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng([seed, 7])
    views = []
    for k in range(n_views):
        name = f"view_{k + 1:02d}.png"
        write_image(out / name, render_board(_held_pose(rng, spec, config), rng, spec, config))
        views.append(name)
    cx, cy = view_centre(config)
    theta = float(rng.uniform(-0.3, 0.3))
    T = board_on_table((0.0, 0.0), theta, config.camera.table_z)
    middle = T[:3, :3] @ np.array([*spec.size, 0.0]) / 2
    T[:3, 3] = [cx + rng.uniform(-0.03, 0.03) - middle[0], cy + rng.uniform(-0.03, 0.03) - middle[1],
                config.camera.table_z]
    write_image(out / "table.png", render_board(T, rng, spec, config))
    corners = spec.corners()
    columns = spec.squares[0] - 1                 # the four outer corners of the grid of inner corners
    ids = np.array([0, columns - 1, len(corners) - columns, len(corners) - 1])
    touched = (np.column_stack([corners[ids], np.ones(len(ids))]) @ T.T)[:, :3]
    touched += rng.normal(0.0, TOUCH_NOISE, touched.shape)
    with writing(out / "touched.csv", "the touched corners"), open(out / "touched.csv", "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["corner", "x", "y", "z"])
        writer.writerows([[int(i), *(f"{v:.6f}" for v in p)] for i, p in zip(ids, touched)])
    with writing(out / "board.json", "the board"):
        (out / "board.json").write_text(json.dumps(spec.to_dict(), indent=2) + "\n")
    placement = (float(T[0, 3]), float(T[1, 3]), theta)
    with writing(out / "placement.json", "the board's placement"):
        (out / "placement.json").write_text(json.dumps({"origin_xy": placement[:2], "theta": theta,
                                                        "table_z": config.camera.table_z}, indent=2) + "\n")
    config.camera.save(out / "camera.json")
    return CalibrationScene(out, views, "table.png", placement)
