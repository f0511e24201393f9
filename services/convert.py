"""Between the library's types and the bus messages (the only place the two meet)."""

from __future__ import annotations

import math

import numpy as np

from tplfd.bus import messages
from tplfd.bus.messages import NDArray
from tplfd.errors import InputError
from tplfd.motion import Trajectory
from tplfd.model import LocatedFrames, TaskModel
from tplfd.observation import Observation
from tplfd.vision import Features
from tplfd.vision.hands import HandDetection


def features_message(image_id: str, observation: Observation) -> messages.ImageFeatures:
    """Observation of one image -> ImageFeatures."""
    f = observation.features
    return messages.ImageFeatures(
        image_id=image_id, detector=f.detector, uv=NDArray.from_numpy(f.uv),
        angle=NDArray.from_numpy(f.angle), response=NDArray.from_numpy(f.response),
        size=NDArray.from_numpy(f.size), descriptors=NDArray.from_numpy(f.descriptors),
        hands=[[*map(float, h.box), float(h.confidence)] for h in observation.hands])


def observation_of(message: messages.ImageFeatures, image: np.ndarray | None = None) -> Observation:
    """ImageFeatures -> Observation (features and hands) of image ``message.image_id``, with the
    image itself (H, W, 3) uint8 when at hand (the outline frames need it)."""
    features = Features(uv=message.uv.to_numpy(), angle=message.angle.to_numpy(),
                        response=message.response.to_numpy(), size=message.size.to_numpy(),
                        descriptors=message.descriptors.to_numpy(), detector=message.detector,
                        source=f"image {message.image_id}")
    hands = [HandDetection(box=np.asarray(h[:4], float), confidence=float(h[4])) for h in message.hands]
    return Observation(features, hands, image)


def frame_poses(model: TaskModel, located: LocatedFrames) -> list[messages.FramePose]:
    """Located frames -> FramePose messages, in the model's frame order."""
    return [messages.FramePose(frame=q, position=[float(v) for v in located.pos[q]],
                               angle=float(located.ang[q]), confidence=float(located.support[q]),
                               oriented=spec.kind != "hand")
            for q, spec in enumerate(model.frames)]


def located_of(model: TaskModel, poses: list[messages.FramePose]) -> LocatedFrames:
    """FramePose messages -> LocatedFrames of ``model`` (sorted by frame index)."""
    poses = sorted(poses, key=lambda p: p.frame)
    return LocatedFrames([model.frames[p.frame].name for p in poses],
                         np.array([p.position for p in poses], float).reshape(-1, 2),
                         np.array([p.angle for p in poses], float),
                         np.array([p.confidence for p in poses]).astype(int))


def path_message(task: str, path: np.ndarray) -> messages.Path:
    """A path (T, 5), or (T, 6) with the tool's yaw last -> Path (the yaw in its own field)."""
    return messages.Path.of_path(task, path)


def trajectory_message(trajectory: Trajectory, plan_id: str = "") -> messages.Trajectory:
    """tplfd.motion Trajectory -> Trajectory message (limits, duration bound and deviation kept) of
    the plan ``plan_id``."""
    return messages.Trajectory(
        t=trajectory.t, q=trajectory.q, qd=trajectory.qd, g=trajectory.g, duration=float(trajectory.duration),
        limits={**trajectory.limits.to_json(), "lower_bound": float(trajectory.lower_bound),
                "max_deviation": float(trajectory.max_deviation)}, plan_id=plan_id)


def trajectory_from_message(message: messages.Trajectory, robot) -> Trajectory:
    """The simulator's Trajectory of a wire trajectory (N samples) for ``robot`` (a SimulatedUR5).

    qdd and jerk (N, 6) are finite differences of qd; the tool points (N, 3) are the robot's
    forward kinematics; the limits are the robot's own (it checks the trajectory against them);
    ``lower_bound`` is 0 and ``max_deviation`` NaN: neither is known here.
    """
    t, q, qd = (np.asarray(v, dtype=float) for v in (message.t, message.q, message.qd))
    if len(t) < 2:
        raise InputError(f"Trajectory needs at least 2 samples, got {len(t)}")
    qdd = np.gradient(qd, t, axis=0)
    jerk = np.gradient(qdd, t, axis=0)
    return Trajectory(t, q, qd, qdd, jerk, robot.kinematics.fk_path(q), np.asarray(message.g, dtype=float),
                      robot.config.motion.limits, float(message.duration), 0.0, math.nan)
