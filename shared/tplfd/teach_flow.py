"""The teach flow (Figure 4, left): demonstration images and paths -> a task model.

    model, report = teach(demos, TeachConfig())                 # demos: tplfd.demos.DemoSet
    model.save("model.json")

The learner service runs :func:`teach_from_observations` on what the vision service saw
(:func:`tplfd.observation.image_observation` per image); :func:`teach` does both in one process.
Demonstrations of any lengths are put on one time axis by their key events (gripper switches,
work-height crossings: :mod:`tplfd.learn.align`) with ``TeachConfig.n_points`` samples and the mean
duration, so that the TP-GMM sees M paths of equal length (section 3.5).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Sequence

import numpy as np

from tplfd.errors import InputError, ModelCheckError
from tplfd.learn import TPGMM, GMMConfig, frames_from_poses
from tplfd.learn.align import align_demonstrations, where_the_path_matters
from tplfd.learn.grouping import group_redundant
from tplfd.learn.explain import seen_near, unexplained_points
from tplfd.learn.held_out import held_out_components, held_out_error
from tplfd.learn.selection import mean_cost, one_lead_per_moving_part, relevant_frames
from tplfd.learn.transfer import transfer_frame, transfer_points, transfer_window
from tplfd.learn.yaw import N_YAW_COLUMNS, learn_encoding
from tplfd.model import FrameSpec, TaskModel
from tplfd.observation import Observation, image_observation
from tplfd.teach_config import TeachConfig
from tplfd.vision import Camera, CandidateFrames, build_object_model, candidate_frames, match_across
from tplfd.vision.outline import CARRIED, OutlineFrames, outline_frames
from tplfd.vision.hands import best_hand
from tplfd.vision.heights import frame_height, heights_text, poses_at_height

log = logging.getLogger(__name__)

Progress = Callable[[str, int, int, str], None]      # (stage, step, total, message)


@dataclasses.dataclass
class TeachReport:
    """Numbers of one teach run, printed by the CLI and published by the learner.

    Parameters
    ----------
    features : list of int
        Features detected per demonstration image.
    tracked : int
        Keypoint frames matched in all demonstrations.
    groups : int
        Groups of redundant frames (Algorithm 1).
    leads : list of int
        The lead frames kept, indices into the pool of keypoint then outline frames.
    relevant : list of str
        Names of the frames of the model (Algorithm 2's choice).
    hand_frame : bool
        Whether a hand frame was among the candidates.
    n_components, em_converged, em_steps : int, bool, int
        The reproducing TP-GMM's K and its EM's end.
    in_sample : dict of str to float
        Mean d_all (m) of the demonstrations reproduced with all frames and with the relevant ones.
    timings : dict of str to float
        s per stage.
    heights : dict of str to dict
        Per relevant frame its inferred height above the table (tplfd.vision.heights).
    outlines : int
        Outline frames matched in all demonstrations.
    held_out_mm : float or None
        The leave-one-demonstration-out error at the parts, mm; None if not checked.
    warnings : list of str
        What ``force`` let pass.
    diagnostics : dict
        Arrays, not serialised: data (M, T, 5) the aligned demonstrations; frame_pos (M, F, 2)
        every tracked frame, labels (F,) their groups; lead_pos (M, P, 2), lead_ang (M, P) the
        lead frames (+ the hand last), A (M, P, 5, 5), b (M, P, 5) their TP-GMM frames,
        all_frames_model the TP-GMM on all P; relevant_index (Q,) the chosen ones among P,
        relevant_pos (M, Q, 2), relevant_ang (M, Q); features_uv per demonstration.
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
    heights: dict = dataclasses.field(default_factory=dict)
    outlines: int = 0
    held_out_mm: float | None = None
    warnings: list[str] = dataclasses.field(default_factory=list)
    diagnostics: dict = dataclasses.field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        """The numbers as JSON types.

        Returns
        -------
        dict
            Every field but ``diagnostics``.
        """
        return {k: v for k, v in dataclasses.asdict(self).items() if k != "diagnostics"}

    def lines(self) -> list[str]:
        """The report as the CLI prints it.

        Returns
        -------
        list of str
            One line per figure, then a ``WARNING:`` line per warning.
        """
        return [
            f"features per demonstration: {self.features}",
            f"frames matched in all demonstrations: {self.tracked} keypoint frames, {self.outlines} outline frames",
            f"groups of redundant frames: {self.groups}; lead frames: {len(self.leads)}"
            + (" + the hand" if self.hand_frame else ""),
            f"relevant frames: {self.relevant}",
            "heights of the relevant frames above the table (mm, inferred: tplfd.vision.heights): "
            + heights_text(self.heights),
            f"TP-GMM: {self.n_components} Gaussians, EM converged={self.em_converged} in {self.em_steps} steps",
            "reproduction of the demonstrations (mean over demos, mm): "
            + ", ".join(f"{k} {v * 1000:.1f}" for k, v in self.in_sample.items()),
            "timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in self.timings.items()),
        ] + ([f"held-out reproduction at the parts: {self.held_out_mm:.2f} mm"] if self.held_out_mm is not None
             else []) + [f"WARNING: {w}" for w in self.warnings]


def teach(demos, config: TeachConfig = TeachConfig(), task: str = "task",
          progress: Progress | None = None, force: bool = False) -> tuple[TaskModel, TeachReport]:
    """The whole training flow of Figure 4 from a DemoSet (images, paths, camera).

    Parameters
    ----------
    demos : tplfd.demos.DemoSet
        M demonstration images (H, W, 3) uint8, their paths (T_m, 5) or (T_m, 6) (t in s, x, y, z
        in m, g, yaw in rad), and the camera.
    config : TeachConfig
        Every stage's settings.
    task : str
        The model's task name.
    progress : callable(stage, step, total, message) or None
        Called as the stages advance.
    force : bool
        Write the model even if it fails its held-out check; the report's ``warnings`` say so.

    Returns
    -------
    model : TaskModel
        The relevant frames' object models and the TP-GMM.
    report : TeachReport
        What each stage found, and its timings.

    Raises
    ------
    InputError
        If an image has no features, or no frame is seen in every demonstration.
    ModelCheckError
        When the model misses its held-out demonstrations at the parts
        (``TeachConfig.max_held_out_mm``), unless ``force``.
    """
    observations = []
    t0 = time.perf_counter()
    for m, (image, name) in enumerate(zip(demos.images, demos.names)):
        observations.append(image_observation(image, config.vision, name, config.hands != "off"))
        _report(progress, "features", m + 1, len(demos.images), f"{name}: {len(observations[-1].features.uv)} features")
    features_time = time.perf_counter() - t0
    model, report = teach_from_observations(observations, demos.paths, demos.camera, config, task, progress, force)
    report.timings = {"features": features_time, **report.timings}
    return model, report


def teach_from_observations(observations: Sequence[Observation], paths: Sequence[np.ndarray], camera: Camera,
                            config: TeachConfig = TeachConfig(), task: str = "task",
                            progress: Progress | None = None, force: bool = False) -> tuple[TaskModel, TeachReport]:
    """Teach from the vision of each demonstration image and the demonstrated paths.

    Parameters
    ----------
    observations : sequence of Observation
        What vision saw in each demonstration image (features, hands, the image if at hand).
    paths : sequence of ndarray, shape (T_m, 5) or (T_m, 6)
        The demonstrated paths, one per observation: t (s), x, y, z (m), g, and the yaw (rad).
    camera : Camera
        The camera model of the images (pixels to table).
    config, task, progress, force
        As in :func:`teach`.

    Returns
    -------
    model : TaskModel
    report : TeachReport
        As in :func:`teach` (no features timing).

    Raises
    ------
    InputError
        If the numbers of observations and paths differ, no frame is seen in every
        demonstration, or fewer lead frames are found than ``n_relevant``.
    ModelCheckError
        When the model fails its held-out check, unless ``force``.
    """
    if len(observations) != len(paths):
        raise InputError(f"{len(observations)} images but {len(paths)} paths: one image per demonstration")
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    data, _ = align_demonstrations(paths, config.n_points, camera.table_z, config.work_height)
    features = [o.features for o in observations]

    tracks, unmatched = _tracks(features, config)                                 # section 3.3
    timings["matching"] = time.perf_counter() - clock
    clock = time.perf_counter()
    outlines = _outline_frames(observations, camera, config, tracks)              # tplfd.vision.outline
    timings["outlines"] = time.perf_counter() - clock
    if unmatched is not None and (outlines is None or not len(outlines)):
        raise unmatched
    frames = _keypoint_frames(features, tracks, camera)
    _report(progress, "matching", 1, 1, f"{len(frames)} frames matched in all demonstrations"
            + (f", {len(outlines)} outline frames" if outlines is not None else ""))

    # One pool: the keypoint frames, then the outline frames (confidence 0: a keypoint frame of the
    # same part leads its group, as it did before outline frames existed).
    clock = time.perf_counter()
    n_keys = len(frames)
    pool_pos, pool_ang, pool_conf = frames.pos, frames.ang, frames.conf
    if outlines is not None and len(outlines):
        pool_pos = np.concatenate([pool_pos, outlines.pos], axis=1)
        pool_ang = np.concatenate([pool_ang, outlines.ang], axis=1)
        pool_conf = np.r_[pool_conf, np.zeros(len(outlines))]
    if pool_pos.shape[1] == 0:
        raise InputError("no frame is seen in every demonstration: no feature is matched across them and no "
                         "matte part moves between them")
    labels, leads = group_redundant(pool_pos, pool_ang, pool_conf, config=config.grouping)  # Alg. 1
    leads = np.array([_outline_lead(labels, lead, n_keys) for lead in leads], dtype=int)
    timings["grouping"] = time.perf_counter() - clock
    _report(progress, "grouping", 1, 1, f"{labels.max() + 1} groups, {len(leads)} lead frames")

    # Each keypoint lead frame's pose in each demonstration by the rigid fit of its whole object, the
    # same fit that localises it in a new scene (section 3.7): a single keypoint's orientation is ~10 deg
    # off, which moves a grasp 5 cm from the frame's origin by ~9 mm. An outline lead is its fitted outline.
    clock = time.perf_counter()
    objects = [build_object_model(features, tracks, _keypoint_members(labels, lead, n_keys), int(lead), camera,
                                  config.vision, name=f"frame {lead}") if lead < n_keys
               else outlines.models[lead - n_keys] for lead in leads]
    leads, objects = _locatable(leads, objects, n_keys, config.vision.min_inliers)
    pos = np.stack([o.demo_poses[:, :2] for o in objects], axis=1)                  # (M, P, 2)
    ang = np.stack([o.demo_poses[:, 2] for o in objects], axis=1)                   # (M, P)
    # merged on one part, the object with the most features leads; an outline before an object of
    # fewer than CARRIED tracked keypoints (the outline carries that part: _outline_lead)
    sizes = np.array([0.5 if lead >= n_keys else len(o) if len(_keypoint_members(labels, lead, n_keys)) >= CARRIED
                      else 0 for o, lead in zip(objects, leads)])
    keep = one_lead_per_moving_part(pos, ang, sizes, config.grouping)
    leads, objects = leads[keep], [objects[i] for i in keep]
    is_outline = leads >= n_keys
    # each part's features back-projected on the plane of its top face (tplfd.vision.heights); an
    # outline, fitted on the table plane, has its frame moved along the rays to that plane
    at_work = where_the_path_matters(data, camera.table_z, config.work_height).all(axis=0)
    heights = [frame_height(camera, o.demo_poses, data[:, :, 1:4], at_work, o.oriented if outline else True)
               for o, outline in zip(objects, is_outline)]
    objects = [o if h.height == 0.0 else o.lifted(camera, h.height) if outline else
               build_object_model(features, tracks, _keypoint_members(labels, lead, n_keys), int(lead), camera,
                                  config.vision, name=o.name, height=h.height)
               for o, h, lead, outline in zip(objects, heights, leads, is_outline)]
    timings["object models"] = time.perf_counter() - clock
    pos = np.stack([o.demo_poses[:, :2] for o in objects], axis=1)                  # (M, P, 2)
    ang = np.stack([o.demo_poses[:, 2] for o in objects], axis=1)                   # (M, P)
    oriented = np.array([o.oriented if outline else True for o, outline in zip(objects, is_outline)], dtype=bool)
    hand_pos = _hand_positions(observations, camera, config.hands)
    if hand_pos is not None:                                                       # section 3.3, hands
        hand_poses = np.column_stack([hand_pos, np.zeros(len(hand_pos))])
        heights.append(frame_height(camera, hand_poses, data[:, :, 1:4], at_work, oriented=False))
        hand_pos = poses_at_height(camera, hand_poses, heights[-1].height)[:, :2]
        pos = np.concatenate([pos, hand_pos[:, None]], axis=1)
        ang = np.concatenate([ang, np.zeros((len(paths), 1))], axis=1)
        oriented = np.r_[oriented, False]
    if isinstance(config.n_relevant, int) and config.n_relevant > pos.shape[1]:
        names = [o.name for o in objects] + (["hand"] if hand_pos is not None else [])
        at_parts = data[:, :, 3] - camera.table_z < config.work_height
        raise InputError(f"n_relevant={config.n_relevant} but only {pos.shape[1]} lead frames were found"
                         + _unexplained(data, at_parts, pos, ang, oriented, names, frames.pos, outlines, features,
                                        camera))
    # the tool's yaw relative to every oriented frame (tplfd.learn.yaw), or the position-only model
    yaw = learn_encoding(data, ang[:, oriented]) if config.yaw and data.shape[2] == 6 else None
    data = yaw.data(data) if yaw else data[..., :5]
    A, b = frames_from_poses(pos, ang)
    if yaw:
        A, b = yaw.frames(A, b)

    clock = time.perf_counter()
    stage_progress = _stage(progress, "tpgmm")
    all_frames = _fit(data, A, b, oriented, config.gmm, stage_progress)            # section 3.5
    timings["tpgmm all frames"] = time.perf_counter() - clock

    clock = time.perf_counter()
    relevant = relevant_frames(all_frames, data, A, b, relevance_mask(data, camera.table_z, config),  # Alg. 2
                               config.n_relevant, config.relevance,
                               config.relevance_method, config.auto_max, config.auto_tolerance,
                               _stage(progress, "relevance"))
    timings["relevance"] = time.perf_counter() - clock

    clock = time.perf_counter()
    A_model, b_model, oriented_model = A[:, relevant], b[:, relevant], oriented[relevant]
    transfer = config.transfer_frame and _transfer_frames(data)
    if transfer and yaw:
        transfer = yaw.frames(*transfer)
    if transfer:                                                                   # tplfd.learn.transfer
        A_model, b_model = (np.concatenate([x, y[:, None]], axis=1) for x, y in zip((A_model, b_model), transfer))
        oriented_model = np.r_[oriented_model, True]
    window = transfer_window(data, camera.table_z, config.work_height) if transfer else None
    windows = {len(relevant): window} if window is not None else {}
    gmm, held_out = _reproduction_gmm(data, A_model, b_model, oriented_model, windows, camera.table_z, config)
    tpgmm = _fit(data, A_model, b_model, oriented_model, gmm, stage_progress)
    for frame, (start, end) in windows.items():
        tpgmm.set_window(frame, start, end)
    specs = [FrameSpec("hand", "hand", None, heights[q].height) if q == len(leads) else
             FrameSpec(objects[q].name, "outline", objects[q], heights[q].height) if is_outline[q] else
             FrameSpec(objects[q].name, "object", objects[q], heights[q].height) for q in relevant]
    timings["tpgmm relevant frames"] = time.perf_counter() - clock

    clock = time.perf_counter()
    at_parts = data[:, :, 3] - camera.table_z < config.work_height
    warnings = []
    if config.max_held_out_mm > 0 and len(data) >= 3:                             # the model checked
        if held_out is None:
            held_out = held_out_error(data, A_model, b_model, oriented_model, at_parts, gmm, windows, _n_yaw(data))
        if held_out * 1e3 > config.max_held_out_mm:
            names = [o.name for o in objects] + (["hand"] if hand_pos is not None else [])
            problem = _why_it_fails(held_out, config.max_held_out_mm, data, at_parts, pos, ang, oriented, names,
                                    relevant, frames.pos, outlines, features, camera)
            if not force:
                raise ModelCheckError(problem + " (tplfd teach --force writes the model anyway)")
            log.warning("%s", problem)
            warnings.append(problem)
    timings["check"] = time.perf_counter() - clock

    in_sample = {"all frames d_all": mean_cost(all_frames, data, A, b, np.arange(A.shape[1])),
                 "relevant frames d_all": mean_cost(tpgmm, data, A_model, b_model, np.arange(A_model.shape[1]))}
    report = TeachReport(features=[len(f.uv) for f in features], tracked=len(frames),
                         outlines=0 if outlines is None else len(outlines),
                         held_out_mm=None if held_out is None else held_out * 1e3, warnings=warnings,
                         groups=int(labels.max() + 1), leads=[int(x) for x in leads],
                         relevant=[s.name for s in specs], hand_frame=hand_pos is not None,
                         n_components=tpgmm.n_components, em_converged=tpgmm.report.converged,
                         em_steps=tpgmm.report.n_steps, in_sample=in_sample, timings=timings,
                         heights={s.name: heights[q].to_dict() for s, q in zip(specs, relevant)},
                         diagnostics={"frame_pos": frames.pos, "labels": labels, "data": data,
                                      "lead_pos": pos, "lead_ang": ang, "relevant_index": relevant,
                                      "A": A, "b": b, "all_frames_model": all_frames,
                                      "model_A": A_model, "model_b": b_model,
                                      "relevant_pos": pos[:, relevant], "relevant_ang": ang[:, relevant],
                                      "features_uv": [f.uv for f in features]})
    model = TaskModel(task=task, camera=camera, frames=specs, tpgmm=tpgmm,
                      duration=float(data[0, -1, 0]), n_points=config.n_points,
                      detector=config.vision.detector, config=config.to_dict(),
                      summary=report.to_dict(), transfer_frame=bool(transfer), yaw=yaw)
    return model, report


def _outline_frames(observations: Sequence[Observation], camera: Camera, config: TeachConfig,
                    tracks: np.ndarray) -> OutlineFrames | None:
    """The outline frames of the demonstration images (of the parts the keypoint ``tracks`` (P, M) do
    not carry), or None when they are off or the images are not at hand (observations from features
    alone)."""
    if not config.outline_frames or any(o.image is None for o in observations):
        return None
    carried = [o.features.uv[tracks[:, m]] for m, o in enumerate(observations)]
    return outline_frames([o.image for o in observations], camera, carried)


def _tracks(features, config: TeachConfig) -> tuple[np.ndarray, InputError | None]:
    """The keypoints matched in every demonstration (section 3.3), tracks (P, M); none and the
    matching's error when there are none (outline frames may carry on)."""
    try:
        return match_across(features, config.vision), None
    except InputError as error:
        return np.zeros((0, len(features)), dtype=int), error


def _keypoint_frames(features, tracks: np.ndarray, camera: Camera) -> CandidateFrames:
    """Candidate frames of the keypoint ``tracks`` (P, M)."""
    if len(tracks) == 0:
        m = len(features)
        return CandidateFrames(np.zeros((m, 0, 2)), np.zeros((m, 0)), np.zeros(0), np.zeros(0, bool),
                               np.zeros((0, 1)))
    return candidate_frames(features, tracks, camera)


def _outline_lead(labels: np.ndarray, lead: int, n_keys: int) -> int:
    """The lead of ``lead``'s group: an outline frame of the group instead of a keypoint frame that fewer
    than CARRIED keypoint frames share (the part's outline carries it, as in :func:`outline_frames`)."""
    members = np.flatnonzero(labels == labels[lead])
    outlines = members[members >= n_keys]
    if lead < n_keys and len(outlines) and len(members) - len(outlines) < CARRIED:
        return int(outlines[0])
    return int(lead)


def _locatable(leads: np.ndarray, objects: list, n_keys: int, min_inliers: int) -> tuple[np.ndarray, list]:
    """The lead frames (P,) and their objects without the keypoint objects of fewer than ``min_inliers``
    features (``VisionConfig.min_inliers``, what a new scene's fit needs): such an object is found
    there by as few matches, which nothing checks (a lone keypoint on a plain battery's rim, chosen
    over its outline, was located 3 mm off). An outline frame (index >= ``n_keys``) always stays."""
    keep = [lead >= n_keys or len(o) >= min_inliers for lead, o in zip(leads, objects)]
    if not any(keep):
        raise InputError(f"no frame can be found again in a new scene: every keypoint object matched in all "
                         f"demonstrations holds fewer than {min_inliers} features (vision.min_inliers), and no "
                         f"matte part moves between them")
    for lead, o, ok in zip(leads, objects, keep):
        if not ok:
            log.info("%s left out of the candidate frames: %d features, a new scene's fit needs %d",
                     o.name, len(o), min_inliers)
    return leads[keep], [o for o, ok in zip(objects, keep) if ok]


def _keypoint_members(labels: np.ndarray, lead: int, n_keys: int) -> np.ndarray:
    """The keypoint frames (indices < n_keys) in the group of ``lead``."""
    members = np.flatnonzero(labels == labels[lead])
    return members[members < n_keys]


def _transfer_frames(data: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The transfer frame of every demonstration, A (M, 5, 5) and b (M, 5), or None if one has no
    grasp followed by a release (tplfd.learn.transfer).  data : (M, T, 5), aligned."""
    points = [transfer_points(path) for path in data]
    if any(p is None for p in points):
        return None
    frames = [transfer_frame(*p) for p in points]
    return np.stack([f[0] for f in frames]), np.stack([f[1] for f in frames])


def _reproduction_gmm(data, A, b, oriented, windows, table_z: float,
                      config: TeachConfig) -> tuple[GMMConfig, float | None]:
    """The GMM settings of the model that reproduces: K by held-out demonstrations, scored where the
    tool works at the parts (``TeachConfig.components``; see tplfd.learn.held_out), and that K's
    held-out error (metres; None when K was not chosen so)."""
    if config.gmm.n_components != "auto" or config.components != "held_out" or len(data) < 3:
        return config.gmm, None
    at_parts = data[:, :, 3] - table_z < config.work_height                         # (M, T)
    k, errors = held_out_components(data, A, b, oriented, at_parts, config.gmm, windows, _n_yaw(data))
    return dataclasses.replace(config.gmm, n_components=k), errors.get(k)


def _why_it_fails(held_out: float, limit_mm: float, data, at_parts, pos, ang, oriented, names, relevant,
                  keypoint_pos, outlines, features, camera: Camera) -> str:
    """The refusal of a model that misses its held-out demonstrations: the working points no frame
    explains (tplfd.learn.explain) and what vision saw near them in the first demonstration."""
    text = (f"the model misses its demonstrations at the parts by {held_out * 1e3:.1f} mm (each reproduced "
            f"by a model of the others; limit {limit_mm:g} mm)")
    chosen = [names[q] for q in relevant]
    if not unexplained_points(data, at_parts, pos, ang, oriented, names):
        unchosen = unexplained_points(data, at_parts, pos[:, relevant], ang[:, relevant], oriented[relevant], chosen)
        return text + (f"; the relevant frames {chosen} do not hold " + ", ".join(
            f"the {p.label} at ({p.xy[:, 0].mean():.3f}, {p.xy[:, 1].mean():.3f}) m" for p in unchosen)
            + " that other frames do: try --relevant auto" if unchosen else "")
    return text + _unexplained(data, at_parts, pos, ang, oriented, names, keypoint_pos, outlines, features, camera)


def _unexplained(data, at_parts, pos, ang, oriented, names, keypoint_pos, outlines, features, camera: Camera) -> str:
    """'; the grasp at (x, y) m is fixed in no frame ...' for every working point no frame explains, with
    what vision saw near it in the first demonstration ('' when every point is explained)."""
    outline_pos = outlines.pos[0] if outlines is not None else np.zeros((0, 2))
    text = ""
    for point in unexplained_points(data, at_parts, pos, ang, oriented, names):
        centre = point.xy.mean(axis=0)
        seen = seen_near(point.xy[0], features[0].uv, keypoint_pos[0], outline_pos, camera.pixel_to_table)
        text += (f"; the {point.label} at ({centre[0]:.3f}, {centre[1]:.3f}) m is fixed in no frame (it moves "
                 f"{point.spread * 1e3:.0f} mm in the closest, {point.best_frame}); near it in "
                 f"{features[0].source}: {seen}")
    return text


def relevance_mask(data: np.ndarray, table_z: float, config: TeachConfig) -> np.ndarray | None:
    """Where eq. 14's reproduction cost counts in Algorithm 2 (``config.relevance_cost``): "task",
    the working points as well as the whole path (array of bool, shape (M, T)); "path", the whole
    path alone (None). data : array, shape (M, T, 1+D), columns t, x, y, z, g, ..."""
    return where_the_path_matters(data, table_z, config.work_height) if config.relevance_cost == "task" else None


def _fit(data, A, b, oriented, gmm: GMMConfig, progress) -> TPGMM:
    return TPGMM(config=gmm).fit(data, A, b, oriented, progress=progress, n_yaw=_n_yaw(data))


def _n_yaw(data: np.ndarray) -> int:
    """The yaw's columns in the TP-GMM data (M, T, 5 or 7): t, x, y, z, g[, cos, sin]."""
    return N_YAW_COLUMNS if data.shape[-1] == 5 + N_YAW_COLUMNS else 0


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
    """Adapt a teach-flow progress callback to the learn callbacks (step, total, message)."""
    if progress is None:
        return None
    return lambda step, total, message: progress(stage, step, total, message)


