"""A folder of images as a camera device: each read is the next image not read yet, in name order;
images written into the folder later are picked up (a camera tool that saves files, a test)."""

from __future__ import annotations

import pathlib
import time

import numpy as np

from tplfd.errors import InputError
from tplfd.hw.camera import CameraDevice
from tplfd.hw.cameras import FolderCameraConfig
from tplfd.demos import read_image


class FolderCamera(CameraDevice):
    """Reads the files of ``config.folder`` matching ``config.pattern``
    (:class:`~tplfd.hw.cameras.FolderCameraConfig`)."""

    config: FolderCameraConfig
    POLL_S = 0.05

    def _open(self) -> None:
        self._folder = pathlib.Path(self.config.folder)
        if not self._folder.is_dir():
            raise InputError(f"camera folder {self._folder} is not a folder")
        self._read_names: set[str] = set()
        self.last_path: pathlib.Path | None = None

    def _read(self, _options: None) -> np.ndarray:
        deadline = time.monotonic() + self.config.timeout_s
        while True:
            new = sorted(p for p in self._folder.glob(self.config.pattern) if p.name not in self._read_names)
            if new:
                path = new[0]
                self._read_names.add(path.name)
                self.last_path = path
                return read_image(path)
            if time.monotonic() >= deadline:
                raise InputError(f"camera folder {self._folder} has no new image matching {self.config.pattern!r}"
                                 + (f" within {self.config.timeout_s:g} s" if self.config.timeout_s else ""))
            time.sleep(self.POLL_S)

    def _close(self) -> None:
        pass
