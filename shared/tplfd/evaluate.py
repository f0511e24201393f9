"""Accuracy of reproduced paths against the true paths of new scenes (issue 3's goals, Table 2).

A reproduced path runs on the model's canonical time; a true path on its own. Both are put on the
canonical time by their key events (:mod:`tplfd.learn.align`), then compared point by point:

    d_all, d_start, d_end     Table 2 (x, y, z), metres
    parts                     mean error over the instants the true tool is within ``work_height``
                              of the table (grasp, place, glue line), metres
    grasp_release             largest error at the true gripper switches, metres (nan: none)

Which part a learned frame rides on is read from the object poses of the demonstrations
(:func:`frame_parts`): a frame belongs to a part when its position is fixed in that part's
coordinates, to the "table" when it does not move at all. The whole evaluation of a simulated
task-seed (teach on demonstrations, reproduce new scenes, compare) is :func:`evaluate_seed`; for a
task that carries a part it also scores the outcome after the trajectory the planner would execute
(:func:`executed_outcome`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np

from tplfd.demos import DemoSet
from tplfd.errors import InputError, TplfdError
from tplfd.learn.align import align_demonstrations
from tplfd.learn.metrics import d_all, d_end, d_start
from tplfd.learn.yaw import equivalent_error
from tplfd.model import TaskModel
from tplfd.motion import HOME_Q, MotionConfig, UR5Kinematics, plan_trajectory
from tplfd.reproduce_flow import reproduce, reproduce_from_poses, tpgmr_path
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import TeachReport, teach
from tplfd.sim import CellConfig, make_task, simulate_demos, simulate_scene
from tplfd.sim.objects import part
from tplfd.sim.outcome import carried_part, executed_path, held_yaw_period, task_outcome
from tplfd.vision.camera import Camera

METRICS = ("d_all", "d_start", "d_end", "parts", "grasp_release")
TABLE = "table"        # a frame that does not move: the world frame
UNKNOWN = "?"          # a frame fixed in no part and not still either


def compare_to_truth(reproduced: np.ndarray, truth: np.ndarray, table_z: float = 0.0,
                     work_height: float = 0.07, yaw_period: float = np.pi) -> dict[str, float]:
    """Errors of one reproduction against the true path, both put on the canonical time first.

    Parameters
    ----------
    reproduced : array_like, shape (T, 5) or (T, 6)
        t (s), x, y, z (m), g, and the tool's yaw (rad) last if present; a path without it holds the
        fixed orientation, yaw 0.
    truth : array_like, shape (T', 5) or (T', 6)
        The true path, the same columns.
    table_z : float
        m, the table's height in the base frame.
    work_height : float
        m: the instants the true tool is within this of the table are "at the parts".
    yaw_period : float
        rad, the held part's symmetry (tplfd.sim.grip; 0: any yaw will do).

    Returns
    -------
    dict of str to float
        "d_all", "d_start", "d_end" (Table 2, m), "parts" (mean error at the parts, m, nan if the
        tool never gets there), "grasp_release" (largest error at the gripper switches, m, nan: none)
        and, when ``truth`` has a yaw, "yaw_grasp_release" (largest yaw error at the switches up to
        ``yaw_period``, rad).
    """
    reproduced, truth = np.asarray(reproduced, dtype=float), np.asarray(truth, dtype=float)
    with_yaw = truth.shape[1] == 6
    if with_yaw and reproduced.shape[1] == 5:
        reproduced = np.column_stack([reproduced, np.zeros(len(reproduced))])
    elif not with_yaw:
        reproduced = reproduced[:, :5]
    n = max(len(reproduced), len(truth))
    pair, _ = align_demonstrations([reproduced, truth], n, table_z, work_height)
    rep, true = pair[0], pair[1]
    err = np.linalg.norm(rep[:, 1:4] - true[:, 1:4], axis=1)
    at_parts = true[:, 3] - table_z < work_height
    switches = np.flatnonzero(np.diff(true[:, 4] > 0.5))
    return {
        "d_all": d_all(rep[:, 1:4], true[:, 1:4]),
        "d_start": d_start(rep[:, 1:4], true[:, 1:4]),
        "d_end": d_end(rep[:, 1:4], true[:, 1:4]),
        "parts": float(err[at_parts].mean()) if at_parts.any() else float("nan"),
        "grasp_release": float(err[switches].max()) if switches.size else float("nan"),
        **({"yaw_grasp_release": float(equivalent_error(rep[switches, 5], true[switches, 5], yaw_period).max())
            if switches.size else float("nan")} if with_yaw else {}),
    }


def summarise(rows: list[dict[str, float]]) -> dict[str, float]:
    """Mean of every metric over scenes (nan-aware), and the worst 'parts' and 'grasp_release'.

    Parameters
    ----------
    rows : list of dict of str to float
        :func:`compare_to_truth` errors, one per scene (the keys of the first taken).

    Returns
    -------
    dict of str to float
        Each key's mean over the rows (nan when no row has a finite value), and "parts_max",
        "grasp_release_max" (m).

    Raises
    ------
    InputError
        If ``rows`` is empty.
    """
    if not rows:
        raise InputError("summarise needs at least one row of errors")
    keys = rows[0].keys()
    out = {k: _nan_stat(np.nanmean, [r[k] for r in rows]) for k in keys}
    out["parts_max"] = _nan_stat(np.nanmax, [r["parts"] for r in rows])
    out["grasp_release_max"] = _nan_stat(np.nanmax, [r["grasp_release"] for r in rows])
    return out


def _nan_stat(stat, values) -> float:
    values = np.asarray(values, dtype=float)
    return float(stat(values)) if np.isfinite(values).any() else float("nan")


# --------------------------------------------------------------------------- frames and parts
def _local(frame_pos: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Frame positions in part coordinates.  frame_pos : (M, Q, 2), poses : (M, N, 3) -> (M, N, Q, 2)."""
    d = frame_pos[:, None, :, :] - poses[:, :, None, :2]
    c, s = np.cos(poses[..., 2])[..., None], np.sin(poses[..., 2])[..., None]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def frame_parts(frame_pos: np.ndarray, demo_poses: Sequence[dict], footprints: dict[str, tuple[float, float]],
                tolerance: float = 0.004) -> list[str]:
    """The part each frame rides on, from the object poses of the demonstrations.

    Parameters
    ----------
    frame_pos : array_like, shape (M, Q, 2)
        m, table positions of Q frames in M demonstrations.
    demo_poses : sequence of dict of str to array_like, shape (3,)
        M dicts part name -> x, y (m), theta (rad), every part (also clutter).
    footprints : dict of str to (float, float)
        Part name -> (length, width), m.
    tolerance : float
        m, the largest movement of a frame in the coordinates of its part across demonstrations.

    Returns
    -------
    list of str
        Q names: the part whose footprint holds the frame and in which it is fixed, else ``TABLE``
        if the frame does not move, else the part in which it is fixed (a shadow beside it), else
        ``UNKNOWN``.

    Raises
    ------
    InputError
        If ``frame_pos`` is not of shape (M, Q, 2) with M the number of ``demo_poses``.
    """
    frame_pos = np.asarray(frame_pos, dtype=float)
    if frame_pos.ndim != 3 or frame_pos.shape[2] != 2 or len(frame_pos) != len(demo_poses):
        raise InputError(f"frame_pos must have shape (M={len(demo_poses)}, Q, 2), got {frame_pos.shape}")
    names = [n for n in demo_poses[0] if n in footprints]
    poses = np.array([[d[n] for n in names] for d in demo_poses], dtype=float).reshape(len(frame_pos), -1, 3)
    local = _local(frame_pos, poses)                                               # (M, N, Q, 2)
    spread = np.linalg.norm(local - local.mean(axis=0), axis=-1).max(axis=0)       # (N, Q)
    half = 0.5 * np.array([footprints[n] for n in names]).reshape(-1, 1, 2)
    inside = np.all(np.abs(local.mean(axis=0)) <= half + tolerance, axis=-1)       # (N, Q)
    still = np.linalg.norm(frame_pos - frame_pos.mean(axis=0), axis=-1).max(axis=0) < tolerance
    fixed = spread < tolerance
    out = []
    for q in range(frame_pos.shape[1]):
        order = np.argsort(spread[:, q])
        on = [k for k in order if fixed[k, q] and inside[k, q]]
        beside = [k for k in order if fixed[k, q]]
        out.append(names[on[0]] if on else TABLE if still[q] else names[beside[0]] if beside else UNKNOWN)
    return out


