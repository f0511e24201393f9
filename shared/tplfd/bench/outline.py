"""Outline-frame figures on the plain look of the simulated cell (part of ``tplfd bench vision``).

Per task: the outline frames of 5 demonstrations (time), then in new scenes the time to see an
image (regions against the table's look) and to locate each task part by its outline, and the
error of the located frame against the simulator's true pose (the frame's place on its part taken
from the demonstrations).
"""

from __future__ import annotations

import time

import numpy as np

from tplfd.bench.timing import best_time
from tplfd.errors import FrameNotFoundError
from tplfd.sim.cell import simulate_demos, simulate_scene
from tplfd.sim.scene import CellConfig
from tplfd.sim.tasks import make_task
from tplfd.vision.outline import locate_outline, outline_frames, see

TASKS = ("pick_place", "sort_boards", "battery_in_holder", "bolt")


def _in_part(pose: np.ndarray, pos: np.ndarray, ang: float) -> np.ndarray:
    """A table frame (pos (2,), ang) in the coordinates of a part at ``pose`` (3,): (x, y, angle)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array([*(np.array([[c, s], [-s, c]]) @ (pos - pose[:2])), ang - pose[2]])


def _wrap(angle: float, period: float) -> float:
    return 0.0 if period == 0 else abs((angle + period / 2) % period - period / 2)


def bench_outlines(task: str, n_scenes: int, cell: CellConfig = CellConfig(look="plain")) -> dict:
    """Timings (s) and worst errors (mm, deg) of the outline frames on the task's parts."""
    camera, images, _, poses = simulate_demos(task, 5, seed=0, cell=cell)
    clock = time.perf_counter()
    frames = outline_frames(images, camera)
    t_build = time.perf_counter() - clock
    on_part = {}
    for model in frames.models:
        for part in make_task(task).relevant:
            local = np.array([_in_part(p[part], d[:2], d[2]) for p, d in zip(poses, model.demo_poses)])
            if np.linalg.norm(local[:, :2] - local[:, :2].mean(axis=0), axis=1).max() < 1e-3:
                on_part[part] = (model, local.mean(axis=0), local[0, 2])
    t_see, t_locate, errors, failures = [], [], [], 0
    for k in range(n_scenes):
        image, _, truth = simulate_scene(task, seed=0, index=k, cell=cell)
        table = frames.models[0].table if frames.models else None
        if table is None:
            break
        t_see.append(best_time(lambda: see(image, table, camera), 2))
        scene = see(image, table, camera)
        for part, (model, offset, turn) in on_part.items():
            try:
                t_locate.append(best_time(lambda: locate_outline(model, scene, camera), 2))
                pos, ang, _ = locate_outline(model, scene, camera)
            except FrameNotFoundError:
                failures += 1
                continue
            local = _in_part(truth[part], pos, ang)
            errors.append([1e3 * np.linalg.norm(local[:2] - offset[:2]),
                           np.degrees(_wrap(local[2] - turn, model.period))])
    errors = np.array(errors).reshape(-1, 2)
    return {"frames": len(frames), "parts": f"{len(on_part)}/{len(make_task(task).relevant)}", "build": t_build,
            "see": np.mean(t_see) if t_see else np.nan, "locate": np.mean(t_locate) if t_locate else np.nan,
            "err_mm": errors[:, 0].max() if len(errors) else np.nan,
            "err_deg": errors[:, 1].max() if len(errors) else np.nan, "failures": failures}


def report(tasks: tuple[str, ...], n_scenes: int) -> None:
    """Print the figures of :func:`bench_outlines` for ``tasks``."""
    print(f"\n{'plain look task':18s} {'outlines':>8s} {'on parts':>8s} {'teach s':>8s} {'see s':>7s} "
          f"{'locate s':>8s} {'max err mm':>10s} {'max err deg':>11s} {'not found':>9s}")
    for task in tasks:
        r = bench_outlines(task, n_scenes)
        print(f"{task:18s} {r['frames']:8d} {r['parts']:>8s} {r['build']:8.2f} {r['see']:7.3f} {r['locate']:8.3f} "
              f"{r['err_mm']:10.2f} {r['err_deg']:11.2f} {r['failures']:9d}")
    print("teach: outline frames of 5 demonstrations (the table's look, regions, matching, edge fits); see: one "
          "new image's regions; locate: one part's outline fit; a localisation is see + locate per part")
