"""The simulated work cell end to end: scenes, demonstrations and evaluation scenes of a task.

    camera, images, paths, poses = simulate_demos("pick_place", n_demos=5, seed=0)
    image, truth, poses = simulate_scene("pick_place", seed=0)
    simulate("pick_place", "demos/pick_place", n_demos=5, n_scenes=10, seed=0)   # the folder

Everything is deterministic for a seed: the demonstrations of seed s draw from generator (s, 0),
scene k of seed s from generator (s, 1, k).

The demonstrations are spread over the poses the parts will take, the new scenes are not. A user
teaching a cobot is told to vary the parts' positions and orientations over their range (the
paper's demonstrations do), and a handful of demonstrations drawn independently often cover a
narrow part of it by chance, and TP-GMR then extrapolates the new scenes outside it (measured:
docs/accuracy.md, "What was changed to get here"). So the demonstrated poses of the task's moving parts form a Latin hypercube
over x, y and theta (:meth:`Task.sample_spread_poses`: each fifth of each range holds one of five
demonstrations), while every new scene is uniform over the whole range
(:meth:`Task.sample_poses`) and may land anywhere in it, between or beside the demonstrations.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from tplfd.errors import InputError
from tplfd.demos import write_demo_folder, write_scenes
from tplfd.sim.demonstrator import DemonstratorConfig, demonstrate
from tplfd.sim.scene import CellConfig, render_scene
from tplfd.sim.tasks import make_task


@dataclasses.dataclass(frozen=True)
class SimSummary:
    """What :func:`simulate` wrote.

    Parameters
    ----------
    task : str
        The task's name.
    out_dir : pathlib.Path
        The demonstration folder.
    demo_names, scene_names : list of str
        The demonstrations' and the evaluation scenes' names.
    durations : list of float
        s, each demonstration's duration.
    samples : list of int
        Each demonstration's number of path samples.
    relevant : list of str
        The parts the path is defined in.
    """

    task: str
    out_dir: pathlib.Path
    demo_names: list[str]
    scene_names: list[str]
    durations: list[float]
    samples: list[int]
    relevant: list[str]

    def __str__(self) -> str:
        return (f"{self.task}: {len(self.demo_names)} demonstrations "
                f"({min(self.durations):.1f}-{max(self.durations):.1f} s, "
                f"{min(self.samples)}-{max(self.samples)} samples), {len(self.scene_names)} scenes "
                f"with truth paths, parts the path depends on: {', '.join(self.relevant)} "
                f"-> {self.out_dir}")


def simulate_demos(task_name: str, n_demos: int = 5, seed: int = 0,
                   cell: CellConfig = CellConfig(),
                   demonstrator: DemonstratorConfig = DemonstratorConfig()):
    """Demonstrations of a task, in memory, the moving parts' poses spread over their ranges.

    Parameters
    ----------
    task_name : str
        A key of :data:`tplfd.sim.TASKS`.
    n_demos : int
        Demonstrations, >= 1.
    seed : int
        The scenes' and the demonstrator's draws.
    cell : CellConfig
        The simulated cell.
    demonstrator : DemonstratorConfig
        How the demonstrator moves and varies.

    Returns
    -------
    camera : Camera
        The cell's true camera model.
    images : list of ndarray, shape (H, W, 3), uint8
        One BGR image per demonstration.
    paths : list of ndarray, shape (T_m, 5) or (T_m, 6)
        As :func:`tplfd.sim.demonstrate` records them.
    poses : list of dict of str to ndarray, shape (3,)
        Each scene's item poses, x, y (m), theta (rad).

    Raises
    ------
    InputError
        For an unknown task or ``n_demos`` < 1.
    """
    task = make_task(task_name)
    if n_demos < 1:
        raise InputError(f"n_demos must be at least 1, got {n_demos}")
    rng = np.random.default_rng([seed, 0])
    poses = task.sample_spread_poses(rng, cell.table_bounds, n_demos)
    images = [render_scene(task, scene, rng, cell) for scene in poses]
    paths = [demonstrate(task, scene, rng, demonstrator) for scene in poses]
    return cell.camera, images, paths, poses


def simulate_scene(task_name: str, seed: int = 0, index: int = 0,
                   cell: CellConfig = CellConfig(),
                   demonstrator: DemonstratorConfig = DemonstratorConfig()):
    """A new scene of a task and the path a perfect reproduction gives in it.

    Parameters
    ----------
    task_name, seed, cell, demonstrator
        As in :func:`simulate_demos`.
    index : int
        Which scene of the seed.

    Returns
    -------
    image : ndarray, shape (H, W, 3), uint8
        BGR.
    path : ndarray, shape (T, 5) or (T, 6)
        The ideal demonstration in this scene (the truth a reproduction is compared with).
    poses : dict of str to ndarray, shape (3,)
        The items' poses, x, y (m), theta (rad).
    """
    task = make_task(task_name)
    rng = np.random.default_rng([seed, 1, index])
    poses = task.sample_poses(rng, cell.table_bounds)
    return render_scene(task, poses, rng, cell), demonstrate(task, poses, None, demonstrator), poses


def simulate(task_name: str, out_dir: str | pathlib.Path, n_demos: int = 5, n_scenes: int = 10,
             seed: int = 0, cell: CellConfig = CellConfig(),
             demonstrator: DemonstratorConfig = DemonstratorConfig()) -> SimSummary:
    """Write the demonstration folder of a task (see :mod:`tplfd.demos`) with evaluation scenes.

    Parameters
    ----------
    task_name, n_demos, seed, cell, demonstrator
        As in :func:`simulate_demos`.
    out_dir : str or pathlib.Path
        The folder written (created).
    n_scenes : int
        Evaluation scenes, >= 0 (their images, truth paths and poses).

    Returns
    -------
    SimSummary

    Raises
    ------
    InputError
        For an unknown task, a bad count, or a folder or file that cannot be written (naming it
        and the cause: :func:`tplfd.demos.write_demo_folder`, :func:`tplfd.demos.write_scenes`).
    """
    task = make_task(task_name)
    if n_scenes < 0:
        raise InputError(f"n_scenes must be >= 0, got {n_scenes}")
    camera, images, paths, demo_poses = simulate_demos(task_name, n_demos, seed, cell, demonstrator)
    out_dir = pathlib.Path(out_dir)
    demo_names = write_demo_folder(out_dir, camera, images, paths)
    scenes = [simulate_scene(task_name, seed, k, cell, demonstrator) for k in range(n_scenes)]
    scene_names = write_scenes(out_dir, [s[0] for s in scenes], [s[1] for s in scenes], task_name,
                               demo_poses, [s[2] for s in scenes], task.relevant)
    return SimSummary(task_name, out_dir, demo_names, scene_names,
                      durations=[float(p[-1, 0]) for p in paths], samples=[len(p) for p in paths],
                      relevant=task.relevant)

