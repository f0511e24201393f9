"""Camera calibration from ChArUco board images: intrinsics, the pose over the table, table -> base.

    views = [detect_board(image, spec, name) for name, image in images]
    result = calibrate(views, table_view, spec, touched=read_touched("touched.csv"))
    result.camera.save("camera.json")
    result = calibrate_images("table.png", ["view_01.png", ...], spec, touched="touched.csv")  # the files

1. Intrinsics and distortion (k1, k2, p1, p2, k3) by ``cv2.calibrateCamera`` over every view (the
   board at several slants: a board only ever flat on the table cannot tell the focal length from
   the distance), or fixed ones given.
2. The board's pose in the camera from the view of it lying on the table (``cv2.solvePnP``, refined
   by Levenberg-Marquardt).
3. The board's pose in the robot base frame: fitted to corners the tool touched in teach mode (3 or
   more, not on one line; a 3-D rigid fit checks they lie on one level board, then the board's yaw
   and place are fitted level, at the touched points' mean height), or its origin and yaw given.
4. base_to_camera = board_to_camera . base_to_board; the table plane is the board's.

Figures: the reprojection error (RMS px) of the intrinsics over all views and of the table view;
the table-point error: the table view's corners seen through the final camera on the table plane
against where the board placement puts them (mean / worst, mm); with touched points, how far each
lies from the fitted board. Accuracy on simulated boards: docs/camera.md.
"""

from __future__ import annotations

import csv
import dataclasses
import pathlib

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.vision.board import BoardSpec, BoardView, detect_board
from tplfd.vision.camera import Camera, PinholeCamera