def expected_positions(frame_pos: np.ndarray, demo_poses: Sequence[dict], parts: Sequence[str],
                       scene_poses: dict) -> np.ndarray:
    """Where the frames should be found in a new scene: their mean place on their part, moved with it.

    Parameters
    ----------
    frame_pos : ndarray, shape (M, Q, 2)
        m, the frames' table positions in the M demonstrations.
    demo_poses : sequence of dict of str to array_like, shape (3,)
        As in :func:`frame_parts`.
    parts : sequence of str
        Q names from :func:`frame_parts`.
    scene_poses : dict of str to array_like, shape (3,)
        Part name -> x, y (m), theta (rad) in the new scene.

    Returns
    -------
    ndarray, shape (Q, 2)
        m, nan for a frame of ``UNKNOWN`` part.
    """
    out = np.full((len(parts), 2), np.nan)
    for q, name in enumerate(parts):
        if name == TABLE:
            out[q] = frame_pos[:, q].mean(axis=0)
        elif name != UNKNOWN:
            poses = np.array([d[name] for d in demo_poses], dtype=float)[:, None]
            offset = _local(frame_pos[:, q:q + 1], poses)[:, 0, 0].mean(axis=0)
            x, y, theta = scene_poses[name]
            c, s = np.cos(theta), np.sin(theta)
            out[q] = (x + c * offset[0] - s * offset[1], y + s * offset[0] + c * offset[1])
    return out


