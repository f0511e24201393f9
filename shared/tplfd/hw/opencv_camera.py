"""Any OpenCV ``VideoCapture`` source as a camera device: a device index, a URL, a video file."""

from __future__ import annotations

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.hw.camera import CameraDevice
from tplfd.hw.cameras import OpenCVCameraConfig


class OpenCVCamera(CameraDevice):
    """Reads frames of ``config.source`` (:class:`~tplfd.hw.cameras.OpenCVCameraConfig`) in order;
    the end of a video file is an InputError naming it."""

    config: OpenCVCameraConfig

    def _open(self) -> None:
        self._capture = cv2.VideoCapture(self.config.source)
        if not self._capture.isOpened():
            raise InputError(f"camera source {self.config.source!r} cannot be opened by OpenCV "
                             "(no such device, file or stream, or no codec for it)")
        if self.config.width is not None:
            self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, self.config.width)
        if self.config.height is not None:
            self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, self.config.height)
        self._frames = 0

    def _read(self, _options: None) -> np.ndarray:
        ok, image = self._capture.read()
        if not ok:
            raise InputError(f"camera source {self.config.source!r} gave no frame after {self._frames} "
                             "(end of the video, or the device stopped)")
        self._frames += 1
        return image

    def _close(self) -> None:
        self._capture.release()
