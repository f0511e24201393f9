"""The camera-device types: one config class per type, registered by name; the factory imports a
device's module only when a camera of its type is made.

    config = camera_config({"type": "folder", "folder": "incoming/"})   # [camera] of deploy/cell.toml
    camera = make_camera(config)

Types: ``sim`` (the simulated cell renders its scenes), ``opencv`` (any ``cv2.VideoCapture`` source:
a device index, a URL, a video file), ``folder`` (the images of a folder, new files picked up).
A new device adds a config class here with ``@register("name", "module:Class")`` and its module
implementing :class:`tplfd.hw.camera.CameraDevice`.
"""

from __future__ import annotations

import dataclasses

from tplfd.errors import InputError
from tplfd.hw.camera import CameraConfig, CameraDevice
from tplfd.hw.registry import DeviceTypes, construct

_TYPES = DeviceTypes("camera")
register = _TYPES.register                  # @register(name, "module:Class") on a config class


def camera_types() -> list[str]:
    return _TYPES.names()


SIM_SCENES = ("demo", "new")


def _whole(value, name: str, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(f"{name} must be a whole number >= {low}, got {value!r}")


@register("sim", "tplfd.sim.camera_device:SimCamera")
@dataclasses.dataclass(frozen=True)
class SimCameraConfig(CameraConfig):
    """The simulated cell's camera: a read without options renders the next new scene of ``task``
    (scenes ``index``, ``index + 1``, ... of ``seed``), with the simulator's own camera model.

    cell : the simulated cell's settings, fields of :class:`tplfd.sim.CellConfig` (its camera:
        ``projection``, ``camera_tilt_deg``, ...; the parts' ``look``, the ``table``, the light),
        ``[camera.cell]`` of deploy/cell.toml; checked when the device is made.
    """

    task: str = "pick_place"
    seed: int = 0
    index: int = 0
    cell: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        _whole(self.seed, "sim camera seed", 0)
        _whole(self.index, "sim camera index", 0)
        if not isinstance(self.cell, dict):
            raise InputError(f"sim camera cell must be a table of tplfd.sim.CellConfig fields, got {self.cell!r}")


@dataclasses.dataclass(frozen=True)
class SimCapture:
    """What the simulated camera renders for one capture (the ``device`` options of a
    ``camera/capture`` request): the scene of demonstration ``index`` of a set of ``n_demos``
    (``scene`` "demo"; the simulator spreads the parts over the set) or new scene ``index``
    ("new") of ``task`` and ``seed`` (None: the device's)."""

    scene: str = "new"
    index: int = 0
    n_demos: int = 5
    task: str | None = None
    seed: int | None = None

    def __post_init__(self) -> None:
        if self.scene not in SIM_SCENES:
            raise InputError(f"scene must be one of {SIM_SCENES}, got {self.scene!r}")
        _whole(self.index, "index", 0)
        _whole(self.n_demos, "n_demos", 1)
        if self.seed is not None:
            _whole(self.seed, "seed", 0)
        if self.task is not None and not isinstance(self.task, str):
            raise InputError(f"task must be a task name, got {self.task!r}")
        if self.scene == "demo" and not self.index < self.n_demos:
            raise InputError(f"demonstration index {self.index} is not in a set of n_demos={self.n_demos}")


@register("opencv", "tplfd.hw.opencv_camera:OpenCVCamera")
@dataclasses.dataclass(frozen=True)
class OpenCVCameraConfig(CameraConfig):
    """Any ``cv2.VideoCapture`` source: ``source`` a device index (0), a URL (rtsp://..., http://...)
    or a video file; ``width``/``height`` asked of a device (None: its default)."""

    source: int | str = 0
    width: int | None = None
    height: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.source, bool) or not isinstance(self.source, (int, str)) or self.source == "":
            raise InputError(f"camera source must be a device index, a URL or a file, got {self.source!r}")


@register("folder", "tplfd.hw.folder_camera:FolderCamera")
@dataclasses.dataclass(frozen=True)
class FolderCameraConfig(CameraConfig):
    """The images of ``folder`` (``pattern``), each read the next one not read yet in name order;
    a file written there later is picked up; ``timeout_s`` to wait for one when none is new."""

    folder: str = "."
    pattern: str = "*.png"
    timeout_s: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.timeout_s, (int, float)) and 0 <= self.timeout_s <= 3600):
            raise InputError(f"folder camera timeout_s must be in [0, 3600] s, got {self.timeout_s!r}")


def camera_config(table: dict | None, where: str = "[camera]") -> CameraConfig:
    """The config of a ``[camera]`` table: ``type`` (default "sim") and that type's options;
    InputError naming ``where`` for an unknown type or option."""
    table = dict(table or {})
    name = table.pop("type", "sim")
    return construct(_TYPES.config_class(name, set(table), where), table, where)


def make_camera(config: CameraConfig) -> CameraDevice:
    """The device of ``config``'s type; its module is imported here, not before."""
    return _TYPES.make(config)
