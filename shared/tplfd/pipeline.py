"""The two flows of tplfd, composed from the library: teach (Figure 4, left) and reproduce (right).

    model, report = teach(demos, TeachConfig())                 # demos: tplfd.demos.DemoSet
    model.save("model.json")
    path, located = reproduce(model, new_image, start=(0.4, 0.0, 0.3))

The CLI (``tplfd teach`` / ``tplfd reproduce``) and the services call the same steps, so each flow
is written once. The services split them where the bus sits: the vision service runs
:func:`image_observation` per image and :func:`localise`; the learner runs :func:`teach_from_observations`;
the planner runs :func:`reproduce_from_poses`.

Data conventions: a path is an array (T, 5) with columns t, x, y, z, g in the robot base frame
(metres, seconds, gripper 0 open / 1 closed). Demonstrations of any lengths are put on one time
axis by their key events (gripper switches, work-height crossings: :mod:`tplfd.learn.align`) with
``TeachConfig.n_points`` samples and the mean duration, so that the TP-GMM sees M paths of equal
length (section 3.5). The trained model and the located frames are the types of :mod:`tplfd.model`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from tplfd import config as config_files
from tplfd.errors import FrameNotFoundError, InputError
from tplfd.learn import (TPGMM, CutInConfig, GMMConfig, GroupingConfig, RelevanceConfig,
                         frames_from_poses)
from tplfd.learn.align import align_demonstrations, where_the_path_matters
from tplfd.learn.cutin import cut_in
from tplfd.learn.grouping import group_redundant
from tplfd.learn.held_out import held_out_components
from tplfd.learn.relevance import (MAX_EXACT_COMBINATIONS, reproduction_cost, select_relevant,
                                   select_relevant_exact)
from tplfd.learn.smoothing import smoothest_path
from tplfd.learn.transfer import transfer_frame, transfer_points, transfer_window
from tplfd.vision import (Camera, Features, VisionConfig, build_object_model, candidate_frames,
                          detect_features, locate, match_across)
from tplfd.model import FrameSpec, LocatedFrames, TaskModel
from tplfd.vision.hands import HandDetection, best_hand, make_hand_detector

log = logging.getLogger(__name__)

Progress = Callable[[str, int, int, str], None]      # (stage, step, total, message)


# --------------------------------------------------------------------------- configuration
@dataclasses.dataclass(frozen=True)
class TeachConfig:
    """Everything the teach flow needs, one config per stage (paper defaults, section 3).

    n_points : samples per resampled demonstration (T of the TP-GMM data)
    n_relevant : nbRelev of Algorithm 2 (paper: 2), or "auto": the smallest number of frames whose
        reproduction cost (eq. 14, averaged over the demonstrations) is within ``auto_tolerance``
        of the best over 1..``auto_max`` frames
    relevance_method : "rl" (Algorithm 2), "exact" (score every combination), or "auto": exact
        when C(P, nbRelev) * M reproductions cost no more than Algorithm 2's iterTot, else "rl"
    relevance_cost : "task" (default): eq. 14 over the whole path averaged with eq. 14 where the
        tool works (at the parts, around the gripper switches: tplfd.learn.align.where_the_path_matters);
        "path": eq. 14 alone, the paper's. Over the whole path alone the start, which lies in the
        robot base frame, made the static table frame beat the hand in a hand-over; at the working
        points alone any clutter frame ties with the table on a one-part task
    components : how K of the reproducing model (the relevant frames) is chosen when
        ``gmm.n_components`` is "auto": "held_out" (leave-one-demonstration-out error at the parts,
        tplfd.learn.held_out) or "bic" (as for the all-frames model that Algorithm 2 uses)
    hands : "auto" (a hand frame when a hand is found in every demonstration), "off", "require"
    work_height : the tool works at the parts below this height above the table, metres: the key
        events of the alignment (tplfd.learn.align) and the cut-in's approach rule
    smoothing_accel : m/s^2; the reproduced path is the one of least acceleration within TP-GMR's
        Gaussians (tplfd.learn.smoothing), this acceleration costing as much as one standard
        deviation off the mean; 0: TP-GMR's mean as it is. Of 0.3, 0.5 and 1.0 tried on 6 simulated
        task-seeds, 0.5 lowered both the error at the parts and the path's length on all six
        (docs/accuracy.md)
    transfer_frame : when every demonstration grasps and then releases, the reproducing TP-GMM also
        gets the transfer frame (grasp to release, tplfd.learn.transfer), acting from the lift above
        the grasp to the arrival above the release (``work_height``), so that the path between the
        parts heads for the release instead of the demonstrations' average direction
    """

    vision: VisionConfig = VisionConfig()
    # Task paths with ~10 segments and pauses need many Gaussians: with at most 8 the corners at
    # the grasp are cut by ~7 mm; K up to 40 (BIC-chosen) brings them under 2 mm (see the README).
    gmm: GMMConfig = GMMConfig(auto_range=(4, 40))
    grouping: GroupingConfig = GroupingConfig()
    relevance: RelevanceConfig = RelevanceConfig()
    cut_in: CutInConfig = CutInConfig()
    n_points: int = 200
    n_relevant: int | str = 2
    auto_max: int = 4
    auto_tolerance: float = 0.1
    relevance_method: str = "auto"
    relevance_cost: str = "task"
    components: str = "held_out"
    hands: str = "auto"
    work_height: float = 0.07
    smoothing_accel: float = 0.5
    transfer_frame: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.n_points, int) and self.n_points >= 10):
            raise InputError(f"n_points must be an int >= 10, got {self.n_points!r}")
        if not (self.n_relevant == "auto" or (isinstance(self.n_relevant, int) and self.n_relevant >= 1)):
            raise InputError(f"n_relevant must be an int >= 1 or 'auto', got {self.n_relevant!r}")
        if self.relevance_method not in ("auto", "rl", "exact"):
            raise InputError(f"relevance_method must be 'auto', 'rl' or 'exact', got {self.relevance_method!r}")
        if self.relevance_cost not in ("task", "path"):
            raise InputError(f"relevance_cost must be 'task' or 'path', got {self.relevance_cost!r}")
        if self.components not in ("held_out", "bic"):
            raise InputError(f"components must be 'held_out' or 'bic', got {self.components!r}")
        if self.hands not in ("auto", "off", "require"):
            raise InputError(f"hands must be 'auto', 'off' or 'require', got {self.hands!r}")
        if not (isinstance(self.auto_max, int) and self.auto_max >= 1):
            raise InputError(f"auto_max must be an int >= 1, got {self.auto_max!r}")
        if not (isinstance(self.smoothing_accel, (int, float)) and np.isfinite(self.smoothing_accel)
                and self.smoothing_accel >= 0):
            raise InputError(f"smoothing_accel must be a finite number >= 0 (m/s^2), got {self.smoothing_accel!r}")
        if not isinstance(self.transfer_frame, bool):
            raise InputError(f"transfer_frame must be true or false, got {self.transfer_frame!r}")

    @classmethod
    def from_tables(cls, tables: dict) -> "TeachConfig":
        """From a TOML-like dict: tables vision, gmm, grouping, relevance, cut_in, and [teach]."""
        defaults = cls()
        stages = ("vision", "gmm", "grouping", "relevance", "cut_in")
        unknown = sorted(set(tables) - set(stages) - {"teach"})
        if unknown:
            raise InputError(f"unknown config table(s) {unknown}; known: {sorted(stages) + ['teach']}")
        parts = {name: config_files.build(getattr(defaults, name), tables.get(name), name) for name in stages}
        teach_table = dict(tables.get("teach", {}))
        clash = sorted(set(teach_table) & set(stages))
        if clash:
            raise InputError(f"[teach] cannot set {clash}: use their own tables")
        try:
            return cls(**parts, **teach_table)
        except TypeError as error:
            raise InputError(f"[teach]: {error}") from None

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- observations
@dataclasses.dataclass
class Observation:
    """What vision sees in one image: features, and hands (best first)."""

    features: Features
    hands: list[HandDetection]


def image_observation(image: np.ndarray, vision: VisionConfig, source: str,
                      with_hands: bool = True) -> Observation:
    """Features (section 3.3) and, when asked, hand detections of one image (H, W, 3) uint8."""
    features = detect_features(image, vision, source=source)
    hands = _hand_detector(vision.hand_detector).detect(image) if with_hands else []
    return Observation(features, sorted(hands, key=lambda h: -h.confidence))


@functools.lru_cache(maxsize=4)
def _hand_detector(name: str):
    """One detector per name and process: loading its weights costs more than a detection."""
    return make_hand_detector(name)


# --------------------------------------------------------------------------- teach
@dataclasses.dataclass
class TeachReport:
    """Numbers of one teach run, printed by the CLI and published by the learner.

    diagnostics (arrays, not serialised): data (M, T, 5) the aligned demonstrations; frame_pos
    (M, F, 2) every tracked frame, labels (F,) their groups; lead_pos (M, P, 2), lead_ang (M, P) the
    lead frames (+ the hand last), A (M, P, 5, 5), b (M, P, 5) their TP-GMM frames,
    all_frames_model the TP-GMM on all P; relevant_index (Q,) the chosen ones among P,
    relevant_pos (M, Q, 2), relevant_ang (M, Q); features_uv per demonstration
    """

    features: list[int]
    tracked: int
    groups: int
    leads: list[int]
    relevant: list[int]
    hand_frame: bool
    n_components: int
    em_converged: bool
    em_steps: int
    in_sample: dict
    timings: dict
    diagnostics: dict = dataclasses.field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        """The numbers, JSON-serialisable (without the arrays of ``diagnostics``)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if k != "diagnostics"}

    def lines(self) -> list[str]:
        return [
            f"features per demonstration: {self.features}",
            f"frames matched in all demonstrations: {self.tracked}",
            f"groups of redundant frames: {self.groups}; lead frames: {len(self.leads)}"
            + (" + the hand" if self.hand_frame else ""),
            f"relevant frames: {self.relevant}",
            f"TP-GMM: {self.n_components} Gaussians, EM converged={self.em_converged} in {self.em_steps} steps",
            "reproduction of the demonstrations (mean over demos, mm): "
            + ", ".join(f"{k} {v * 1000:.1f}" for k, v in self.in_sample.items()),
            "timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in self.timings.items()),
        ]


