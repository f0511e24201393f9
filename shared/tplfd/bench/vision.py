"""Vision figures on the simulated cell, by detector: ``tplfd bench vision [--quick]``.

Per image: feature detection, matching across the demonstrations (per image), and for a new
scene the localisation of every object (model building once per object), with the localisation
error against the simulator's true poses; the hand detector's time per image; and the in-process
reproduction of a new scene (``reproduce``: features where the model's objects are, localisation,
TP-GMR, cut-in) against the same with the whole image's features.
"""

from __future__ import annotations

import time

import numpy as np

from tplfd.bench import outline
from tplfd.errors import FrameNotFoundError
from tplfd.learn import group_redundant
from tplfd.sim.cell import simulate_demos, simulate_scene
from tplfd.sim.tasks import make_task
from tplfd.vision.config import VisionConfig
from tplfd.vision.features import detect_features
from tplfd.vision.frames import candidate_frames
from tplfd.vision.hands import make_hand_detector
from tplfd.vision.matching import match_across
from tplfd.vision.object_model import build_object_models, locate

TASKS = ("glue", "pick_place", "sort_boards", "battery_in_holder", "bolt")
DETECTORS = ("sift", "orb", "akaze")
STAGE_REPEATS = 3     # the stages' CPU per scene: the least of this many reproductions (the load
                      # of a shared machine only adds to it)


