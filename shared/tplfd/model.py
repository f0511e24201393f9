"""The trained task model and the frames located in a new scene: what the flows pass around,
save to a file and send over the bus (plain JSON types, versioned by ``MODEL_FORMAT``)."""

from __future__ import annotations

import dataclasses
import json
import logging
import pathlib

import numpy as np

from tplfd import limits
from tplfd.errors import InputError
from tplfd.learn import TPGMM, CutInConfig
from tplfd.learn.yaw import YawEncoding
from tplfd.vision import Camera, ObjectModel
from tplfd.vision.outline import OutlineModel

MODEL_FORMAT = "tplfd.model/1"
log = logging.getLogger(__name__)


@dataclasses.dataclass
class FrameSpec:
    """One relevant frame of a model.

    Parameters
    ----------
    name : str
        How messages name it.
    kind : {"object", "outline", "hand"}
        An object found by its features, a part found by its outline (tplfd.vision.outline), or
        the hand.
    object_model : ObjectModel or OutlineModel or None
        How to find it, for kinds "object" and "outline"; None for the hand.
    height : float
        m, the plane above the table the frame is seen on (inferred at teach time:
        tplfd.vision.heights; an outline is fitted on the table plane and its frame moved to that
        height: OutlineModel.lifted).
    """

    name: str
    kind: str                                        # "object" | "outline" | "hand"
    object_model: ObjectModel | OutlineModel | None  # for kinds "object" and "outline"
    height: float = 0.0

    def to_dict(self) -> dict:
        """The frame as JSON types.

        Returns
        -------
        dict
            name, kind, height and the object model's ``to_dict()`` (or None).
        """
        return {"name": self.name, "kind": self.kind, "height": float(self.height),
                "object_model": None if self.object_model is None else self.object_model.to_dict()}


@dataclasses.dataclass
class TaskModel:
    """A trained task: camera, relevant frames and how to find them, the TP-GMM, the settings.

    Parameters
    ----------
    task : str
        The task's name.
    camera : Camera
        The demonstrations' camera model (the default for new images).
    frames : list of FrameSpec
        The relevant frames, in the TP-GMM's order.
    tpgmm : TPGMM
        Fitted on the relevant frames (and the transfer frame).
    duration : float
        s, of the reproduced path (the demonstrations' mean).
    n_points : int
        Samples of the reproduced path.
    detector : str
        The feature detector the object models' descriptors come from.
    config : dict
        The TeachConfig it was taught with (``TeachConfig.to_dict()``).
    summary : dict
        What teach found (numbers for people), not needed to reproduce.
    transfer_frame : bool
        The TP-GMM has one more frame after ``frames``: the transfer frame (tplfd.learn.transfer),
        placed by a first TP-GMR pass with the visual frames.
    yaw : YawEncoding or None
        How the TP-GMM carries the tool's yaw (tplfd.learn.yaw); None for a position-only model.
    """

    task: str
    camera: Camera
    frames: list[FrameSpec]
    tpgmm: TPGMM
    duration: float
    n_points: int
    detector: str
    config: dict
    summary: dict
    transfer_frame: bool = False
    yaw: YawEncoding | None = None

    @property
    def smoothing_accel(self) -> float:
        """TeachConfig.smoothing_accel the model was taught with (0: a model from before it existed)."""
        return float(self.config.get("smoothing_accel", 0.0))

    @property
    def work_height(self) -> float:
        """TeachConfig.work_height the model was taught with, m (0.07: its default)."""
        return float(self.config.get("work_height", 0.07))

    @property
    def cut_in(self) -> CutInConfig:
        """The ``[cut_in]`` settings the model was taught with (the defaults for an older model)."""
        return CutInConfig(**self.config.get("cut_in", {}))

    def to_dict(self) -> dict:
        """The model as JSON types, versioned by ``MODEL_FORMAT`` (the model file, the Model message).

        Returns
        -------
        dict
        """
        return {"format": MODEL_FORMAT, "task": self.task, "camera": self.camera.to_dict(),
                "frames": [f.to_dict() for f in self.frames], "tpgmm": self.tpgmm.to_dict(),
                "duration": self.duration, "n_points": self.n_points, "detector": self.detector,
                "config": self.config, "summary": self.summary, "transfer_frame": self.transfer_frame,
                "yaw": None if self.yaw is None else self.yaw.to_dict()}

    @classmethod
    def from_dict(cls, data: dict, source: str = "model") -> "TaskModel":
        """The model :meth:`to_dict` wrote.

        Parameters
        ----------
        data : dict
            A model file's JSON (what :meth:`to_dict` wrote).
        source : str
            The file (or message) named in error messages.

        Returns
        -------
        TaskModel
            Ready to reproduce.

        Raises
        ------
        InputError
            Naming ``source``, for another format or a missing or malformed field.
        """
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise InputError(f"{source}: not a tplfd model (format {found!r}, expected {MODEL_FORMAT!r})")
        try:
            tpgmm = TPGMM.from_dict(data["tpgmm"])
        except InputError as error:
            raise InputError(f"{source}: tpgmm section: {error}") from None
        except KeyError:
            raise InputError(f"{source}: model field missing: 'tpgmm'") from None
        try:
            frames = [FrameSpec(f["name"], f["kind"],
                                None if f["object_model"] is None
                                else (OutlineModel if f["kind"] == "outline" else ObjectModel).from_dict(
                                    f["object_model"], f"{source}: {f['name']}"),
                                float(f.get("height", 0.0)))
                      for f in data["frames"]]
            return cls(task=str(data["task"]), camera=Camera.from_dict(data["camera"], f"{source}: camera"),
                       frames=frames, tpgmm=tpgmm,
                       duration=float(data["duration"]), n_points=int(data["n_points"]),
                       detector=str(data["detector"]), config=data.get("config", {}),
                       summary=data.get("summary", {}), transfer_frame=bool(data.get("transfer_frame", False)),
                       yaw=_yaw_encoding(data.get("yaw"), source))
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as error:
            if isinstance(error, InputError):
                raise
            raise InputError(f"{source}: model field missing or malformed: {type(error).__name__}: "
                             f"{error}") from None

    def save(self, path: str | pathlib.Path) -> None:
        """Write the model file (JSON, one line).

        Parameters
        ----------
        path : str or pathlib.Path
            The file, e.g. ``<task>.model.json``.

        Raises
        ------
        InputError
            If it cannot be written.
        """
        try:
            pathlib.Path(path).write_text(json.dumps(self.to_dict()) + "\n")
        except OSError as error:
            raise InputError(f"{path}: cannot write the model: {error.strerror}") from None

    @classmethod
    def load(cls, path: str | pathlib.Path) -> "TaskModel":
        """Read a model file.

        Parameters
        ----------
        path : str or pathlib.Path
            A file :meth:`save` wrote.

        Returns
        -------
        TaskModel

        Raises
        ------
        InputError
            Naming the file, if it is missing, too large, not UTF-8 JSON or not a model.
        """
        path = pathlib.Path(path)
        try:
            limits.check_count(str(path), path.stat().st_size, limits.MAX_LARGE_MESSAGE_BYTES, "bytes")
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"{path}: model file not found (train one with `tplfd teach`)") from None
        except UnicodeDecodeError as error:
            raise InputError(f"{path}: not a model file (not UTF-8 text: byte {error.start} is "
                             f"0x{error.object[error.start]:02x})") from None
        except (OSError, json.JSONDecodeError) as error:
            raise InputError(f"{path}: not a readable model file: {error}") from None
        return cls.from_dict(data, str(path))


