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
    """One relevant frame of a model: an object (found by its features), a part found by its outline
    (tplfd.vision.outline), or the hand, seen on the plane ``height`` metres above the table (inferred
    at teach time: tplfd.vision.heights; an outline is fitted on the table plane and its frame moved
    to that height: OutlineModel.lifted)."""

    name: str
    kind: str                                        # "object" | "outline" | "hand"
    object_model: ObjectModel | OutlineModel | None  # for kinds "object" and "outline"
    height: float = 0.0

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "height": float(self.height),
                "object_model": None if self.object_model is None else self.object_model.to_dict()}


@dataclasses.dataclass
class TaskModel:
    """A trained task: camera, relevant frames and how to find them, the TP-GMM, the settings.

    duration : seconds of the reproduced path (the demonstrations' mean)
    n_points : samples of the reproduced path
    summary : what teach found (numbers for people), not needed to reproduce
    transfer_frame : the TP-GMM has one more frame after ``frames``: the transfer frame
        (tplfd.learn.transfer), placed by a first TP-GMR pass with the visual frames
    yaw : how the TP-GMM carries the tool's yaw (tplfd.learn.yaw), None for a position-only model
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
        return {"format": MODEL_FORMAT, "task": self.task, "camera": self.camera.to_dict(),
                "frames": [f.to_dict() for f in self.frames], "tpgmm": self.tpgmm.to_dict(),
                "duration": self.duration, "n_points": self.n_points, "detector": self.detector,
                "config": self.config, "summary": self.summary, "transfer_frame": self.transfer_frame,
                "yaw": None if self.yaw is None else self.yaw.to_dict()}

    @classmethod
    def from_dict(cls, data: dict, source: str = "model") -> "TaskModel":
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
        try:
            pathlib.Path(path).write_text(json.dumps(self.to_dict()) + "\n")
        except OSError as error:
            raise InputError(f"{path}: cannot write the model: {error.strerror}") from None

    @classmethod
    def load(cls, path: str | pathlib.Path) -> "TaskModel":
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

    names : Q names;  pos : array, shape (Q, 2) table metres;  ang : array, shape (Q,) radians
    support : array, shape (Q,) int, model features (or hand confidence x 100) backing each pose
    """

    names: list[str]
    pos: np.ndarray
    ang: np.ndarray
    support: np.ndarray

    def to_dict(self) -> dict:
        return {"names": self.names, "pos": self.pos.tolist(), "ang": self.ang.tolist(),
                "support": self.support.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> "LocatedFrames":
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
    """The models saved as ``<task>.model.json`` in ``folder`` (none if it does not exist), with
    their files; a file that is not a readable model is logged and skipped."""
    folder = pathlib.Path(folder)
    found = []
    for file in sorted(folder.glob("*.model.json")) if folder.is_dir() else []:
        try:
            found.append((file, TaskModel.load(file)))
        except InputError as error:
            log.warning("skipping %s: %s", file, error)
    return found
