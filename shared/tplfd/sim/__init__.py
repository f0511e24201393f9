"""tplfd.sim: the simulated work cell (top-view camera over a UR5 table) and its tasks.

    from tplfd.sim import TASKS, make_task, render_scene, simulate, simulate_demos, simulate_scene

``TASKS`` names the tasks; :func:`simulate` writes a demonstration folder; ``simulate_demos`` and
``simulate_scene`` return the same in memory; ``label_image`` tells which part covers each pixel
(ground truth for the vision tests). The simulated UR5 lives in :mod:`tplfd.sim.robot`.
"""

from tplfd.sim.cell import SimSummary, simulate, simulate_demos, simulate_scene
from tplfd.sim.demonstrator import DemonstratorConfig, demonstrate
from tplfd.sim.hand import draw_hand, render_hand_sample
from tplfd.sim.scene import CellConfig, label_image, render_scene
from tplfd.sim.tasks import TASKS, Task, make_task

__all__ = ["TASKS", "CellConfig", "DemonstratorConfig", "SimSummary", "Task", "demonstrate",
           "draw_hand", "label_image", "make_task", "render_hand_sample", "render_scene", "simulate",
           "simulate_demos", "simulate_scene"]