# --------------------------------------------------------------------------- in-sample (Table 2)
def in_sample(model: TaskModel, report: TeachReport, paths: Sequence[np.ndarray], table_z: float,
              work_height: float) -> dict[str, dict[str, float]]:
    """Table 2 on the demonstrations: each reproduced from its own frame poses, with ALL the lead
    frames (the TP-GMM on all of them) and with the RELEVANT ones (the model), errors averaged.

    Parameters
    ----------
    model : TaskModel
        The taught model.
    report : TeachReport
        Its teach report (the diagnostics hold the all-frames TP-GMM and both sets of frame poses).
    paths : sequence of ndarray, shape (T_m, 5) or (T_m, 6)
        The M demonstrated paths the model was taught from.
    table_z, work_height : float
        m, as in :func:`compare_to_truth`.

    Returns
    -------
    dict
        {"all": {metric: mean over demos}, "relevant": {...}}, the metrics of :data:`METRICS`, m.
    """
    diag = report.diagnostics
    out = {}
    decoded = model.yaw.path if model.yaw else (lambda columns: columns)    # the yaw's (cos, sin)
    for label, tpgmm, A, b in (("all", diag["all_frames_model"], diag["A"], diag["b"]),
                               ("relevant", model.tpgmm, diag["model_A"], diag["model_b"])):
        rows = [compare_to_truth(decoded(tpgmr_path(tpgmm, A[m], b[m], model.duration, model.n_points,
                                                    model.smoothing_accel)), path, table_z, work_height)
                for m, path in enumerate(paths)]
        out[label] = {k: _nan_stat(np.nanmean, [r[k] for r in rows]) for k in METRICS}
    return out


# --------------------------------------------------------------------------- a task, end to end
@dataclasses.dataclass
class SeedResult:
    """One seed of one task: teach on its demonstrations, reproduce its new scenes.

    Parameters
    ----------
    task : str
        The task's name.
    seed : int
        The simulator's seed.
    relevant : list of str
        Names of the chosen frames.
    relevant_parts, lead_parts : list of str
        The part each chosen / each lead frame rides on (:func:`frame_parts`).
    covers_task : bool
        Every part the task's path is defined in carries a chosen frame.
    n_components : int
        The TP-GMM's number of components.
    heights : dict of str to float
        m above the table, the height inferred for each chosen frame, by the part it rides on.
    in_sample : dict
        :func:`in_sample`.
    scenes : list of dict
        Per scene the :func:`compare_to_truth` errors plus "localisation" (largest distance of a
        located frame to where it should be, m) and, for a task that carries a part,
        "path_success" and the :func:`executed_outcome`; or {"error": message} when the scene
        could not be reproduced.
    timings : dict of str to float
        s: "teach", "reproduce" (mean per reproduced scene).
    refused : str or None
        Why teach would have refused the model (it misses its held-out demonstrations); the scenes
        are reproduced anyway (``teach(force=True)``) to measure it.
    """

    task: str
    seed: int
    relevant: list[str]
    relevant_parts: list[str]
    lead_parts: list[str]
    covers_task: bool
    n_components: int
    heights: dict
    in_sample: dict
    scenes: list[dict]
    timings: dict
    refused: str | None = None

    @property
    def reproduced(self) -> list[dict]:
        """The scenes that were reproduced (without an "error")."""
        return [s for s in self.scenes if "error" not in s]

    def to_dict(self) -> dict:
        """The result as plain data (the fields by name).

        Returns
        -------
        dict
            ``dataclasses.asdict`` of the result.
        """
        return dataclasses.asdict(self)


