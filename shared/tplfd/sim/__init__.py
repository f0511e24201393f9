"""tplfd.sim: the simulated work cell (top-view camera over a UR5 table) and its tasks.

    from tplfd.sim import TASKS, make_task, render_scene, simulate, simulate_demos, simulate_scene

``TASKS`` names the tasks; :func:`simulate` writes a demonstration folder; ``simulate_demos`` and
``simulate_scene`` return the same in memory; ``label_image`` tells which part covers each pixel
(ground truth for the vision tests). The simulated UR5 lives in :mod:`tplfd.sim.robot`.
"""

from tplfd.lazy import lazy_exports

# The public names by the module that defines them, imported on first use (tplfd.lazy).
EXPORTS = {
    "tplfd.sim.tasks": ("TASKS", "Task", "make_task"),
    "tplfd.sim.scene": ("CellConfig", "label_image", "render_scene"),
    "tplfd.sim.demonstrator": ("DemonstratorConfig", "demonstrate"),
    "tplfd.sim.cell": ("SimSummary", "simulate", "simulate_demos", "simulate_scene"),
    "tplfd.sim.hand": ("draw_hand", "render_hand_sample"),
}
__all__ = [name for names in EXPORTS.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, EXPORTS)