def teach(demos, config: TeachConfig = TeachConfig(), task: str = "task",
          progress: Progress | None = None) -> tuple[TaskModel, TeachReport]:
    """The whole training flow of Figure 4 from a DemoSet (images, paths, camera)."""
    observations = []
    t0 = time.perf_counter()
    for m, (image, name) in enumerate(zip(demos.images, demos.names)):
        observations.append(image_observation(image, config.vision, name, config.hands != "off"))
        _report(progress, "features", m + 1, len(demos.images), f"{name}: {len(observations[-1].features.uv)} features")
    features_time = time.perf_counter() - t0
    model, report = teach_from_observations(observations, demos.paths, demos.camera, config, task, progress)
    report.timings = {"features": features_time, **report.timings}
    return model, report


def teach_from_observations(observations: Sequence[Observation], paths: Sequence[np.ndarray], camera: Camera,
                            config: TeachConfig = TeachConfig(), task: str = "task",
                            progress: Progress | None = None) -> tuple[TaskModel, TeachReport]:
    """Teach from the vision of each demonstration image and the demonstrated paths."""
    if len(observations) != len(paths):
        raise InputError(f"{len(observations)} images but {len(paths)} paths: one image per demonstration")
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    data, _ = align_demonstrations(paths, config.n_points, camera.table_z, config.work_height)
    features = [o.features for o in observations]

    tracks = match_across(features, config.vision)                                 # section 3.3
    frames = candidate_frames(features, tracks, camera)
    timings["matching"] = time.perf_counter() - clock
    _report(progress, "matching", 1, 1, f"{len(frames)} frames matched in all demonstrations")

    clock = time.perf_counter()
    g = config.grouping
    labels, leads = group_redundant(frames.pos, frames.ang, frames.conf, config=g)  # Alg. 1
    timings["grouping"] = time.perf_counter() - clock
    _report(progress, "grouping", 1, 1, f"{labels.max() + 1} groups, {len(leads)} lead frames")

    # Each lead frame's pose in each demonstration by the rigid fit of its whole object, the same fit
    # that localises it in a new scene (section 3.7): a single keypoint's orientation is ~10 deg off,
    # which moves a grasp 5 cm from the frame's origin by ~9 mm.
    clock = time.perf_counter()
    objects = [build_object_model(features, tracks, np.flatnonzero(labels == labels[lead]), int(lead), camera,
                                  config.vision, name=f"frame {lead}") for lead in leads]
    timings["object models"] = time.perf_counter() - clock
    pos = np.stack([o.demo_poses[:, :2] for o in objects], axis=1)                  # (M, P, 2)
    ang = np.stack([o.demo_poses[:, 2] for o in objects], axis=1)                   # (M, P)
    keep = _one_lead_per_moving_part(pos, ang, objects, config.grouping)
    leads, objects, pos, ang = leads[keep], [objects[i] for i in keep], pos[:, keep], ang[:, keep]
    oriented = np.ones(len(leads), dtype=bool)
    hand_pos = _hand_positions(observations, camera, config.hands)
    if hand_pos is not None:                                                       # section 3.3, hands
        pos = np.concatenate([pos, hand_pos[:, None]], axis=1)
        ang = np.concatenate([ang, np.zeros((len(paths), 1))], axis=1)
        oriented = np.r_[oriented, False]
    if isinstance(config.n_relevant, int) and config.n_relevant > pos.shape[1]:
        raise InputError(f"n_relevant={config.n_relevant} but only {pos.shape[1]} lead frames were found")
    A, b = frames_from_poses(pos, ang)

    clock = time.perf_counter()
    stage_progress = _stage(progress, "tpgmm")
    all_frames = _fit(data, A, b, oriented, config.gmm, stage_progress)            # section 3.5
    timings["tpgmm all frames"] = time.perf_counter() - clock

    clock = time.perf_counter()
    cost_mask = where_the_path_matters(data, camera.table_z, config.work_height) if config.relevance_cost == "task" else None
    relevant = _relevant_frames(all_frames, data, A, b, cost_mask, config, _stage(progress, "relevance"))  # Alg. 2
    timings["relevance"] = time.perf_counter() - clock

    clock = time.perf_counter()
    A_model, b_model, oriented_model = A[:, relevant], b[:, relevant], oriented[relevant]
    transfer = config.transfer_frame and _transfer_frames(data)
    if transfer:                                                                   # tplfd.learn.transfer
        A_model, b_model = (np.concatenate([x, y[:, None]], axis=1) for x, y in zip((A_model, b_model), transfer))
        oriented_model = np.r_[oriented_model, True]
    window = transfer_window(data, camera.table_z, config.work_height) if transfer else None
    windows = {len(relevant): window} if window is not None else {}
    gmm = _reproduction_gmm(data, A_model, b_model, oriented_model, windows, camera.table_z, config)
    tpgmm = _fit(data, A_model, b_model, oriented_model, gmm, stage_progress)
    for frame, (start, end) in windows.items():
        tpgmm.set_window(frame, start, end)
    specs = [FrameSpec("hand", "hand", None) if q == len(leads) else FrameSpec(objects[q].name, "object", objects[q])
             for q in relevant]
    timings["tpgmm relevant frames"] = time.perf_counter() - clock

    in_sample = {"all frames d_all": _mean_cost(all_frames, data, A, b, np.arange(A.shape[1])),
                 "relevant frames d_all": _mean_cost(tpgmm, data, A_model, b_model, np.arange(A_model.shape[1]))}
    report = TeachReport(features=[len(f.uv) for f in features], tracked=len(frames),
                         groups=int(labels.max() + 1), leads=[int(x) for x in leads],
                         relevant=[s.name for s in specs], hand_frame=hand_pos is not None,
                         n_components=tpgmm.n_components, em_converged=tpgmm.report.converged,
                         em_steps=tpgmm.report.n_steps, in_sample=in_sample, timings=timings,
                         diagnostics={"frame_pos": frames.pos, "labels": labels, "data": data,
                                      "lead_pos": pos, "lead_ang": ang, "relevant_index": relevant,
                                      "A": A, "b": b, "all_frames_model": all_frames,
                                      "model_A": A_model, "model_b": b_model,
                                      "relevant_pos": pos[:, relevant], "relevant_ang": ang[:, relevant],
                                      "features_uv": [f.uv for f in features]})
    model = TaskModel(task=task, camera=camera, frames=specs, tpgmm=tpgmm,
                      duration=float(data[0, -1, 0]), n_points=config.n_points,
                      detector=config.vision.detector, config=config.to_dict(),
                      summary=report.to_dict(), transfer_frame=bool(transfer))
    return model, report


