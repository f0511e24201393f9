"""The reproduce flow (Figure 4, right): a new image -> the relevant frames located -> the path.

    path, located = reproduce(model, new_image, start=(0.4, 0.0, 0.3))

The vision service runs :func:`tplfd.observation.image_observation` and :func:`localise`, the
planner :func:`reproduce_from_poses`; :func:`reproduce` does both in one process. A path is an array
(T, 5) with columns t, x, y, z, g in the robot base frame (metres, seconds, gripper 0 open /
1 closed).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tplfd.errors import FrameNotFoundError, InputError
from tplfd.learn import TPGMM, frames_from_poses
from tplfd.learn.cutin import cut_in
from tplfd.learn.smoothing import relative_accel_scale, smoothest_path
from tplfd.learn.transfer import transfer_frame, transfer_points
from tplfd.learn.yaw import free_rows, hold_free, yaw_spread
from tplfd.model import LocatedFrames, TaskModel
from tplfd.observation import KnownPose, Observation, observation_of
from tplfd.vision import Camera, VisionConfig, locate
from tplfd.vision.focus import located_features
from tplfd.vision.hands import best_hand
from tplfd.vision.outline import Scene, locate_outline, see


def localise(model: TaskModel, observation: Observation, camera: Camera | None = None) -> LocatedFrames:
    """Find the model's relevant frames in a new image (section 3.7).

    Parameters
    ----------
    model : TaskModel
        Its frames: object models (keypoints), outlines, or the hand.
    observation : Observation
        The new image's features and hands (and the image itself, for outline frames).
    camera : Camera or None
        The new image's camera model; None: the model's.

    Returns
    -------
    LocatedFrames
        Per frame of the model, in its order: name, table position (m, shape (Q, 2)), angle (rad,
        shape (Q,)) and support (inliers, or the hand's confidence in %).

    Raises
    ------
    FrameNotFoundError
        Naming the frame that is not found (or an outline frame without the image).
    """
    camera = camera or model.camera
    names, pos, ang, support = [], [], [], []
    vision = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    scenes: dict[bytes, Scene] = {}                   # the image seen for outlines, once per table look
    for spec in model.frames:
        if spec.kind == "outline":
            if observation.image is None:
                raise FrameNotFoundError(f"{spec.name} is found by its outline, which needs the image of "
                                         f"{observation.features.source}, not only its features")
            table = spec.object_model.table
            key = table.tobytes()
            if key not in scenes:
                scenes[key] = see(observation.image, table, camera)
            p, a, n = locate_outline(spec.object_model, scenes[key], camera)
        elif spec.kind == "hand":
            hand = best_hand(observation.hands)
            if hand is None:
                raise FrameNotFoundError(f"the hand frame is not found in {observation.features.source}: "
                                         "no hand detected")
            centre = np.array([[(hand.box[0] + hand.box[2]) / 2, (hand.box[1] + hand.box[3]) / 2]])
            p, a = camera.pixel_to_table(centre, camera.table_z + spec.height)[0], 0.0
            n = int(round(100 * hand.confidence))
        else:                            # found already by the focused pass, or located here
            p, a, n = (observation.known_pose(spec.object_model, camera, vision)
                       or locate(spec.object_model, observation.features, camera, vision))
        names.append(spec.name)
        pos.append(p)
        ang.append(a)
        support.append(n)
    return LocatedFrames(names, np.array(pos).reshape(-1, 2), np.array(ang), np.array(support))


def reproduce_from_poses(model: TaskModel, located: LocatedFrames, start: Sequence[float] | None = None
                         ) -> np.ndarray:
    """TP-GMR path (eqs. 17-24) for the located frames, then the cut-in from ``start``.

    The cut-in (section 3.8) uses the model's ``[cut_in]`` settings and never goes past the
    approach to the parts (the model's ``work_height``: :func:`cut_in_limit`).

    Parameters
    ----------
    model : TaskModel
        The taught model.
    located : LocatedFrames
        Its frames located in the new scene, in the model's order.
    start : array_like, shape (3,) or (4,), or None
        The robot's current tool point (m), with its yaw (rad) if 4; None: no cut-in.

    Returns
    -------
    ndarray, shape (T', 5) or (T', 6)
        Columns t (s), x, y, z (m, base frame), g (binarised at 0.5), and the tool's yaw (rad)
        last for a model that learnt it (tplfd.learn.yaw; held, from ``start``'s yaw if given,
        on the rows where no frame determines it: :func:`free_yaw_rows`).

    Raises
    ------
    InputError
        If the located frames are not the model's or ``start`` is malformed.
    """
    if located.names != [f.name for f in model.frames]:
        raise InputError(f"located frames {located.names} do not match the model's {[f.name for f in model.frames]}")
    A, b = frames_from_poses(located.pos, located.ang)
    frames = model.yaw.frames if model.yaw else (lambda *ab: ab)
    A, b = frames(A, b)
    used = np.arange(len(model.frames))
    path = tpgmr_path(model.tpgmm, A, b, model.duration, model.n_points, model.smoothing_accel, frames=used)
    points = transfer_points(path) if model.transfer_frame else None
    if points is not None:                # the grasp and release of the visual frames' path
        A_t, b_t = frames(*transfer_frame(*points))
        used = np.arange(len(model.frames) + 1)
        path = tpgmr_path(model.tpgmm, np.concatenate([A, A_t[None]]), np.concatenate([b, b_t[None]]),
                          model.duration, model.n_points, model.smoothing_accel, frames=used)
    free = free_yaw_rows(model.tpgmm, model.yaw.order, path[:, 0], used) if model.yaw else None
    if model.yaw:
        path = model.yaw.path(path, free)
    if start is None:
        return path
    start = np.asarray(start, dtype=float)
    if start.shape not in ((3,), (4,)) or not np.all(np.isfinite(start)):
        raise InputError(f"start must be a finite point (x, y, z) or (x, y, z, yaw), got {start.tolist()}")
    latest = cut_in_limit(path, located.pos, model.camera.table_z, model.work_height)
    joined = cut_in(path, start[:3], latest=latest, config=model.cut_in)
    if model.yaw and start.size == 4:
        # The tool turns from the robot's yaw over the whole free motion before the approach to the
        # parts (the rows the cut-in may take, and on to the first row a frame determines the yaw),
        # not over the cut-in's few new rows alone: a wrist turn squeezed into a centimetre of path
        # is curvature of q(s) that the jerk limit pays for in speed (docs/motion.md).
        row = np.arange(len(joined)) - (len(joined) - len(path))          # the path's row of each
        joined_free = (row < latest) | free[np.clip(row, 0, len(path) - 1)]
        joined[:, 5] = hold_free(joined[:, 5], joined_free, model.yaw.period, start=start[3])
    return joined


def free_yaw_rows(tpgmm: TPGMM, order: int, t: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
    """The rows (T,) bool of a TP-GMR path at times t (T,) where none of the ``frames`` used (None:
    all) determines the tool's yaw (tplfd.learn.yaw.free_rows: the demonstrated yaws relative to
    every frame disagree there), from each frame's GMR on t of the yaw columns (eqs. 19-24)."""
    mu, sigma, acting = tpgmm.yaw_moments(t, frames)
    return free_rows(yaw_spread(mu, sigma, order), acting)


def tpgmr_path(tpgmm: TPGMM, A: np.ndarray, b: np.ndarray, duration: float, n_points: int,
               smoothing_accel: float = 0.0, frames: np.ndarray | None = None) -> np.ndarray:
    """The TP-GMR path (eqs. 17-24) of the model's frames, smoothed within its Gaussians.

    Parameters
    ----------
    tpgmm : TPGMM
        The fitted model.
    A : ndarray, shape (Q, 1+D, 1+D)
        The linear parts of the Q frames used.
    b : ndarray, shape (Q, 1+D)
        Their offsets.
    duration : float
        s, the path's duration.
    n_points : int
        Samples over ``duration``.
    smoothing_accel : float
        m/s^2 at the simulator's pace, scaled by the path's own (tplfd.learn.smoothing); 0: not
        smoothed.
    frames : ndarray of int, shape (Q,), or None
        The frames used; None: all of the model's.

    Returns
    -------
    ndarray, shape (n_points, 1+D)
        Columns t (s), x, y, z (m), g (binarised at 0.5), then the yaw's (cos, sin) for a model
        with yaw.
    """
    t = np.linspace(0.0, duration, n_points)
    mu, sigma = tpgmm.reproduce(A, b, t, frames=frames)
    if smoothing_accel > 0:     # the budget relative to the path's own pace (tplfd.learn.smoothing)
        mu = smoothest_path(mu, sigma, t, relative_accel_scale(t, mu[:, :3], smoothing_accel))
    path = np.column_stack([t, mu])
    path[:, 4] = (path[:, 4] > 0.5).astype(float)
    return path


def cut_in_limit(path: np.ndarray, frame_pos: np.ndarray, table_z: float, approach_distance: float) -> int:
    """Last index the cut-in may take (section 3.8's rule would otherwise skip the grasp).

    Parameters
    ----------
    path : ndarray, shape (T, 5) or (T, 6)
        Columns t, x, y, z, g[, yaw].
    frame_pos : ndarray, shape (Q, 2)
        The relevant frames' origins on the table, m.
    table_z : float
        m, the table's height in the base frame.
    approach_distance : float
        m.

    Returns
    -------
    int
        The earliest of: the first gripper event, the first point within ``approach_distance``
        of the table or of a frame's origin, the last point.
    """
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
    """New image -> path: features, localisation of the relevant frames, TP-GMR, cut-in.

    Parameters
    ----------
    model : TaskModel
        The taught model.
    image : ndarray, shape (H, W, 3), uint8
        The new scene.
    start : array_like, shape (3,) or (4,), or None
        As in :func:`reproduce_from_poses`.
    camera : Camera or None
        The image's camera model; None: the model's.
    source : str
        The image's name in error messages.

    Returns
    -------
    path : ndarray, shape (T', 5) or (T', 6)
        As in :func:`reproduce_from_poses`.
    located : LocatedFrames
        As in :func:`localise`.
    """
    located = localise(model, scene_observation(model, image, camera, source), camera)
    return reproduce_from_poses(model, located, start), located


def scene_observation(model: TaskModel, image: np.ndarray, camera: Camera | None = None,
                      source: str = "new image") -> Observation:
    """What ``model`` needs to see in a new image (H, W, 3): the features where its (keypoint) objects are
    (a coarse pass, then a fine one: :mod:`tplfd.vision.focus`), with the poses that pass found
    them at (``Observation.poses``: :func:`localise` takes them), and the hands if it has a hand
    frame."""
    vision = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    camera = camera or model.camera
    objects = [f.object_model for f in model.frames if f.kind == "object"]
    features, poses = located_features(image, objects, camera, vision, source)
    with_hands = any(f.kind == "hand" for f in model.frames)
    observation = observation_of(image, features, vision, with_hands)
    observation.poses = [KnownPose(m, camera, vision, pose) for m, pose in zip(objects, poses or [])]
    return observation
