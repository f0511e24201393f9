"""The ChArUco calibration board: its geometry and its detection in an image (OpenCV ``cv2.aruco``).

Board frame (OpenCV's): origin at the board's outer corner, x along its rows of squares, y along
its columns, z = x cross y into the printed face; lying face up on the table its z points down.
``board.json`` (written by ``tplfd sim calibration``, read by ``tplfd calibrate``)::

    {"squares": [9, 7], "square_m": 0.04, "marker_m": 0.03, "dictionary": "DICT_5X5_100"}
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import cv2
import numpy as np

from tplfd.errors import InputError


@dataclasses.dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board.

    squares : (columns along x, rows along y) of chessboard squares
    square_m, marker_m : side of a square and of the ArUco marker inside it, metres
    dictionary : name of the predefined ArUco dictionary (cv2.aruco.DICT_...)
    """

    squares: tuple[int, int] = (9, 7)
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        squares = tuple(int(v) for v in self.squares)
        if len(squares) != 2 or min(squares) < 3:
            raise InputError(f"board squares must be two whole numbers >= 3, got {self.squares!r}")
        if not 0 < self.marker_m < self.square_m:
            raise InputError(f"board needs 0 < marker_m < square_m, got {self.marker_m}, {self.square_m}")
        if not hasattr(cv2.aruco, self.dictionary):
            raise InputError(f"unknown ArUco dictionary {self.dictionary!r} (e.g. DICT_5X5_100)")
        object.__setattr__(self, "squares", squares)

    @property
    def size(self) -> tuple[float, float]:
        """Outer size (along x, along y), metres."""
        return self.squares[0] * self.square_m, self.squares[1] * self.square_m

    def board(self) -> "cv2.aruco.CharucoBoard":
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(self.squares, self.square_m, self.marker_m, dictionary)

    def corners(self) -> np.ndarray:
        """The inner chessboard corners in the board frame, array (N, 3), metres (index = corner id)."""
        return np.asarray(self.board().getChessboardCorners(), dtype=float).reshape(-1, 3)

    def image(self, px_per_square: int = 60) -> np.ndarray:
        """The printed board, uint8 (rows, columns) grey, one pixel ``square_m / px_per_square``."""
        w, h = (n * px_per_square for n in self.squares)
        return self.board().generateImage((w, h), marginSize=0, borderBits=1)

    def to_dict(self) -> dict:
        return {"squares": list(self.squares), "square_m": self.square_m, "marker_m": self.marker_m,
                "dictionary": self.dictionary}

    @classmethod
    def load(cls, path: str | pathlib.Path) -> "BoardSpec":
        """Read ``board.json``; a missing, malformed or impossible board is an InputError naming it."""
        path = pathlib.Path(path)
        try:
            data = json.loads(path.read_text())
            return cls(squares=tuple(data["squares"]), square_m=float(data["square_m"]),
                       marker_m=float(data["marker_m"]), dictionary=str(data.get("dictionary", cls.dictionary)))
        except FileNotFoundError:
            raise InputError(f"{path}: board file not found") from None
        except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
            raise InputError(f"{path}: not a board description ({error})") from None


@dataclasses.dataclass(frozen=True)
class BoardView:
    """The board's corners found in one image.

    source : the image's name;  ids : (N,) corner ids;  uv : (N, 2) pixels;  xyz : (N, 3) board frame
    """

    source: str
    ids: np.ndarray
    uv: np.ndarray
    xyz: np.ndarray


def detect_board(image: np.ndarray, spec: BoardSpec, source: str, min_corners: int = 6) -> BoardView:
    """The ChArUco corners (sub-pixel) of ``spec`` in an image (H, W) or (H, W, 3) uint8.

    A board not found, or fewer than ``min_corners`` corners, is an InputError naming ``source``.
    """
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    detector = cv2.aruco.CharucoDetector(spec.board())
    corners, ids, _, marker_ids = detector.detectBoard(grey)
    markers = 0 if marker_ids is None else len(marker_ids)
    found = 0 if ids is None else len(ids)
    if markers == 0:
        raise InputError(f"{source}: no ChArUco board ({spec.dictionary} markers) found in the image")
    if found < min_corners:
        raise InputError(f"{source}: only {found} board corners found ({markers} markers), {min_corners} needed: "
                         "is the whole board in view and sharp?")
    ids = ids.reshape(-1).astype(int)
    return BoardView(source, ids, corners.reshape(-1, 2).astype(float), spec.corners()[ids])