def _transfer_frames(data: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The transfer frame of every demonstration, A (M, 5, 5) and b (M, 5), or None if one has no
    grasp followed by a release (tplfd.learn.transfer).  data : (M, T, 5), aligned."""
    points = [transfer_points(path) for path in data]
    if any(p is None for p in points):
        return None
    frames = [transfer_frame(*p) for p in points]
    return np.stack([f[0] for f in frames]), np.stack([f[1] for f in frames])


def _one_lead_per_moving_part(pos: np.ndarray, ang: np.ndarray, objects, grouping: GroupingConfig,
                              still: float = 0.005) -> np.ndarray:
    """Indices of the lead frames to keep: Algorithm 1 again, on the poses fitted to whole objects.

    Noisy keypoint angles can split one rigid part into two groups; on the fitted poses (0.1 mm,
    0.1 deg) the test of eq. 7 merges them, and the lead whose object model has the most features
    stays. Frames that do not move (spread < ``still`` metres: the table, a fixed plate) are all
    one frame for the TP-GMM and are left as they are.
    pos : (M, P, 2);  ang : (M, P);  objects : P ObjectModels;  returns sorted indices (P',)
    """
    moving = np.flatnonzero(pos.std(axis=0).max(axis=1) > still)
    if moving.size < 2:
        return np.arange(pos.shape[1])
    sizes = np.array([len(objects[i]) for i in moving], dtype=float)
    _, leads = group_redundant(pos[:, moving], ang[:, moving], sizes, config=grouping)
    static = np.setdiff1d(np.arange(pos.shape[1]), moving)
    return np.sort(np.r_[static, moving[leads]]).astype(int)


def _reproduction_gmm(data, A, b, oriented, windows, table_z: float, config: TeachConfig) -> GMMConfig:
    """The GMM settings of the model that reproduces: K by held-out demonstrations, scored where the
    tool works at the parts (``TeachConfig.components``; see tplfd.learn.held_out)."""
    if config.gmm.n_components != "auto" or config.components != "held_out" or len(data) < 3:
        return config.gmm
    at_parts = data[:, :, 3] - table_z < config.work_height                         # (M, T)
    k, _ = held_out_components(data, A, b, oriented, at_parts, config.gmm, windows)
    return dataclasses.replace(config.gmm, n_components=k)


def _fit(data, A, b, oriented, gmm: GMMConfig, progress) -> TPGMM:
    return TPGMM(config=gmm).fit(data, A, b, oriented, progress=progress)


def _mean_cost(model: TPGMM, data, A, b, frames, mask=None) -> float:
    return float(np.mean([reproduction_cost(model, data, A, b, m, frames, mask) for m in range(len(data))]))


def _relevant_frames(model: TPGMM, data, A, b, mask, config: TeachConfig, progress) -> np.ndarray:
    """Algorithm 2 with nbRelev fixed, or the smallest nbRelev that is nearly as good as more."""
    n_frames = A.shape[1]
    if config.n_relevant != "auto":
        return _select(model, data, A, b, mask, config.n_relevant, config, progress)
    best: list[tuple[float, np.ndarray]] = []
    for n in range(1, min(config.auto_max, n_frames) + 1):
        chosen = _select(model, data, A, b, mask, n, config, progress)
        best.append((_mean_cost(model, data, A, b, chosen, mask), chosen))
    floor = min(cost for cost, _ in best)
    return next(chosen for cost, chosen in best if cost <= floor * (1 + config.auto_tolerance) + 1e-4)


def _select(model: TPGMM, data, A, b, mask, n_relevant: int, config: TeachConfig, progress) -> np.ndarray:
    """n_relevant frames by Algorithm 2 or by the exact search (see TeachConfig.relevance_method)."""
    relevance = dataclasses.replace(config.relevance, n_relevant=n_relevant)
    n_frames = A.shape[1]
    combinations = math.comb(n_frames, n_relevant)
    _, iter_tot = relevance.resolved(n_frames)
    exact = config.relevance_method == "exact" or (
        config.relevance_method == "auto" and combinations <= MAX_EXACT_COMBINATIONS
        and combinations * len(data) <= iter_tot)
    if exact:
        return np.sort(select_relevant_exact(model, data, A, b, n_relevant, mask))
    return np.sort(select_relevant(model, data, A, b, config=relevance, progress=progress, mask=mask))


def _hand_positions(observations: Sequence[Observation], camera: Camera, mode: str) -> np.ndarray | None:
    """Table position (M, 2) of the best hand in each demonstration, or None (section 3.3)."""
    if mode == "off":
        return None
    best = [best_hand(o.hands) for o in observations]
    if any(h is None for h in best):
        if mode == "require":
            missing = [o.features.source for o, h in zip(observations, best) if h is None]
            raise InputError(f"hands='require' but no hand was found in {missing}")
        return None
    centres = np.array([[(h.box[0] + h.box[2]) / 2, (h.box[1] + h.box[3]) / 2] for h in best])
    return camera.pixel_to_table(centres)


def _report(progress: Progress | None, stage: str, step: int, total: int, message: str) -> None:
    log.info("%s %d/%d: %s", stage, step, total, message)
    if progress is not None:
        progress(stage, step, total, message)


def _stage(progress: Progress | None, stage: str):
    """Adapt a pipeline progress callback to the learn callbacks (step, total, message)."""
    if progress is None:
        return None
    return lambda step, total, message: progress(stage, step, total, message)


# --------------------------------------------------------------------------- reproduce
def localise(model: TaskModel, observation: Observation, camera: Camera | None = None) -> LocatedFrames:
    """Find the model's relevant frames in a new image (section 3.7); FrameNotFoundError if one is missing."""
    camera = camera or model.camera
    names, pos, ang, support = [], [], [], []
    vision = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    for spec in model.frames:
        if spec.kind == "hand":
            hand = best_hand(observation.hands)
            if hand is None:
                raise FrameNotFoundError(f"the hand frame is not found in {observation.features.source}: "
                                         "no hand detected")
            centre = np.array([[(hand.box[0] + hand.box[2]) / 2, (hand.box[1] + hand.box[3]) / 2]])
            p, a, n = camera.pixel_to_table(centre)[0], 0.0, int(round(100 * hand.confidence))
        else:
            p, a, n = locate(spec.object_model, observation.features, camera, vision)
        names.append(spec.name)
        pos.append(p)
        ang.append(a)
        support.append(n)
    return LocatedFrames(names, np.array(pos).reshape(-1, 2), np.array(ang), np.array(support))


def reproduce_from_poses(model: TaskModel, located: LocatedFrames, start: Sequence[float] | None = None,
                         approach_distance: float = 0.07) -> np.ndarray:
    """TP-GMR path (eqs. 17-24) for the located frames, then the cut-in from ``start`` (section 3.8).

    start : (3,) the robot's current tool point, or None for no cut-in
    returns : array, shape (T', 5), columns t, x, y, z, g (g binarised at 0.5)
    """
    if located.names != [f.name for f in model.frames]:
        raise InputError(f"located frames {located.names} do not match the model's {[f.name for f in model.frames]}")
    A, b = frames_from_poses(located.pos, located.ang)
    path = tpgmr_path(model.tpgmm, A, b, model.duration, model.n_points, model.smoothing_accel,
                      frames=np.arange(len(model.frames)))
    points = transfer_points(path) if model.transfer_frame else None
    if points is not None:                # the grasp and release of the visual frames' path
        A_t, b_t = transfer_frame(*points)
        path = tpgmr_path(model.tpgmm, np.concatenate([A, A_t[None]]), np.concatenate([b, b_t[None]]),
                          model.duration, model.n_points, model.smoothing_accel)
    if start is None:
        return path
    start = np.asarray(start, dtype=float)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise InputError(f"start must be a finite point (x, y, z), got {start.tolist()}")
    latest = cut_in_limit(path, located.pos, model.camera.table_z, approach_distance)
    return cut_in(path, start, latest=latest)


def tpgmr_path(tpgmm: TPGMM, A: np.ndarray, b: np.ndarray, duration: float, n_points: int,
               smoothing_accel: float = 0.0, frames: np.ndarray | None = None) -> np.ndarray:
    """The TP-GMR path (eqs. 17-24) of the model's frames (all, or those named by ``frames``), sampled
    on ``n_points`` over ``duration``, smoothed within its Gaussians when ``smoothing_accel`` > 0
    (m/s^2, tplfd.learn.smoothing).

    A : array, shape (Q, 5, 5);  b : array, shape (Q, 5), the poses of the Q frames used
    returns : array, shape (n_points, 5), columns t, x, y, z, g (g binarised at 0.5)
    """
    t = np.linspace(0.0, duration, n_points)
    mu, sigma = tpgmm.reproduce(A, b, t, frames=frames)
    if smoothing_accel > 0:
        mu = smoothest_path(mu, sigma, t, smoothing_accel)
    path = np.column_stack([t, mu])
    path[:, 4] = (path[:, 4] > 0.5).astype(float)
    return path


def cut_in_limit(path: np.ndarray, frame_pos: np.ndarray, table_z: float, approach_distance: float) -> int:
    """Last index the cut-in may take: before the first gripper event, the first point within
    ``approach_distance`` of the table, or of a relevant frame's origin (section 3.8's rule would
    otherwise skip the grasp)."""
    candidates = [len(path) - 1]
    events = np.flatnonzero(np.diff(path[:, 4]) != 0)
    if events.size:
        candidates.append(int(events[0]))
    near_table = np.flatnonzero(path[:, 3] - table_z < approach_distance)
    if near_table.size:
        candidates.append(int(near_table[0]))
    if len(frame_pos):
        frame_xyz = np.column_stack([frame_pos, np.full(len(frame_pos), table_z)])
        dist = np.linalg.norm(path[:, None, 1:4] - frame_xyz[None], axis=-1).min(axis=1)
        near_frame = np.flatnonzero(dist < approach_distance)
        if near_frame.size:
            candidates.append(int(near_frame[0]))
    return max(0, min(candidates))


def reproduce(model: TaskModel, image: np.ndarray, start: Sequence[float] | None = None,
              camera: Camera | None = None, source: str = "new image") -> tuple[np.ndarray, LocatedFrames]:
    """New image -> path: features, localisation of the relevant frames, TP-GMR, cut-in."""
    vision = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    needs_hand = any(f.kind == "hand" for f in model.frames)
    observation = image_observation(image, vision, source, with_hands=needs_hand)
    located = localise(model, observation, camera)
    return reproduce_from_poses(model, located, start), located
