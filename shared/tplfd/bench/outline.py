"""Outline-frame figures on the plain look of the simulated cell (part of ``tplfd bench vision``).

Per task, through the cell's default camera (the pinhole): the outline frames of 5 demonstrations
(time), each lifted to the top face of the task part it rides on, then in new scenes the time to see
an image (regions against the table's look) and to locate each task part by its outline, and the
error of the located frame against the simulator's true pose (the frame's place on its part taken
from the demonstrations).

Through a pinhole an outline frame is fitted on the table plane, where the rays through the part's
top face meet it: a part with height is seen there magnified about the camera's nadir, so the frame
moves on its part with the part's place in the image until it is lifted to the top face. The teach
flow infers that height from the demonstrations (:mod:`tplfd.vision.heights`); the bench lifts each
frame to its part's true height, so that it measures the localisation alone. A part that never
moves (the bolt task's storage box) is part of the table's look and gets no outline frame.
"""

from __future__ import annotations

import os

import numpy as np

from tplfd.bench.timing import best_times
from tplfd.errors import FrameNotFoundError
from tplfd.sim.cell import simulate_demos, simulate_scene
from tplfd.sim.objects import part
from tplfd.sim.scene import CellConfig
from tplfd.sim.tasks import make_task
from tplfd.vision.outline import OutlineModel, locate_outline, outline_frames, see

TASKS = ("pick_place", "sort_boards", "battery_in_holder", "bolt")
RIGID = 1e-3        # m: a frame rides on a part when its place on it spreads less over the demonstrations


def _in_part(pose: np.ndarray, pos: np.ndarray, ang: float) -> np.ndarray:
    """A table frame (pos (2,), ang) in the coordinates of a part at ``pose`` (3,): (x, y, angle)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array([*(np.array([[c, s], [-s, c]]) @ (pos - pose[:2])), ang - pose[2]])


def _wrap(angle: float, period: float) -> float:
    return 0.0 if period == 0 else abs((angle + period / 2) % period - period / 2)


def frames_on_parts(task: str, models: list[OutlineModel], poses: list[dict], camera) -> dict:
    """The outline frame on each task part: part -> (model lifted to the part's top face, the frame's
    mean place on the part (x, y, angle), its angle on the part in the first demonstration), for the
    parts that a frame rides on (its place on the part spreads under RIGID over the demonstrations)."""
    kinds = make_task(task).kinds
    on_part = {}
    for model in models:
        for name in make_task(task).relevant:
            lifted = model.lifted(camera, part(kinds[name]).height)
            local = np.array([_in_part(p[name], d[:2], d[2]) for p, d in zip(poses, lifted.demo_poses)])
            if np.linalg.norm(local[:, :2] - local[:, :2].mean(axis=0), axis=1).max() < RIGID:
                on_part[name] = (lifted, local.mean(axis=0), local[0, 2])
    return on_part


def bench_outlines(task: str, n_scenes: int, cell: CellConfig = CellConfig(look="plain")) -> dict:
    """Timings (s, CPU of this process) and worst errors (mm, deg) of the outline frames on the task's
    parts, seed 0."""
    camera, images, _, poses = simulate_demos(task, 5, seed=0, cell=cell)
    _, t_build = best_times(lambda: outline_frames(images, camera), 1)
    frames = outline_frames(images, camera)
    on_part = frames_on_parts(task, frames.models, poses, camera)
    t_see, t_locate, t_image, errors, failures = [], [], [], [], 0
    for k in range(n_scenes if frames.models else 0):
        image, _, truth = simulate_scene(task, seed=0, index=k, cell=cell)
        table = frames.models[0].table
        t_see.append(best_times(lambda: see(image, table, camera), 3)[1])
        scene = see(image, table, camera)
        image_time = t_see[-1]
        for name, (model, offset, turn) in on_part.items():
            t_locate.append(best_times(lambda: _try_locate(model, scene, camera), 3)[1])
            image_time += t_locate[-1]
            try:
                pos, ang, _ = locate_outline(model, scene, camera)
            except FrameNotFoundError:
                failures += 1
                continue
            local = _in_part(truth[name], pos, ang)
            errors.append([1e3 * np.linalg.norm(local[:2] - offset[:2]),
                           np.degrees(_wrap(local[2] - turn, model.period))])
        t_image.append(image_time)
    errors = np.array(errors).reshape(-1, 2)
    return {"frames": len(frames), "parts": f"{len(on_part)}/{len(make_task(task).relevant)}", "build": t_build,
            "see": np.mean(t_see) if t_see else np.nan, "locate": np.mean(t_locate) if t_locate else np.nan,
            "image": np.mean(t_image) if t_image else np.nan,
            "err_mm": errors[:, 0].max() if len(errors) else np.nan,
            "err_deg": errors[:, 1].max() if len(errors) else np.nan, "failures": failures}


def _try_locate(model: OutlineModel, scene, camera) -> None:
    """:func:`locate_outline`, its refusal timed as well."""
    try:
        locate_outline(model, scene, camera)
    except FrameNotFoundError:
        pass


def report(tasks: tuple[str, ...], n_scenes: int) -> None:
    """Print the figures of :func:`bench_outlines` for ``tasks``."""
    print(f"\nplain look, default camera (pinhole), seed 0, {n_scenes} new scenes; CPU time of this process, "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'plain look task':18s} {'outlines':>8s} {'on parts':>8s} {'teach s':>8s} {'see ms':>7s} "
          f"{'locate ms':>9s} {'image ms':>8s} {'max err mm':>10s} {'max err deg':>11s} {'not found':>9s}")
    for task in tasks:
        r = bench_outlines(task, n_scenes)
        print(f"{task:18s} {r['frames']:8d} {r['parts']:>8s} {r['build']:8.2f} {r['see'] * 1e3:7.1f} "
              f"{r['locate'] * 1e3:9.1f} {r['image'] * 1e3:8.1f} {r['err_mm']:10.2f} {r['err_deg']:11.2f} "
              f"{r['failures']:9d}")
    print("teach: outline frames of 5 demonstrations (the table's look, regions, matching, edge fits); see: one "
          "new image's regions; locate: one part's outline fit; image: a localisation, see + locate of every "
          "part a frame rides on (each frame lifted to its part's true height: the localisation alone); errors: "
          "the located frame against the simulator's part pose, over the task parts")
