"""The simulated cell's camera as a camera device (:class:`tplfd.hw.camera.CameraDevice`): a read
renders a scene of a task through the simulator's own camera model, the cell of its config.

    camera = make_camera(camera_config({"type": "sim", "task": "glue", "cell": {"projection": "top_view"}}))
    with camera:
        scene = camera.read()                                          # new scene 0, then 1, ...
        demo = camera.read({"scene": "demo", "index": 2, "n_demos": 5})   # a demonstration's scene
"""

from __future__ import annotations

import numpy as np

from tplfd.config import build
from tplfd.hw.camera import CameraDevice
from tplfd.hw.cameras import SimCameraConfig, SimCapture
from tplfd.sim.cell import simulate_demos, simulate_scene
from tplfd.sim.scene import CellConfig
from tplfd.sim.tasks import make_task
from tplfd.vision.camera import Camera


def sim_cell(config: SimCameraConfig) -> CellConfig:
    """The simulated cell of ``config`` (its ``cell`` table over the default CellConfig); InputError
    naming a field that is unknown or out of range."""
    return build(CellConfig(), config.cell, "camera.cell")


class SimCamera(CameraDevice):
    """Scenes of ``task`` and ``seed`` (:class:`~tplfd.hw.cameras.SimCameraConfig`): without options
    new scenes ``index``, ``index + 1``, ...; with :class:`~tplfd.hw.cameras.SimCapture` options the
    scene they name (the same image for the same options)."""

    config: SimCameraConfig
    capture_options = SimCapture

    def __init__(self, config: SimCameraConfig) -> None:
        super().__init__(config)
        self.cell = sim_cell(config)
        self._demo_images: tuple[tuple[str, int, int], list[np.ndarray]] | None = None

    def _open(self) -> None:
        make_task(self.config.task)   # an unknown task is an InputError listing the known ones
        self._next = self.config.index

    def _read(self, options: SimCapture | None) -> np.ndarray:
        if options is None:
            self._next += 1
            return simulate_scene(self.config.task, self.config.seed, self._next - 1, self.cell)[0]
        task = options.task or self.config.task
        seed = self.config.seed if options.seed is None else options.seed
        if options.scene == "new":
            return simulate_scene(task, seed, options.index, self.cell)[0]
        return self._demo_set(task, seed, options.n_demos)[options.index]

    def _demo_set(self, task: str, seed: int, n_demos: int) -> list[np.ndarray]:
        """The n_demos images (H, W, 3) of a demonstration set; the simulator draws the scenes of a
        set together, so the whole set is rendered once and kept."""
        which = (task, seed, n_demos)
        if self._demo_images is None or self._demo_images[0] != which:
            self._demo_images = (which, simulate_demos(task, n_demos, seed, self.cell)[1])
        return self._demo_images[1]

    def _close(self) -> None:
        pass

    def camera_model(self) -> Camera:
        """The simulator's true model, unless ``camera_json`` names another."""
        return super().camera_model() if self.config.camera_json else self.cell.camera