@dataclasses.dataclass
class LocatedFrames:
    """The model's relevant frames in a new scene.

    Parameters
    ----------
    names : list of str
        Q names, in the model's order.
    pos : ndarray, shape (Q, 2)
        m on the table (base frame).
    ang : ndarray, shape (Q,)
        rad.
    support : ndarray of int, shape (Q,)
        Model features (or the hand's confidence x 100) backing each pose.
    """

    names: list[str]
    pos: np.ndarray
    ang: np.ndarray
    support: np.ndarray

    def to_dict(self) -> dict:
        """The frames as JSON types.

        Returns
        -------
        dict
            names, pos, ang, support as lists.
        """
        return {"names": self.names, "pos": self.pos.tolist(), "ang": self.ang.tolist(),
                "support": self.support.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> "LocatedFrames":
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data : dict
            names, pos, ang and support, as :meth:`to_dict` writes them.

        Returns
        -------
        LocatedFrames

        Raises
        ------
        InputError
            If a field is missing or malformed.
        """
        try:
            return cls(list(data["names"]), np.asarray(data["pos"], float).reshape(-1, 2),
                       np.asarray(data["ang"], float), np.asarray(data["support"], int))
        except (KeyError, TypeError, ValueError) as error:
            raise InputError(f"located frames malformed: {error}") from None


def _yaw_encoding(section: dict | None, source: str) -> YawEncoding | None:
    """The model's yaw section (None: a position-only model); an error names the file."""
    if section is None:
        return None
    try:
        return YawEncoding.from_dict(section)
    except InputError as error:
        raise InputError(f"{source}: yaw section: {error}") from None


def saved_models(folder: str | pathlib.Path) -> list[tuple[pathlib.Path, TaskModel]]:
    """The models saved as ``<task>.model.json`` in a folder.

    Parameters
    ----------
    folder : str or pathlib.Path
        Where to look; a folder that does not exist holds none.

    Returns
    -------
    list of (pathlib.Path, TaskModel)
        Each file and its model, sorted by file name; a file that is not a readable model is
        logged and skipped.
    """
    folder = pathlib.Path(folder)
    found = []
    for file in sorted(folder.glob("*.model.json")) if folder.is_dir() else []:
        try:
            found.append((file, TaskModel.load(file)))
        except InputError as error:
            log.warning("skipping %s: %s", file, error)
    return found
