"""The one camera-device interface: where images come from, whatever camera is behind it.

A camera device is connected, read and disconnected (lerobot's ``cameras/camera.py`` shape)::

    camera = make_camera(camera_config({"type": "opencv", "source": "scene.mp4"}))   # tplfd.hw.cameras
    camera.connect()
    try:
        image = camera.read()             # (H, W, 3) uint8, BGR (OpenCV's order, what the bus encodes)
    finally:
        camera.disconnect()

A device is not a camera *model*: how its pixels map to the table is :mod:`tplfd.vision.camera`
(``camera.json``), which a config names in ``camera_json`` (the simulator knows its own). The camera
service publishes what :meth:`CameraDevice.read` returns on ``camera/image`` with that model in the
attachment.
"""

from __future__ import annotations

import abc
import dataclasses
import pathlib

import numpy as np

from tplfd.errors import InputError
from tplfd.vision.camera import Camera


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """What every camera device takes. camera_json : the camera model's file (``camera.json``), or
    None (the device's own model, if it has one)."""

    camera_json: str | None = None


class CameraDevice(abc.ABC):
    """A source of images. Subclasses implement :meth:`_open`, :meth:`_read`, :meth:`_close`."""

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

    def read(self) -> np.ndarray:
        """The next image, shape (H, W, 3) uint8 (BGR); InputError if none can be read."""
        if not self._connected:
            raise InputError(f"{type(self).__name__} is not connected: call connect() first")
        image = self._read()
        if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3):
            raise InputError(f"{type(self).__name__} read no (H, W, 3) uint8 image")
        return image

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
    def _read(self) -> np.ndarray: ...

    @abc.abstractmethod
    def _close(self) -> None: ...
