"""Calibrated camera against the true one (issue 9's goal): the same accuracy within 0.3 mm at the parts.

    tplfd evaluate all --camera calibrated --seeds 0,1 --scenes 3 --jobs 1

For each seed the simulated cell's board scene is rendered through its true camera (``tplfd sim
calibration``: slanted views, the board on the table, touched corners), calibrated from the written
image files as ``tplfd calibrate`` does (:func:`tplfd.calibration.calibrate_images`), and the
camera.json it writes is read back: :func:`calibrated_camera`. Each task-seed is then evaluated twice
on the same demonstrations and scenes (tplfd.evaluate.evaluate_seed), with the true model and with
the calibrated one; :func:`scene_differences` pairs their scenes and :func:`comparison_lines` prints
the per-scene differences at the parts (calibrated minus true).
"""

from __future__ import annotations

import json
import pathlib
from collections.abc import Sequence

import numpy as np

from tplfd.calibration import Calibration, calibrate_images
from tplfd.errors import InputError
from tplfd.evaluate import SeedResult
from tplfd.sim import CellConfig
from tplfd.sim.board import simulate_calibration
from tplfd.vision.board import BoardSpec
from tplfd.vision.camera import Camera

GOAL = 0.0003            # m: calibrated within this of the true model at the parts (issue 9)
PLACEMENTS = ("touched", "origin")


def calibrated_camera(seed: int, folder: str | pathlib.Path, cell: CellConfig = CellConfig(),
                      placement: str = "touched", n_views: int = 12) -> tuple[Calibration, Camera]:
    """Render the board scene of seed ``seed`` into ``folder``, calibrate from its files, write
    ``folder/calibrated.json`` and read it back.

    Parameters
    ----------
    seed : int
        The board scene's seed (as ``tplfd sim calibration --seed``).
    folder : str or pathlib.Path
        Where the board images, touched.csv, placement.json and calibrated.json are written.
    cell : CellConfig
        The simulated cell (a pinhole camera).
    placement : str
        "touched" (the board's corners touched in teach mode, touched.csv) or "origin" (the
        board's true origin given, placement.json, as ``--board-origin``).
    n_views : int
        Slanted views rendered for the intrinsics.

    Returns
    -------
    result : Calibration
        The calibration's figures.
    camera : Camera
        The camera read from the written file.

    Raises
    ------
    InputError
        For an unknown ``placement``, a cell that is not pinhole, or a calibration that fails
        (:func:`tplfd.calibration.calibrate_images`).
    """
    if placement not in PLACEMENTS:
        raise InputError(f"placement must be one of {PLACEMENTS}, got {placement!r}")
    if cell.projection != "pinhole":
        raise InputError(f"a calibrated camera needs the pinhole cell (projection 'pinhole'), not {cell.projection!r}")
    folder = pathlib.Path(folder)
    scene = simulate_calibration(folder, n_views=n_views, seed=seed, config=cell)
    given = json.loads((folder / "placement.json").read_text())
    origin = (*given["origin_xy"], given["theta"]) if placement == "origin" else None
    result = calibrate_images(folder / scene.table, [folder / v for v in scene.views],
                              BoardSpec.load(folder / "board.json"),
                              touched=folder / "touched.csv" if placement == "touched" else None,
                              board_origin=origin, table_z=given["table_z"])
    result.camera.save(folder / "calibrated.json")
    return result, Camera.load(folder / "calibrated.json")


def calibration_figures(result: Calibration, camera: Camera, truth: Camera) -> dict[str, float]:
    """The figures ``tplfd calibrate`` prints, and the calibrated camera's centre off the true one.

    Parameters
    ----------
    result : Calibration
        The calibration.
    camera : Camera
        The calibrated camera (as read back from its file).
    truth : Camera
        The cell's true camera.

    Returns
    -------
    dict of str to float
        "rms_views_px", "rms_table_px" (px), "table_mean", "table_worst", "touch_worst" (m, nan
        without touched points) and "centre_error" (m).
    """
    return {"rms_views_px": result.rms_views, "rms_table_px": result.rms_table,
            "table_mean": result.table_error[0], "table_worst": result.table_error[1],
            "touch_worst": float(result.touch_residuals.max()) if len(result.touch_residuals) else float("nan"),
            "centre_error": float(np.linalg.norm(camera.centre - truth.centre))}


