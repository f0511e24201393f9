"""Figures of the simulated cell: render and demonstration time per task, SIFT features per part.

    python -m tplfd.bench.sim [--quick]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from tplfd.sim.demonstrator import demonstrate
from tplfd.sim.objects import part
from tplfd.sim.scene import CellConfig, label_image, render_scene
from tplfd.sim.tasks import TASKS, make_task


def main(quick: bool = False) -> None:
    """Print, per task: ms to sample poses + render one scene, ms per demonstrated path, and the
    mean number of SIFT keypoints on each part (what the vision stage has to work with)."""
    scenes = 2 if quick else 6
    cell = CellConfig()
    sift = cv2.SIFT_create()
    for name in TASKS:  # warm the texture caches
        task = make_task(name)
        render_scene(task, task.sample_poses(np.random.default_rng(0), cell.table_bounds),
                     np.random.default_rng(0), cell)
    print(f"{'task':<18} {'render ms':>9} {'path ms':>8}  SIFT keypoints per part (mean of {scenes})")
    for name in TASKS:
        task = make_task(name)
        rng = np.random.default_rng(0)
        render_s, path_s = 0.0, 0.0
        counts = np.zeros(len(task.part_names) + 1)
        for _ in range(scenes):
            start = time.perf_counter()
            poses = task.sample_poses(rng, cell.table_bounds)
            image = render_scene(task, poses, rng, cell)
            render_s += time.perf_counter() - start
            start = time.perf_counter()
            demonstrate(task, poses, rng)
            path_s += time.perf_counter() - start
            keypoints = sift.detect(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), None)
            uv = np.round([k.pt for k in keypoints]).astype(int).reshape(-1, 2)
            labels = label_image(task, poses, cell)[uv[:, 1], uv[:, 0]]
            counts += np.bincount(labels + 1, minlength=len(counts))
        labelled = [(item, c) for item, c in zip(task.part_names, counts[1:])
                    if part(task.kinds[item]).shape != "hand"]  # the hand has no label
        per_part = ", ".join(f"{item} {c / scenes:.0f}" for item, c in labelled)
        print(f"{name:<18} {1e3 * render_s / scenes:9.1f} {1e3 * path_s / scenes:8.2f}  "
              f"{per_part}, table {counts[0] / scenes:.0f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer scenes")
    main(quick=parser.parse_args().quick)