MIN_VIEWS = 3                 # views for intrinsics
TOUCH_TOLERANCE = 0.002       # m: a touched point farther from the fitted board is an error
MAX_REPROJECTION = 2.0        # px RMS of the table view: worse is a wrong pose (or intrinsics)
LEVEL_TOLERANCE_DEG = 3.0     # the touched board must lie level within this


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A calibrated camera and its figures.

    Parameters
    ----------
    camera : PinholeCamera
        The calibrated camera.
    rms_views : float
        px, RMS reprojection of the intrinsics fit over its views (nan when intrinsics were given).
    rms_table : float
        px, RMS reprojection of the table view.
    table_error : (float, float)
        m, (mean, worst): the table view's corners seen on the table plane against where the
        board placement puts them.
    touch_residuals : ndarray, shape (N,)
        m, distance of each touched point from the fitted board (empty without touched points).
    """

    camera: PinholeCamera
    rms_views: float
    rms_table: float
    table_error: tuple[float, float]
    touch_residuals: np.ndarray

    def lines(self) -> list[str]:
        """The figures as ``tplfd calibrate`` prints them.

        Returns
        -------
        list of str
            Intrinsics (with their reprojection when fitted), the pose over the table, the table
            points' error (mm) and, with touched points, their residuals (mm).
        """
        lines = []
        if np.isfinite(self.rms_views):
            lines.append(f"intrinsics: reprojection {self.rms_views:.3f} px RMS over the views")
        K = self.camera.K
        lines.append(f"  fx {K[0, 0]:.1f} fy {K[1, 1]:.1f} cx {K[0, 2]:.1f} cy {K[1, 2]:.1f} px, dist "
                     + ", ".join(f"{v:.4f}" for v in self.camera.dist))
        lines.append(f"pose over the table: reprojection {self.rms_table:.3f} px RMS; camera centre "
                     f"{np.round(self.camera.centre, 4).tolist()} m, table z {self.camera.table_z:.4f} m")
        lines.append(f"table points over the board's corners: {self.table_error[0] * 1e3:.3f} mm mean, "
                     f"{self.table_error[1] * 1e3:.3f} mm worst")
        if len(self.touch_residuals):
            lines.append("touched points off the fitted board (mm): "
                         + ", ".join(f"{r * 1e3:.2f}" for r in self.touch_residuals))
        return lines


def read_touched(path: str | pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    """Touched board corners from a CSV with header corner,x,y,z (corner id, tool point in the base, m).

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file (touched.csv).

    Returns
    -------
    ids : ndarray, shape (N,), int
        The board's corner ids.
    points : ndarray, shape (N, 3)
        m, the tool point on each, in the robot base frame.

    Raises
    ------
    InputError
        If the file cannot be read, lacks the header, or a row is malformed (naming file and row).
    """
    path = pathlib.Path(path)
    try:
        with open(path, newline="") as file:
            rows = list(csv.reader(file))
    except OSError as error:
        raise InputError(f"{path}: cannot read the touched points: {error.strerror or error}") from None
    if not rows or [c.strip() for c in rows[0]] != ["corner", "x", "y", "z"]:
        raise InputError(f"{path}: needs the header corner,x,y,z (board corner id, tool point in metres)")
    ids, points = [], []
    for number, row in enumerate(rows[1:], start=2):
        try:
            corner, *xyz = row
            point = [float(v) for v in xyz]
            if len(point) != 3 or not np.all(np.isfinite(point)):
                raise ValueError("needs three finite coordinates")
            ids.append(int(corner))
            points.append(point)
        except ValueError as error:
            raise InputError(f"{path}: row {number} {row!r} is not corner,x,y,z: {error}") from None
    return np.array(ids, dtype=int), np.array(points, dtype=float).reshape(-1, 3)


def board_on_table(origin_xy: tuple[float, float], theta: float, table_z: float) -> np.ndarray:
    """board_to_base of a board lying face up, origin at ``origin_xy``, x axis at ``theta``.

    Parameters
    ----------
    origin_xy : (float, float)
        m, the board's origin on the table, base frame.
    theta : float
        rad, the board's x axis about the vertical.
    table_z : float
        m, the table's height.

    Returns
    -------
    ndarray, shape (4, 4)
        board_to_base (the board's z axis points into the table).
    """
    c, s = np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])   # board z into the table
    T[:3, 3] = [*origin_xy, table_z]
    return T


def board_from_touches(spec: BoardSpec, ids: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """board_to_base fitted to touched corners (Kabsch in 3-D to check level, then yaw and place).

    Parameters
    ----------
    spec : BoardSpec
        The board.
    ids : ndarray, shape (N,), int
        The touched corners' ids.
    points : ndarray, shape (N, 3)
        m, the tool point on each, base frame.

    Returns
    -------
    board_to_base : ndarray, shape (4, 4)
        The board lying level at the points' mean height.
    residuals : ndarray, shape (N,)
        m, each point's distance from the fitted board.

    Raises
    ------
    InputError
        For fewer than 3 points, an unknown corner id, points on one line, a board more than
        ``LEVEL_TOLERANCE_DEG`` off level, or a point off the fitted board by more than
        ``TOUCH_TOLERANCE`` (naming it).
    """
    corners = spec.corners()
    if len(ids) < 3:
        raise InputError(f"{len(ids)} touched points: at least 3 board corners (not on one line) are needed")
    unknown = [int(i) for i in ids if not 0 <= i < len(corners)]
    if unknown:
        raise InputError(f"touched corner id(s) {unknown} do not exist: the board has corners 0..{len(corners) - 1}")
    src = corners[ids]
    if np.linalg.svd(src[:, :2] - src[:, :2].mean(axis=0), compute_uv=False)[-1] < 0.25 * spec.square_m:
        raise InputError(f"the touched corners {ids.tolist()} lie on one line: touch 3 corners spanning the board")
    # the fit in 3-D tells touched points that do not belong to one flat board ...
    src_c, dst_c = src - src.mean(axis=0), points - points.mean(axis=0)
    U, _, Vt = np.linalg.svd(dst_c.T @ src_c)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    tilt = np.degrees(np.arccos(np.clip(-R[2, 2], -1.0, 1.0)))
    if tilt > LEVEL_TOLERANCE_DEG:
        raise InputError(f"the touched points put the board {tilt:.1f} deg off level (face up on the table "
                         f"expected): check the corner ids and their order on the board")
    # ... and the board lies on the table: level, so only its yaw and place are fitted (2-D Procrustes)
    a = src_c[:, 0] + 1j * src_c[:, 1]
    b = dst_c[:, 0] - 1j * dst_c[:, 1]          # board y runs along theta - 90 deg: mirrored in the base
    theta = float(np.angle(np.sum(np.conj(a) * b)))
    T = board_on_table((0.0, 0.0), -theta, float(points[:, 2].mean()))
    T[:2, 3] = points[:, :2].mean(axis=0) - (T[:3, :3] @ src.mean(axis=0))[:2]
    residuals = np.linalg.norm(src @ T[:3, :3].T + T[:3, 3] - points, axis=1)
    worst = int(np.argmax(residuals))
    if residuals[worst] > TOUCH_TOLERANCE:
        raise InputError(f"touched point {worst + 1} (corner {int(ids[worst])}) lies {residuals[worst] * 1e3:.1f} mm "
                         f"off the board the other points fit (tolerance {TOUCH_TOLERANCE * 1e3:.0f} mm): a wrong "
                         "corner id, or the tool not on the corner?")
    return T, residuals


def _rms(views: list[BoardView], K, dist, rvecs, tvecs) -> float:
    errors = [cv2.projectPoints(v.xyz, r, t, K, dist)[0].reshape(-1, 2) - v.uv for v, r, t in zip(views, rvecs, tvecs)]
    return float(np.sqrt(np.mean(np.concatenate(errors) ** 2) * 2))


def intrinsics(views: list[BoardView], image_size: tuple[int, int],
               fit_k3: bool = False) -> tuple[np.ndarray, np.ndarray, float]:
    """The intrinsics from views of the board at several slants (``cv2.calibrateCamera``).

    Parameters
    ----------
    views : list of BoardView
        At least ``MIN_VIEWS``, at different slants.
    image_size : (int, int)
        px, (width, height).
    fit_k3 : bool
        Fit the sixth-order radial term too (off: k3 = 0, for a lens of mild distortion, whose k3
        the views cannot tell from k2).

    Returns
    -------
    K : ndarray, shape (3, 3)
        The camera matrix, px.
    dist : ndarray, shape (5,)
        k1, k2, p1, p2, k3.
    rms : float
        px, the RMS reprojection over the views.

    Raises
    ------
    InputError
        For fewer than ``MIN_VIEWS`` views.
    """
    if len(views) < MIN_VIEWS:
        raise InputError(f"{len(views)} board view(s): intrinsics need at least {MIN_VIEWS} views of the board at "
                         "different slants (or give fixed intrinsics)")
    flags = 0 if fit_k3 else cv2.CALIB_FIX_K3
    _, K, dist, rvecs, tvecs = cv2.calibrateCamera([v.xyz.astype(np.float32) for v in views],
                                                   [v.uv.astype(np.float32) for v in views], image_size, None, None,
                                                   flags=flags)
    return K, dist.reshape(-1), _rms(views, K, dist, rvecs, tvecs)


def board_in_camera(view: BoardView, K: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
    """The board's pose in the camera from one view (solvePnP, refined by Levenberg-Marquardt).

    Parameters
    ----------
    view : BoardView
        The board's corners in one image.
    K : ndarray, shape (3, 3)
        The camera matrix, px.
    dist : ndarray, shape (D,)
        Distortion coefficients (OpenCV's order).

    Returns
    -------
    board_to_camera : ndarray, shape (4, 4)
        m.
    rms : float
        px, its RMS reprojection.

    Raises
    ------
    InputError
        Naming the view, if its corners lie on one line, solvePnP finds no pose, or the pose
        reprojects worse than ``MAX_REPROJECTION``.
    """
    spread = np.linalg.svd(view.xyz[:, :2] - view.xyz[:, :2].mean(axis=0), compute_uv=False)
    if spread[-1] < 1e-3:
        raise InputError(f"{view.source}: the board corners found lie on one line: the pose is singular")
    ok, rvec, tvec = cv2.solvePnP(view.xyz, view.uv, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise InputError(f"{view.source}: solvePnP found no pose of the board")
    rvec, tvec = cv2.solvePnPRefineLM(view.xyz, view.uv, K, dist, rvec, tvec)
    rms = _rms([view], K, dist, [rvec], [tvec])
    if not np.isfinite(rms) or rms > MAX_REPROJECTION:
        raise InputError(f"{view.source}: the board's pose reprojects with {rms:.2f} px RMS (over "
                         f"{MAX_REPROJECTION} px): wrong intrinsics, or a board that is not flat?")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cv2.Rodrigues(rvec)[0], tvec.reshape(3)
    return T, rms


def calibrate(views: list[BoardView], table: BoardView, spec: BoardSpec, image_size: tuple[int, int],
              board_to_base: np.ndarray | None = None, touched: tuple[np.ndarray, np.ndarray] | None = None,
              fixed: tuple[np.ndarray, np.ndarray] | None = None, fit_k3: bool = False) -> Calibration:
    """The camera from board views (the steps: the module's docstring).

    Parameters
    ----------
    views : list of BoardView
        The slanted views for the intrinsics (the table view is added to them).
    table : BoardView
        The board lying on the table.
    spec : BoardSpec
        The board.
    image_size : (int, int)
        px, (width, height).
    board_to_base : ndarray, shape (4, 4), optional
        The board's placement on the table; or give ``touched``.
    touched : (ndarray, ndarray), optional
        (ids (N,), points (N, 3) m) touched corners (:func:`board_from_touches`).
    fixed : (ndarray, ndarray), optional
        (K (3, 3), dist (D,)) intrinsics to keep, instead of fitting them.
    fit_k3 : bool
        See :func:`intrinsics`.

    Returns
    -------
    Calibration

    Raises
    ------
    InputError
        If both or neither of ``board_to_base`` and ``touched`` are given, the calibrated camera is
        not valid, or from :func:`board_from_touches`, :func:`intrinsics`, :func:`board_in_camera`.
    """
    if (board_to_base is None) == (touched is None):
        raise InputError("give the board's placement either by its origin on the table or by touched corners")
    residuals = np.zeros(0)
    if touched is not None:
        board_to_base, residuals = board_from_touches(spec, *touched)
    if fixed is not None:
        K, dist = (np.asarray(a, float) for a in fixed)
        rms_views = float("nan")
    else:
        K, dist, rms_views = intrinsics([*views, table], image_size, fit_k3)
    board_to_camera, rms_table = board_in_camera(table, K, dist)
    base_to_camera = board_to_camera @ np.linalg.inv(board_to_base)
    # keep R exactly orthonormal after the products
    U, _, Vt = np.linalg.svd(base_to_camera[:3, :3])
    base_to_camera[:3, :3] = U @ Vt
    table_z = float(board_to_base[2, 3])
    try:
        camera = PinholeCamera(K, dist, base_to_camera, table_z, image_size)
    except InputError as error:
        raise InputError(f"{table.source}: the calibrated camera is not valid: {error}") from None
    seen = camera.pixel_to_table(table.uv)
    placed = (table.xyz @ board_to_base[:3, :3].T + board_to_base[:3, 3])[:, :2]
    error = np.linalg.norm(seen - placed, axis=1)
    return Calibration(camera, rms_views, rms_table, (float(error.mean()), float(error.max())), residuals)


def calibrate_images(table_image: str | pathlib.Path, views: list[str | pathlib.Path], spec: BoardSpec,
                     touched: str | pathlib.Path | None = None,
                     board_origin: tuple[float, float, float] | None = None, table_z: float = 0.0,
                     intrinsics_file: str | pathlib.Path | None = None, fit_k3: bool = False) -> Calibration:
    """:func:`calibrate` on image files (what ``tplfd calibrate`` runs): read, detect the board, calibrate.

    Parameters
    ----------
    table_image : str or pathlib.Path
        The board lying on the table.
    views : list of str or pathlib.Path
        The slanted views (for the intrinsics).
    spec : BoardSpec
        The board.
    touched : str or pathlib.Path, optional
        touched.csv (:func:`read_touched`); or give ``board_origin``.
    board_origin : (float, float, float), optional
        The board's origin x, y (m) and yaw theta (rad) on the table.
    table_z : float
        m, the table's height (with ``board_origin``).
    intrinsics_file : str or pathlib.Path, optional
        A pinhole camera.json whose K and dist are kept.
    fit_k3 : bool
        See :func:`intrinsics`.

    Returns
    -------
    Calibration
        Of the table image and the views, their board corners detected by
        :func:`tplfd.vision.board.detect_board`.

    Raises
    ------
    InputError
        For an intrinsics file without pinhole intrinsics, an unreadable image, images of
        different sizes, a board not found in one (each named), both or neither placement, a
        table height not finite, or a failure of :func:`calibrate`.
    """
    from tplfd.demos import read_image

    fixed = None
    if intrinsics_file is not None:
        given = Camera.load(intrinsics_file)
        if not given.perspective:
            raise InputError(f"{intrinsics_file}: holds no pinhole intrinsics (K, dist)")
        fixed = (given.K, given.dist)
    names = [str(table_image), *map(str, views)]
    images = {name: read_image(pathlib.Path(name)) for name in names}
    sizes = {image.shape[:2] for image in images.values()}
    if len(sizes) != 1:
        raise InputError(f"the images differ in size ({sorted(sizes)}): one camera, one size")
    height, width = sizes.pop()
    found = {name: detect_board(image, spec, name) for name, image in images.items()}
    if (touched is None) == (board_origin is None):
        raise InputError("give the board's placement either by its origin on the table or by touched corners")
    if not np.isfinite(table_z):
        raise InputError(f"the table's height must be finite, got {table_z}")
    points = read_touched(touched) if touched is not None else None
    placement = None if points is not None else board_on_table(board_origin[:2], board_origin[2], table_z)
    return calibrate([found[name] for name in names[1:]], found[names[0]], spec, (width, height),
                     board_to_base=placement, touched=points, fixed=fixed, fit_k3=fit_k3)