Progress = Callable[[str], None]


def evaluate_seed(task_name: str, seed: int, n_demos: int = 5, n_scenes: int = 5,
                  config: TeachConfig = TeachConfig(), progress: Progress | None = None,
                  cell: CellConfig = CellConfig(), camera: Camera | None = None) -> SeedResult:
    """Simulate seed ``seed`` of a task in memory (in the cell ``cell``: its camera, look, table,
    light), teach with ``config``, reproduce and compare.

    Parameters
    ----------
    task_name : str
        A simulated task (tplfd.sim.tasks).
    seed : int
        The simulator's seed (demonstrations and scenes, tplfd.sim.cell).
    n_demos, n_scenes : int
        Demonstrations taught from, new scenes reproduced (>= 1).
    config : TeachConfig
        The teach settings.
    progress : callable of str, optional
        Told a line per seed and per scene.
    cell : CellConfig
        The simulated cell.
    camera : Camera, optional
        The camera model vision uses (e.g. one ``tplfd calibrate`` wrote from the cell's board
        images); default the cell's true camera.

    Returns
    -------
    SeedResult
        A scene that cannot be reproduced is recorded with its error, not raised.

    Raises
    ------
    InputError
        If ``n_scenes`` < 1 or the task is unknown.
    """
    if n_scenes < 1:
        raise InputError(f"n_scenes must be at least 1, got {n_scenes}")
    task = make_task(task_name)
    true_camera, images, paths, demo_poses = simulate_demos(task_name, n_demos, seed, cell)
    camera = true_camera if camera is None else camera
    demos = DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(n_demos)], [], [])
    clock = time.perf_counter()
    model, report = teach(demos, config, task=task_name, force=True)
    teach_time = time.perf_counter() - clock
    footprints = {name: (part(kind).length, part(kind).width) for name, kind in task.kinds.items()}
    diag = report.diagnostics
    relevant_parts = frame_parts(diag["relevant_pos"], demo_poses, footprints)
    lead_parts = frame_parts(diag["lead_pos"], demo_poses, footprints)
    heights = {part_name: report.heights[frame]["height"] for frame, part_name in zip(report.relevant, relevant_parts)}
    _tell(progress, f"{task_name} seed {seed}: taught in {teach_time:.1f} s, frames {report.relevant} "
                    f"on {relevant_parts}, heights (mm) "
                    + ", ".join(f"{name} {h * 1e3:.1f}" for name, h in heights.items())
                    + "".join(f"; teach would refuse: {w}" for w in report.warnings))
    scenes, reproduce_time = [], 0.0
    yaw_period, carries = held_yaw_period(task), carried_part(task) is not None
    kinematics = UR5Kinematics() if carries else None
    for k in range(n_scenes):
        image, truth, scene_poses = simulate_scene(task_name, seed, k, cell)
        clock = time.perf_counter()
        try:
            path, located = reproduce(model, image, camera=camera, source=f"scene {k + 1}")
        except TplfdError as error:
            scenes.append({"error": str(error)})
            _tell(progress, f"  {task_name} seed {seed} scene {k + 1}: not reproduced: {error}")
            continue
        reproduce_time += time.perf_counter() - clock
        row = compare_to_truth(path, truth, camera.table_z, config.work_height, yaw_period)
        if carries:
            row["path_success"] = float(task_outcome(task, scene_poses, path).success)
            row.update(executed_outcome(task, scene_poses, model, located, kinematics))
        expected = expected_positions(diag["relevant_pos"], demo_poses, relevant_parts, scene_poses)
        row["localisation"] = _nan_stat(np.nanmax, np.linalg.norm(located.pos - expected, axis=1))
        scenes.append(row)
        _tell(progress, f"  {task_name} seed {seed} scene {k + 1}: parts {row['parts'] * 1e3:.2f} mm, "
                        f"grasp/release {row['grasp_release'] * 1e3:.2f} mm" + _outcome_text(row))
    n_ok = sum("error" not in s for s in scenes)
    return SeedResult(task=task_name, seed=seed, relevant=list(report.relevant),
                      relevant_parts=relevant_parts, lead_parts=lead_parts,
                      covers_task=set(task.relevant) <= set(relevant_parts),
                      n_components=report.n_components, heights=heights,
                      in_sample=in_sample(model, report, paths, camera.table_z, config.work_height),
                      scenes=scenes,
                      timings={"teach": teach_time, "reproduce": reproduce_time / max(n_ok, 1)},
                      refused=report.warnings[0] if report.warnings else None)


