"""The simulated cell's camera as a camera device (:class:`tplfd.hw.camera.CameraDevice`): each read
renders the next new scene of a task, through the simulator's own camera model."""

from __future__ import annotations

import numpy as np

from tplfd.hw.camera import CameraDevice
from tplfd.hw.cameras import SimCameraConfig
from tplfd.sim.cell import simulate_scene
from tplfd.sim.scene import CellConfig
from tplfd.sim.tasks import make_task
from tplfd.vision.camera import Camera


class SimCamera(CameraDevice):
    """Scenes ``index``, ``index + 1``, ... of ``task`` and ``seed`` (:class:`~tplfd.hw.cameras.SimCameraConfig`)
    in the simulated cell ``cell``."""

    config: SimCameraConfig

    def __init__(self, config: SimCameraConfig, cell: CellConfig = CellConfig()) -> None:
        super().__init__(config)
        self.cell = cell

    def _open(self) -> None:
        make_task(self.config.task)   # an unknown task is an InputError listing the known ones
        self._next = self.config.index

    def _read(self) -> np.ndarray:
        image, _, _ = simulate_scene(self.config.task, self.config.seed, self._next, self.cell)
        self._next += 1
        return image

    def _close(self) -> None:
        pass

    def camera_model(self) -> Camera:
        """The simulator's true model, unless ``camera_json`` names another."""
        return super().camera_model() if self.config.camera_json else self.cell.camera