def _in_part(pose: np.ndarray, pos: np.ndarray, ang: float) -> np.ndarray:
    """A table frame in a part's coordinates: (x, y, angle)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    local = np.array([[c, s], [-s, c]]) @ (pos - pose[:2])
    return np.array([*local, np.angle(np.exp(1j * (ang - pose[2])))])


def _part_models(models, poses, parts) -> dict:
    """For each task part, the object model (largest first) whose fitted lead frame stays at one
    place on the part across the demonstrations, or None."""
    found = {}
    for part in parts:
        steady = [model for model in models
                  if np.array([_in_part(p[part], d[:2], d[2]) for p, d in zip(poses, model.demo_poses)])[:, :2]
                  .std(axis=0).max() < 0.001]
        found[part] = max(steady, key=len, default=None)
    return found


def bench_task(task: str, detector: str, n_scenes: int) -> dict:
    config = VisionConfig(detector=detector)
    camera, images, _, poses = simulate_demos(task, 5, seed=0)
    clock = time.perf_counter()
    features = [detect_features(image, config, f"demo_{m + 1:02d}") for m, image in enumerate(images)]
    t_detect = (time.perf_counter() - clock) / len(images)
    clock = time.perf_counter()
    tracks = match_across(features, config)
    t_match = (time.perf_counter() - clock) / len(images)
    frames = candidate_frames(features, tracks, camera)
    labels, leads = group_redundant(frames.pos, frames.ang, frames.conf)
    parts = [p for p in make_task(task).relevant if p != "hand"]
    clock = time.perf_counter()
    models = build_object_models(features, tracks, labels, leads, camera, config)
    t_build = (time.perf_counter() - clock) / len(models)
    t_locate, errors, failures = [], [], 0
    for part, model in _part_models(models, poses, parts).items():
        if model is None:
            failures += n_scenes
            continue
        lead_on_part = np.mean([_in_part(p[part], d[:2], d[2]) for p, d in zip(poses, model.demo_poses)], axis=0)
        for k in range(n_scenes):
            image, _, truth = simulate_scene(task, seed=0, index=k)
            new = detect_features(image, config, f"scene_{k + 1:02d}")
            clock = time.perf_counter()
            try:
                pos, ang, _ = locate(model, new, camera, config)
            except FrameNotFoundError:
                failures += 1
                continue
            t_locate.append(time.perf_counter() - clock)
            error = _in_part(truth[part], pos, ang) - lead_on_part
            errors.append([np.hypot(*error[:2]), abs(error[2])])
    errors = np.array(errors).reshape(-1, 2)
    return {"features": np.mean([len(f) for f in features]), "tracks": len(tracks), "detect": t_detect,
            "match": t_match, "build": t_build,
            "locate": np.mean(t_locate) if t_locate else np.nan,
            "err_mm": 1000 * errors[:, 0].max() if len(errors) else np.nan,
            "err_deg": np.degrees(errors[:, 1].max()) if len(errors) else np.nan, "failures": failures}


def bench_hands(repeats: int) -> float:
    """Seconds per image of the shipped hand detector on a 720 x 960 scene."""
    detector = make_hand_detector("cnn")
    image, _, _ = simulate_scene("handover", seed=0, index=0)
    detector.detect(image)
    clock = time.perf_counter()
    for _ in range(repeats):
        detector.detect(image)
    return (time.perf_counter() - clock) / repeats


def bench_reproduce(task: str, n_scenes: int, quick: bool) -> None:
    """Per new scene of ``task`` (seed 1): the in-process reproduction's time with the focused
    features (tplfd.vision.focus) and with the whole image's, and how far their paths differ; then
    the CPU time of its stages: the features (vision), the localisation of the relevant frames, and
    TP-GMR with the smoothing, the transfer frame and the cut-in (``reproduce_from_poses``), of
    the reproduction of least CPU out of STAGE_REPEATS, median over the scenes."""
    from tplfd.demos import DemoSet
    from tplfd.learn import GMMConfig
    from tplfd.observation import image_observation
    from tplfd.reproduce_flow import localise, reproduce, reproduce_from_poses, scene_observation
    from tplfd.teach_config import TeachConfig
    from tplfd.teach_flow import teach

    camera, images, paths, _ = simulate_demos(task, 5, seed=1)
    config = TeachConfig(hands="off", **({"gmm": GMMConfig(n_components=12)} if quick else {}))
    names = [f"demo_{m + 1:02d}" for m in range(len(images))]
    model, _ = teach(DemoSet(camera, images, paths, names, [], []), config, task=task, force=quick)
    vision = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    focused_s, whole_s, gaps, stages = [], [], [], []
    for k in range(n_scenes):
        image, truth, _ = simulate_scene(task, seed=1, index=k)
        start = tuple(truth[0, 1:4])
        reproduce(model, image, start)                                  # warm (first call)
        clock = time.perf_counter()
        path, _ = reproduce(model, image, start)
        focused_s.append(time.perf_counter() - clock)
        clock = time.perf_counter()
        whole = reproduce_from_poses(model, localise(model, image_observation(image, vision, "scene")),
                                     start)
        whole_s.append(time.perf_counter() - clock)
        gaps.append(np.linalg.norm(path[:, 1:4] - whole[:, 1:4], axis=1).max() * 1e3)
        repeats = []
        for _ in range(STAGE_REPEATS):
            cpu = [time.process_time()]
            observation = scene_observation(model, image)
            cpu.append(time.process_time())
            located = localise(model, observation)
            cpu.append(time.process_time())
            reproduce_from_poses(model, located, start)
            cpu.append(time.process_time())
            repeats.append(np.diff(cpu) * 1e3)
        stages.append(min(repeats, key=np.sum))
    features, localisation, tpgmr = np.median(stages, axis=0)
    print(f"reproduce in process, {task:10s}: focused features {np.median(focused_s) * 1e3:6.0f} ms, "
          f"whole image {np.median(whole_s) * 1e3:6.0f} ms per image (median of {n_scenes}); "
          f"paths differ by at most {max(gaps):.3f} mm; CPU of the focused one: features "
          f"{features:.0f} ms, localisation {localisation:.0f} ms, TP-GMR + cut-in {tpgmr:.0f} ms, "
          f"in all {np.median(np.sum(stages, axis=1)):.0f} ms (least of {STAGE_REPEATS} per scene)")


def main(quick: bool = False) -> None:
    tasks = TASKS[:2] if quick else TASKS
    n_scenes = 1 if quick else 3
    print(f"{'task':18s} {'detector':8s} {'features':>8s} {'tracks':>6s} {'detect s':>9s} {'match s':>8s} "
          f"{'model s':>8s} {'locate s':>8s} {'max err mm':>10s} {'max err deg':>11s} {'not found':>9s}")
    for task in tasks:
        for detector in DETECTORS:
            r = bench_task(task, detector, n_scenes)
            print(f"{task:18s} {detector:8s} {r['features']:8.0f} {r['tracks']:6d} {r['detect']:9.3f} "
                  f"{r['match']:8.3f} {r['build']:8.3f} {r['locate']:8.3f} {r['err_mm']:10.2f} "
                  f"{r['err_deg']:11.2f} {r['failures']:9d}")
    print("detect: per image; match: matching across 5 demonstrations, per image; model: one object model; "
          "locate: one object in a new scene; errors: lead frame vs the true part pose, over the task's "
          "relevant parts (hand excluded); not found: part-scenes without a result")
    print(f"hand detector (cnn): {bench_hands(3 if quick else 20):.3f} s per 720 x 960 image")
    outline.report(outline.TASKS[:2] if quick else outline.TASKS, n_scenes)
    for task in ("pick_place", "glue"):
        bench_reproduce(task, 2 if quick else 5, quick)