def executed_outcome(task, poses: dict, model: TaskModel, located, kinematics: UR5Kinematics,
                     motion: MotionConfig = MotionConfig()) -> dict:
    """The task's outcome in the simulated cell (tplfd.sim.outcome) after the trajectory the planner
    would execute: the path reproduced for the ``located`` frames, cut in from the robot at home
    (its tool point and yaw), planned for the simulated UR5 (IK with the yaw and the timing:
    tplfd.motion.plan_trajectory), the part carried on the tool poses of every sample (forward
    kinematics). A task that carries a part only.

    Parameters
    ----------
    task : Task
        The simulated task (tplfd.sim.tasks).
    poses : dict of str to array_like, shape (3,)
        The scene's part poses, x, y (m), theta (rad).
    model : TaskModel
        The taught model.
    located : LocatedFrames
        The frames found in the scene (:func:`tplfd.reproduce_flow.reproduce`).
    kinematics : UR5Kinematics
        The robot's model.
    motion : MotionConfig
        The planner's settings.

    Returns
    -------
    dict
        "placed_position" (m), "placed_angle" (rad), "success" (1.0 or 0.0), "trajectory_s" (s);
        or, when the planner would refuse the path, "success" 0.0 and "not_executed" (why).
    """
    point, rotation = kinematics.fk(HOME_Q)
    start = [*point, kinematics.yaw_of(rotation)] if model.yaw else point
    try:
        path = reproduce_from_poses(model, located, start=start)
        trajectory = plan_trajectory(path, motion, q_start=HOME_Q, kinematics=kinematics)
    except TplfdError as error:
        return {"placed_position": float("nan"), "placed_angle": float("nan"), "success": 0.0,
                "not_executed": str(error)}
    outcome = task_outcome(task, poses, executed_path(trajectory.t, trajectory.q, trajectory.g, kinematics))
    return {"placed_position": outcome.position_error, "placed_angle": outcome.angle_error,
            "success": float(outcome.success), "trajectory_s": trajectory.duration}


def _outcome_text(row: dict) -> str:
    """The executed outcome of a scene row for the progress line ('' for a task that carries nothing)."""
    if "success" not in row:
        return ""
    if "not_executed" in row:
        return f", not executed: {row['not_executed']}"
    return (f", yaw {np.degrees(row.get('yaw_grasp_release', np.nan)):.2f} deg, placed {row['placed_position'] * 1e3:.2f} mm "
            f"{np.degrees(row['placed_angle']):.2f} deg: {'success' if row['success'] else 'failure'}, "
            f"trajectory {row['trajectory_s']:.1f} s")


def summarise_task(results: Sequence[SeedResult]) -> dict:
    """One row of the accuracy table: a task over its seeds (errors in metres, mean and worst).

    Parameters
    ----------
    results : sequence of SeedResult
        The seeds of one task.

    Returns
    -------
    dict
        Counts (seeds, scenes, reproduced, frames found, refused, outcomes, successes), every
        scene metric's mean and "_max" over the reproduced scenes (m, rad, s), the in-sample
        figures and the mean teach and reproduce times (s).

    Raises
    ------
    InputError
        If ``results`` is empty.
    """
    if not results:
        raise InputError("summarise_task needs the results of at least one seed")
    rows = [s for r in results for s in r.reproduced]
    scene_count = sum(len(r.scenes) for r in results)
    row = {"task": results[0].task, "seeds": len(results), "scenes": scene_count,
           "reproduced": len(rows), "frames found": sum(r.covers_task for r in results),
           "refused": sum(r.refused is not None for r in results),
           "relevant parts": sorted({"+".join(r.relevant_parts) for r in results})}
    for key in ("parts", "grasp_release", "d_all", "d_end", "d_start", "localisation",
                "yaw_grasp_release", "placed_position", "placed_angle", "trajectory_s"):
        values = [s.get(key, float("nan")) for s in rows]
        row[key] = _nan_stat(np.nanmean, values) if rows else float("nan")
        row[key + "_max"] = _nan_stat(np.nanmax, values) if rows else float("nan")
    for label in ("all", "relevant"):
        for key in ("d_all", "parts", "grasp_release"):
            row[f"in-sample {label} {key}"] = _nan_stat(np.nanmean, [r.in_sample[label][key] for r in results])
    row["successes"] = int(sum(s.get("success", 0.0) for s in rows))
    row["path_successes"] = int(sum(s.get("path_success", 0.0) for s in rows))
    row["outcomes"] = sum("success" in s for s in rows)
    row["teach_s"] = float(np.mean([r.timings["teach"] for r in results]))
    row["reproduce_s"] = float(np.mean([r.timings["reproduce"] for r in results]))
    return row