def scene_differences(true: SeedResult, calibrated: SeedResult) -> list[dict[str, float]]:
    """The two runs of one task-seed paired scene by scene.

    Parameters
    ----------
    true, calibrated : SeedResult
        The run with the true camera and with the calibrated one (the same task, seed and scenes).

    Returns
    -------
    list of dict of str to float
        Per scene "parts_true", "parts_calibrated", "grasp_release_true",
        "grasp_release_calibrated" (m, nan when not reproduced) and "parts_difference",
        "grasp_release_difference" (calibrated minus true, m).

    Raises
    ------
    InputError
        If the runs differ in task, seed or number of scenes.
    """
    if (true.task, true.seed, len(true.scenes)) != (calibrated.task, calibrated.seed, len(calibrated.scenes)):
        raise InputError(f"the runs differ: {true.task} seed {true.seed} ({len(true.scenes)} scenes) vs "
                         f"{calibrated.task} seed {calibrated.seed} ({len(calibrated.scenes)} scenes)")
    rows = []
    for a, b in zip(true.scenes, calibrated.scenes):
        row = {}
        for key in ("parts", "grasp_release"):
            row[f"{key}_true"] = a.get(key, float("nan"))
            row[f"{key}_calibrated"] = b.get(key, float("nan"))
            row[f"{key}_difference"] = row[f"{key}_calibrated"] - row[f"{key}_true"]
        rows.append(row)
    return rows


def _mm(value: float, signed: bool = False) -> str:
    return "-" if not np.isfinite(value) else f"{value * 1e3:+.2f}" if signed else f"{value * 1e3:.2f}"


def _mean_worst(values: Sequence[float]) -> str:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return "-" if not values.size else f"{_mm(values.mean())} / {_mm(values.max())}"


def comparison_lines(figures: dict[int, dict[str, float]], placement: str,
                     pairs: dict[str, list[tuple[SeedResult, SeedResult]]]) -> list[str]:
    """Markdown: the calibration of every seed, then per task the true and calibrated runs' errors
    at the parts and their per-scene differences (mm).

    Parameters
    ----------
    figures : dict of int to dict of str to float
        Seed -> :func:`calibration_figures`.
    placement : str
        How the board was placed ("touched" or "origin"), for the heading.
    pairs : dict of str to list of (SeedResult, SeedResult)
        Task -> its (true, calibrated) runs, one pair per seed.

    Returns
    -------
    list of str
        The two tables' lines.

    Raises
    ------
    InputError
        From :func:`scene_differences`, if a pair's runs differ.
    """
    lines = [f"Calibration per seed (`tplfd sim calibration`, board placement: {placement}):", "",
             "| seed | reprojection over the views px | reprojection, table view px | table points mean / worst mm | "
             "touched points off the board, worst mm | camera centre off the truth mm |", "|---" * 6 + "|"]
    for seed, f in figures.items():
        lines.append(f"| {seed} | {f['rms_views_px']:.3f} | {f['rms_table_px']:.3f} | {_mm(f['table_mean'])} / "
                     f"{_mm(f['table_worst'])} | {_mm(f['touch_worst'])} | {_mm(f['centre_error'])} |")
    lines += ["", "The calibrated camera against the true one (mm; difference = calibrated - true, per scene, "
              f"seed by seed; goal within {GOAL * 1e3:.1f} mm at the parts):", "",
              "| task | seeds x scenes | reproduced true / calibrated | parts true mean / worst | "
              "parts calibrated mean / worst | parts difference per scene | worst abs difference | "
              f"within {GOAL * 1e3:.1f} mm | grasp/release worst abs difference | heights true / calibrated mm |",
              "|---" * 10 + "|"]
    for task, runs in pairs.items():
        rows = [scene_differences(true, calibrated) for true, calibrated in runs]
        flat = [r for seed_rows in rows for r in seed_rows]
        parts = np.array([r["parts_difference"] for r in flat])
        grasp = np.abs([r["grasp_release_difference"] for r in flat])
        known = np.isfinite(parts)
        per_scene = "; ".join(", ".join(_mm(r["parts_difference"], signed=True) for r in seed_rows) for seed_rows in rows)
        lines.append(
            f"| {task} | {len(runs)} x {len(runs[0][0].scenes)} | "
            f"{sum(len(t.reproduced) for t, _ in runs)} / {sum(len(c.reproduced) for _, c in runs)} | "
            f"{_mean_worst([r['parts_true'] for r in flat])} | {_mean_worst([r['parts_calibrated'] for r in flat])} | "
            f"{per_scene} | {_mm(np.abs(parts[known]).max()) if known.any() else '-'} | "
            f"{int(np.sum(np.abs(parts[known]) <= GOAL))}/{len(flat)} | "
            f"{_mm(grasp[np.isfinite(grasp)].max()) if np.isfinite(grasp).any() else '-'} | "
            + "; ".join(_heights(true.heights, calibrated.heights) for true, calibrated in runs) + " |")
    return lines


def _heights(true: dict, calibrated: dict) -> str:
    """The parts' inferred heights of one seed, true / calibrated run, mm (stationary parts left out)."""
    return ", ".join(f"{name} {true[name] * 1e3:.1f}/{calibrated.get(name, float('nan')) * 1e3:.1f}"
                     for name in true if true[name] != 0.0) or "-"
