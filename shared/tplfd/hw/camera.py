"""The one camera-device interface: where images come from, whatever camera is behind it.

A camera device is connected, read and disconnected (lerobot's ``cameras/camera.py`` shape)::

    camera = make_camera(camera_config({"type": "opencv", "source": "scene.mp4"}))   # tplfd.hw.cameras
    camera.connect()
    try:
        image = camera.read()             # (H, W, 3) uint8, BGR (OpenCV's order, what the bus encodes)
    finally:
        camera.disconnect()

A device may take options per capture (``read(options)``, the ``device`` of a ``camera/capture``
request): its ``capture_options`` dataclass names them. The simulator's camera takes which scene to
render (:class:`tplfd.hw.cameras.SimCapture`); a real camera takes none and refuses them.

A device is not a camera *model*: how its pixels map to the table is :mod:`tplfd.vision.camera`
(``camera.json``), which a config names in ``camera_json`` (the simulator knows its own). The camera
service publishes what :meth:`CameraDevice.read` returns on ``camera/image`` with that model in the
attachment.
"""

from __future__ import annotations

import abc
import dataclasses
import pathlib
from typing import Any

import numpy as np

from tplfd.errors import InputError
from tplfd.hw.registry import check_options, construct
from tplfd.vision.camera import Camera


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """What every camera device takes. camera_json : the camera model's file (``camera.json``), or
    None (the device's own model, if it has one)."""

    camera_json: str | None = None


class CameraDevice(abc.ABC):
    """A source of images. Subclasses implement :meth:`_open`, :meth:`_read`, :meth:`_close`, and
    set ``capture_options`` (a dataclass) if a capture takes options."""

    capture_options: type | None = None

    def __init__(self, config: CameraConfig) -> None:
        self.config = config
        self._connected = False

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        """Open the device; InputError naming it if it cannot be opened."""
        if not self._connected:
            self._open()
            self._connected = True

    def read(self, options: dict[str, Any] | None = None) -> np.ndarray:
        """The next image, shape (H, W, 3) uint8 (BGR), taken with this capture's ``options`` (the
        fields of ``capture_options``); InputError if none can be read or an option is not the device's."""
        if not self._connected:
            raise InputError(f"{type(self).__name__} is not connected: call connect() first")
        image = self._read(self.parse_options(options))
        if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3):
            raise InputError(f"{type(self).__name__} read no (H, W, 3) uint8 image")
        return image

    def parse_options(self, options: dict[str, Any] | None) -> Any:
        """``options`` as the device's ``capture_options`` (None for none); InputError naming an
        option the device does not take."""
        where = f"{type(self).__name__} capture"
        if not options:
            return None
        if not isinstance(options, dict):
            raise InputError(f"{where}: options must be a table of names and values, got {options!r}")
        if self.capture_options is None:
            raise InputError(f"{where}: this camera takes no capture options, got {sorted(options)}")
        check_options(self.capture_options, set(options), where, "this camera")
        return construct(self.capture_options, options, where)

    def disconnect(self) -> None:
        if self._connected:
            self._close()
            self._connected = False

    def camera_model(self) -> Camera:
        """The camera model of the images (``camera_json``); InputError if there is none."""
        if self.config.camera_json is None:
            raise InputError(f"{type(self).__name__}: no camera model: set camera_json (a camera.json file, "
                             "e.g. from tplfd calibrate)")
        return Camera.load(pathlib.Path(self.config.camera_json))

    def __enter__(self) -> "CameraDevice":
        self.connect()
        return self

    def __exit__(self, *_exc) -> None:
        self.disconnect()

    @abc.abstractmethod
    def _open(self) -> None: ...

    @abc.abstractmethod
    def _read(self, options: Any) -> np.ndarray:
        """The next image; ``options`` a ``capture_options`` instance or None."""

    @abc.abstractmethod
    def _close(self) -> None: ...
