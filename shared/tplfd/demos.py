"""The demonstration folder: the user-facing contract between recording and teaching.

::

    DEMO_DIR/
      camera.json      {"image_to_table": 3x3 homography pixel (u, v, 1) -> table (x, y, 1), metres,
                        "table_z": height of the table plane in the robot base frame}, or a pinhole:
                       {"K", "dist", "base_to_camera", "image_size", "table_z"} (tplfd.vision.camera;
                       `tplfd calibrate` writes it)
      demo_01.png      top-view image of the scene at demonstration time (any OpenCV-readable image)
      demo_01.csv      the demonstrated path, header t,x,y,z,g (seconds, metres in the robot base
                       frame, gripper 0 open / 1 closed), at least two rows, time increasing; or
                       t,x,y,z,yaw,g with the tool's yaw about the vertical (radians, base frame,
                       0 = MotionConfig.tool_rpy; no NaN, no jump over pi between rows)
      demo_02.png ...  as many demonstrations as recorded (the paper's default is 5)
    and, for evaluation (written by the simulator):
      scene_01.png ... new scenes, truth_01.csv ... the path a perfect reproduction gives in each,
      truth.json       {"task": name, "relevant": [parts the path is defined in],
                        "demos": {"demo_01": {part: [x, y, theta]}}, "scenes": {"scene_01": ...}}

Every malformed input is an :class:`~tplfd.errors.InputError` naming the file and the problem.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import pathlib
import re

import cv2
import numpy as np

from tplfd import limits
from tplfd.errors import InputError
from tplfd.vision.camera import Camera
from tplfd.vision.image import decode_image

PATH_COLUMNS = ("t", "x", "y", "z", "g")
YAW_FILE_COLUMNS = ("t", "x", "y", "z", "yaw", "g")   # a file with yaw; in arrays yaw is column 5
YAW = 5                                                # the yaw's column in a (T, 6) path array
ARRAY_COLUMNS = (*PATH_COLUMNS, "yaw")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


@dataclasses.dataclass
class DemoSet:
    """The demonstrations of one folder, in the order of their numbers.

    Parameters
    ----------
    camera : Camera
        The folder's camera.json.
    images : list of ndarray, shape (H, W, 3), uint8
        BGR, one per demonstration.
    paths : list of ndarray, shape (T_m, 5) or (T_m, 6)
        Columns t (s), x, y, z (m), g, and the yaw (rad) last if the file has one.
    names : list of str
        E.g. "demo_01".
    path_files, image_files : list of pathlib.Path
        Where each came from.
    """

    camera: Camera
    images: list[np.ndarray]
    paths: list[np.ndarray]
    names: list[str]
    path_files: list[pathlib.Path]
    image_files: list[pathlib.Path]


@dataclasses.dataclass
class SceneSet:
    """New scenes with the paths a perfect reproduction gives (the simulator's evaluation set).

    Parameters
    ----------
    camera : Camera
        The folder's camera.json.
    images : list of ndarray, shape (H, W, 3), uint8
        BGR, one per scene.
    truths : list of ndarray, shape (T_s, 5) or (T_s, 6)
        The truth path of each scene, columns as a demonstration's.
    names : list of str
        E.g. "scene_01".
    task : str
        The task name from truth.json.
    relevant : list of str
        The parts the task's path is defined in.
    poses : dict of str to dict of str to ndarray, shape (3,)
        Demonstration or scene name -> part -> x, y (m), theta (rad).
    """

    camera: Camera
    images: list[np.ndarray]
    truths: list[np.ndarray]
    names: list[str]
    task: str
    relevant: list[str]
    poses: dict[str, dict[str, np.ndarray]]


def load_path_csv(path: str | pathlib.Path) -> np.ndarray:
    """Read a path file with header ``t,x,y,z,g`` or ``t,x,y,z,yaw,g``.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    ndarray, shape (T, 5) or (T, 6)
        Columns t (s), x, y, z (m), g, and the yaw (rad) last, so that column 4 is always the
        gripper; T >= 2, time strictly increasing, gripper in [0, 1], yaw finite without a jump
        over pi between rows.

    Raises
    ------
    InputError
        Naming the file (and the line), if it is unreadable, too large or malformed.
    """
    path = pathlib.Path(path)
    try:
        limits.check_count(str(path), path.stat().st_size, limits.MAX_PATH_FILE_BYTES, "bytes")
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: cannot read the path file: {error}") from None
    lines = [line for line in lines if line.strip()]
    limits.check_count(str(path), len(lines) - 1, limits.MAX_PATH_POINTS, "rows")
    header = tuple(c.strip().lower() for c in lines[0].split(",")) if lines else ()
    if header not in (PATH_COLUMNS, YAW_FILE_COLUMNS):
        raise InputError(f"{path}: header must be {','.join(PATH_COLUMNS)} or "
                         f"{','.join(YAW_FILE_COLUMNS)}, got "
                         f"{lines[0].strip() if lines else 'an empty file'!r}")
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            raise InputError(f"{path}, line {number}: expected {len(header)} values "
                             f"{','.join(header)}, got {len(cells)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise InputError(f"{path}, line {number}: not numeric: {line.strip()!r}") from None
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    if header == YAW_FILE_COLUMNS:
        data = data[:, [0, 1, 2, 3, 5, 4]]                   # file t,x,y,z,yaw,g -> array ..., g, yaw
    _check_path(data, str(path))
    return data


def _check_path(data: np.ndarray, source: str) -> None:
    """Validate a path array (T, 5) or (T, 6) (yaw last); errors name ``source`` and the row."""
    if data.ndim != 2 or data.shape[1] not in (5, 6):
        raise InputError(f"{source}: a path must have shape (T, 5) (t, x, y, z, g) or (T, 6) "
                         f"(t, x, y, z, g, yaw), got {data.shape}")
    if data.shape[0] < 2:
        raise InputError(f"{source}: a path needs at least 2 rows, got {data.shape[0]}")
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise InputError(f"{source}: value {ARRAY_COLUMNS[col]} of row {row + 1} is {data[row, col]} "
                         f"(NaN or infinite)")
    steps = np.diff(data[:, 0])
    if (steps <= 0).any():
        row = int(np.argmax(steps <= 0))
        raise InputError(f"{source}: time must increase strictly, but row {row + 2} has t = "
                         f"{data[row + 1, 0]} after t = {data[row, 0]}")
    g = data[:, 4]
    if ((g < 0) | (g > 1)).any():
        raise InputError(f"{source}: gripper state g must lie in [0, 1] (0 open, 1 closed), got "
                         f"{g[(g < 0) | (g > 1)][0]}")
    if data.shape[1] == 6:
        jumps = np.abs(np.diff(data[:, YAW])) > np.pi
        if jumps.any():
            row = int(np.argmax(jumps))
            raise InputError(f"{source}: yaw jumps by more than pi between rows {row + 1} and "
                             f"{row + 2} ({data[row, YAW]:.4f} -> {data[row + 1, YAW]:.4f} rad): "
                             f"write the yaw unwrapped (continuous)")


def write_path_csv(path: str | pathlib.Path, data: np.ndarray) -> None:
    """Write a path file.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file written.
    data : ndarray, shape (T, 5) or (T, 6)
        t, x, y, z, g (header ``t,x,y,z,g``), or t, x, y, z, g, yaw (header ``t,x,y,z,yaw,g``).

    Raises
    ------
    InputError
        If ``data`` is not a valid path (the checks of :func:`load_path_csv`), or the file cannot be
        written (naming it and the cause).
    """
    data = np.asarray(data, dtype=float)
    _check_path(data, str(path))
    with writing(path, "the path"):
        if data.shape[1] == 6:
            np.savetxt(path, data[:, [0, 1, 2, 3, 5, 4]], delimiter=",", header=",".join(YAW_FILE_COLUMNS),
                       fmt=["%.4f", "%.6f", "%.6f", "%.6f", "%.6f", "%.3f"], comments="")
            return
        np.savetxt(path, data, fmt=["%.4f", "%.6f", "%.6f", "%.6f", "%.3f"], delimiter=",",
                   header=",".join(PATH_COLUMNS), comments="")


def read_image(path: pathlib.Path) -> np.ndarray:
    """Read an image file.

    Parameters
    ----------
    path : pathlib.Path
        Any OpenCV-readable image.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        BGR.

    Raises
    ------
    InputError
        Naming the file, if it is unreadable or over the size limits (checked on its header
        before decoding).
    """
    try:
        data = path.read_bytes()
    except OSError as error:
        raise InputError(f"{path}: cannot read the image: {error.strerror}") from None
    return decode_image(data, str(path))


def _numbered(folder: pathlib.Path, prefix: str, suffixes: tuple[str, ...]) -> dict[str, pathlib.Path]:
    """Files ``prefix_<n>.<suffix>`` in ``folder``: stem -> path."""
    pattern = re.compile(rf"^{prefix}_(\d+)$")
    found: dict[str, pathlib.Path] = {}
    for file in folder.iterdir():
        if file.is_file() and file.suffix.lower() in suffixes and pattern.match(file.stem):
            if file.stem in found:
                raise InputError(f"{folder}: two files for {file.stem}: {found[file.stem].name} and "
                                 f"{file.name}")
            found[file.stem] = file
    return found


def _by_number(stem: str) -> int:
    return int(stem.rsplit("_", 1)[1])


def _paired(folder: pathlib.Path, prefix: str, path_prefix: str):
    """Pairs (stem, image file, path file) of prefix_<n> images and path_prefix_<n>.csv files."""
    images = _numbered(folder, prefix, IMAGE_SUFFIXES)
    paths = {prefix + "_" + stem.rsplit("_", 1)[1]: file
             for stem, file in _numbered(folder, path_prefix, (".csv",)).items()}
    unpaired = sorted(set(images) ^ set(paths), key=_by_number)
    if unpaired:
        described = [f"{images[s].name} has no {path_prefix}_{s.rsplit('_', 1)[1]}.csv" if s in images
                     else f"{paths[s].name} has no image" for s in unpaired]
        raise InputError(f"{folder}: {len(images)} {prefix} images but {len(paths)} paths; unpaired: "
                         + "; ".join(described))
    return [(stem, images[stem], paths[stem]) for stem in sorted(images, key=_by_number)]


def _folder(path: str | pathlib.Path) -> pathlib.Path:
    folder = pathlib.Path(path)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder (a demonstration folder holds camera.json, "
                         f"demo_01.png, demo_01.csv, ...)")
    return folder


def _read_pairs(path: str | pathlib.Path, prefix: str, path_prefix: str, what: str):
    """Folder, camera and the numbered image/path pairs of a folder, read and validated.

    returns : folder, camera, stems, image files, path files, images (H, W, 3), paths (T, 5)
    """
    folder = _folder(path)
    if not (folder / "camera.json").is_file():
        raise InputError(f"{folder}: no camera.json (a demonstration folder holds its camera's model: "
                         "`tplfd calibrate` writes one, docs/camera.md)")
    camera = Camera.load(folder / "camera.json")
    pairs = _paired(folder, prefix, path_prefix)
    if not pairs:
        raise InputError(f"{folder}: no {what} (expected {prefix}_01.png + {path_prefix}_01.csv, ...)")
    stems, image_files, path_files = (list(column) for column in zip(*pairs))
    images = [read_image(file) for file in image_files]
    _check_same_size(images, image_files)
    return (folder, camera, stems, image_files, path_files, images,
            [load_path_csv(file) for file in path_files])


def _check_same_size(images: list[np.ndarray], files: list[pathlib.Path]) -> None:
    """InputError naming the first image of another size than the first one: every image of a
    folder comes from its one camera (camera.json), so another size is another camera."""
    height, width = images[0].shape[:2]
    for image, file in zip(images[1:], files[1:]):
        if image.shape[:2] != (height, width):
            raise InputError(f"{file}: an image of {image.shape[1]}x{image.shape[0]} pixels, but "
                             f"{files[0].name} is {width}x{height}: the images of a folder come from "
                             "its one camera (camera.json)")


def load_demo_folder(path: str | pathlib.Path) -> DemoSet:
    """Read and validate a demonstration folder (see the module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        The folder.

    Returns
    -------
    DemoSet

    Raises
    ------
    InputError
        Naming the file and the problem (no camera.json, unpaired or malformed files, images of
        different sizes).
    """
    _, camera, names, image_files, path_files, images, paths = _read_pairs(
        path, "demo", "demo", "demonstrations")
    return DemoSet(camera=camera, images=images, paths=paths, names=names, path_files=path_files,
                   image_files=image_files)


def load_scenes(path: str | pathlib.Path) -> SceneSet:
    """Read the evaluation scenes of a folder: scene_XX images, truth_XX.csv paths and truth.json.

    Parameters
    ----------
    path : str or pathlib.Path
        The folder of the scenes (the simulator writes them beside the demonstrations).

    Returns
    -------
    SceneSet

    Raises
    ------
    InputError
        Naming the file, if one is missing or malformed.
    """
    folder, camera, names, _, _, images, truths = _read_pairs(path, "scene", "truth", "scenes")
    truth_file = folder / "truth.json"
    try:
        truth = json.loads(truth_file.read_text())
        poses = {name: {part: np.asarray(pose, dtype=float) for part, pose in parts.items()}
                 for group in ("demos", "scenes") for name, parts in truth[group].items()}
        task = str(truth["task"])
        relevant = [str(name) for name in truth.get("relevant", [])]
    except FileNotFoundError:
        raise InputError(f"{truth_file}: missing (it holds the task name and the object poses)"
                         ) from None
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as error:
        raise InputError(f"{truth_file}: malformed ({type(error).__name__}: {error}); expected "
                         f'{{"task": ..., "demos": {{...}}, "scenes": {{...}}}}') from None
    return SceneSet(camera=camera, images=images, truths=truths, names=names, task=task,
                    relevant=relevant, poses=poses)


@contextlib.contextmanager
def writing(path: str | pathlib.Path, what: str):
    """Turn an ``OSError`` raised while writing ``path`` into an :class:`InputError` naming it.

    Parameters
    ----------
    path : str or pathlib.Path
        The file or folder written.
    what : str
        What it holds, for the message ("the path", "the folder").

    Yields
    ------
    None

    Raises
    ------
    InputError
        Naming ``path``, what it holds and the cause, when the body raises ``OSError``.
    """
    try:
        yield
    except OSError as error:
        raise InputError(f"{path}: cannot write {what}: {error.strerror or error}") from None


def write_image(path: str | pathlib.Path, image: np.ndarray) -> None:
    """Write an image file (its format from the name's suffix).

    Parameters
    ----------
    path : str or pathlib.Path
        The file (overwritten).
    image : ndarray, shape (H, W) or (H, W, 3), uint8
        Grey or BGR.

    Raises
    ------
    InputError
        If the file cannot be written (a missing folder, a folder in its place), naming it.
    """
    try:
        written = cv2.imwrite(str(path), image)
    except cv2.error as error:
        raise InputError(f"{path}: could not write the image: {error.err}") from None
    if not written:
        raise InputError(f"{path}: could not write the image")


def write_demo_folder(path: str | pathlib.Path, camera: Camera, images: list[np.ndarray],
                      paths: list[np.ndarray]) -> list[str]:
    """Write camera.json and demo_XX.png / demo_XX.csv (creating the folder).

    Parameters
    ----------
    path : str or pathlib.Path
        The folder.
    camera : Camera
        Written as camera.json.
    images : list of ndarray, shape (H, W, 3), uint8
        BGR, one per demonstration.
    paths : list of ndarray, shape (T_m, 5) or (T_m, 6)
        One per image.

    Returns
    -------
    list of str
        The demonstrations' names.

    Raises
    ------
    InputError
        If images and paths differ in number, a path is not valid, or the folder, camera.json, an
        image or a path cannot be written (naming the file and the cause).
    """
    if len(images) != len(paths):
        raise InputError(f"{len(images)} images but {len(paths)} paths: one path per image")
    folder = pathlib.Path(path)
    with writing(folder, "the folder"):
        folder.mkdir(parents=True, exist_ok=True)
    camera.save(folder / "camera.json")
    names = [f"demo_{k:02d}" for k in range(1, len(images) + 1)]
    for name, image, data in zip(names, images, paths):
        write_image(folder / f"{name}.png", image)
        write_path_csv(folder / f"{name}.csv", data)
    return names


def write_scenes(path: str | pathlib.Path, images: list[np.ndarray], truths: list[np.ndarray],
                 task: str, demo_poses: list[dict], scene_poses: list[dict],
                 relevant: list[str] = ()) -> list[str]:
    """Write scene_XX.png, truth_XX.csv and truth.json (creating the folder).

    Parameters
    ----------
    path : str or pathlib.Path
        The folder.
    images : list of ndarray, shape (H, W, 3), uint8
        BGR, one per scene.
    truths : list of ndarray, shape (T_s, 5) or (T_s, 6)
        One per scene.
    task : str
        The task's name.
    demo_poses, scene_poses : list of dict of str to array_like, shape (3,)
        Part name -> (x, y, theta) in each demonstration and each scene.
    relevant : sequence of str
        The parts the task's path is defined in.

    Returns
    -------
    list of str
        The scenes' names.

    Raises
    ------
    InputError
        If images, truths and scene poses differ in number, a truth is not a valid path, or the
        folder or a file cannot be written (naming it and the cause).
    """
    if len(images) != len(truths) or len(images) != len(scene_poses):
        raise InputError(f"{len(images)} scene images, {len(truths)} truth paths and "
                         f"{len(scene_poses)} pose sets: they must be equal in number")
    folder = pathlib.Path(path)
    with writing(folder, "the folder"):
        folder.mkdir(parents=True, exist_ok=True)
    names = [f"scene_{k:02d}" for k in range(1, len(images) + 1)]
    for k, (image, truth) in enumerate(zip(images, truths), start=1):
        write_image(folder / f"scene_{k:02d}.png", image)
        write_path_csv(folder / f"truth_{k:02d}.csv", truth)

    def as_lists(poses: dict) -> dict:
        return {part: [round(float(v), 7) for v in pose] for part, pose in poses.items()}

    truth = {"task": task, "relevant": list(relevant),
             "demos": {f"demo_{k:02d}": as_lists(p) for k, p in enumerate(demo_poses, start=1)},
             "scenes": {name: as_lists(p) for name, p in zip(names, scene_poses)}}
    text = json.dumps(truth, indent=1)
    text = re.sub(r"\[\s+([^\[\]]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)
    with writing(folder / "truth.json", "the scenes' truth"):
        (folder / "truth.json").write_text(text + "\n")  # one pose per line
    return names