def table_lines(rows: Sequence[dict]) -> list[str]:
    """Markdown tables of :func:`summarise_task` rows: new scenes, then the demonstrations (mm).

    Parameters
    ----------
    rows : sequence of dict
        :func:`summarise_task` rows, one per task.

    Returns
    -------
    list of str
        The tables' lines: new scenes, the executed outcome (tasks that carry a part), the
        demonstrations reproduced from their own frames.
    """
    def mm(value: float) -> str:
        return "-" if not np.isfinite(value) else f"{value * 1e3:.2f}"

    def mean_max(row: dict, key: str) -> str:
        return f"{mm(row[key])} / {mm(row[key + '_max'])}"

    lines = ["New scenes (mm, mean / worst over scenes and seeds):", "",
             "| task | seeds | reproduced | relevant parts found | chosen frames ride on | parts | "
             "grasp/release | d_all | d_end | d_start | frame localisation | teach s | reproduce s | "
             "teach refused |",
             "|---" * 14 + "|"]
    for r in rows:
        lines.append(f"| {r['task']} | {r['seeds']} | {r['reproduced']}/{r['scenes']} | "
                     f"{r['frames found']}/{r['seeds']} | {', '.join(r['relevant parts'])} | "
                     + " | ".join(mean_max(r, k) for k in ("parts", "grasp_release", "d_all", "d_end",
                                                           "d_start", "localisation"))
                     + f" | {r['teach_s']:.1f} | {r['reproduce_s']:.2f} | {r['refused']}/{r['seeds']} |")
    def deg(row: dict, key: str) -> str:
        return " / ".join("-" if not np.isfinite(row[k]) else f"{np.degrees(row[k]):.2f}" for k in (key, key + "_max"))

    lines += ["", "Task outcome in the simulated cell after the executed trajectory (cut in from home, "
              "planned for the UR5; the carried part against its target; success within 3 mm and 3 deg; "
              "yaw and angle up to the part's symmetry; mean / worst; the outcome of the reproduced path "
              "itself beside it):", "",
              "| task | success | on the reproduced path | yaw at grasp/release deg | placed mm | placed deg | "
              "trajectory s |",
              "|---" * 7 + "|"]
    for r in rows:
        if r.get("outcomes"):
            seconds = " / ".join("-" if not np.isfinite(r[k]) else f"{r[k]:.1f}"
                                 for k in ("trajectory_s", "trajectory_s_max"))
            lines.append(f"| {r['task']} | {r['successes']}/{r['outcomes']} | {r['path_successes']}/{r['outcomes']} | "
                         f"{deg(r, 'yaw_grasp_release')} | {mean_max(r, 'placed_position')} | "
                         f"{deg(r, 'placed_angle')} | {seconds} |")
    lines += ["", "Demonstrations reproduced from their own frames (mm, mean over demos and seeds), "
              "all lead frames vs the relevant frames:", "",
              "| task | d_all all | d_all relevant | parts all | parts relevant | "
              "grasp/release all | grasp/release relevant |", "|---" * 7 + "|"]
    for r in rows:
        lines.append(f"| {r['task']} | " + " | ".join(
            mm(r[f"in-sample {label} {key}"]) for key in ("d_all", "parts", "grasp_release")
            for label in ("all", "relevant")) + " |")
    return lines


def _tell(progress: Progress | None, message: str) -> None:
    if progress is not None:
        progress(message)
