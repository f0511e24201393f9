"""Synthetic pick-and-place demonstrations built like the paper's cases, for tests and benchmarks.

Two rigid objects move between demonstrations: the path's first part is fixed in the object's
frame (approach and grasp), its last part in the box's frame (carry and release), blended smoothly
in between. Each object carries several features (redundant frames: fixed offsets in the object,
some sharing its orientation); irrelevant features lie anywhere on the table, independently in
every demonstration. Path columns: (t, x, y, z, g).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.learn.frames import frames_from_poses

DURATION = 10.0                      # seconds of every demonstration
ANGLE = 1.0                          # objects turn by up to +-ANGLE radians between demonstrations
_OBJECT_AREA = ((0.30, 0.60), (-0.35, -0.05))
_BOX_AREA = ((0.30, 0.60), (0.10, 0.40))
_TABLE = ((0.10, 0.80), (-0.50, 0.50))


def _in_object(s: np.ndarray) -> np.ndarray:
    """Approach and grasp in the object's frame, shape (T, 3)."""
    reach = np.clip(s / 0.4, 0.0, 1.0)
    return np.stack([-0.15 * (1 - reach), 0.08 * (1 - reach) ** 2, 0.02 + 0.2 * (1 - reach)], -1)


def _in_box(s: np.ndarray) -> np.ndarray:
    """Carry and release in the box's frame, shape (T, 3)."""
    arrive = np.clip((s - 0.6) / 0.3, 0.0, 1.0)
    return np.stack([0.12 * (1 - arrive), -0.06 * (1 - arrive), 0.10 + 0.12 * (1 - arrive) ** 2], -1)


def demonstrate(object_pose: np.ndarray, box_pose: np.ndarray, n_points: int = 200) -> np.ndarray:
    """The path for an object and a box at the given poses.

    object_pose, box_pose : array, shape (3,), (x, y, angle) on the table
    Returns path : array, shape (n_points, 5), columns (t, x, y, z, g).
    """
    s = np.linspace(0.0, 1.0, n_points)
    world = []
    for pose, local in ((object_pose, _in_object(s)), (box_pose, _in_box(s))):
        c, si = np.cos(pose[2]), np.sin(pose[2])
        xy = local[:, :2] @ np.array([[c, si], [-si, c]]) + pose[:2]
        world.append(np.column_stack([xy, local[:, 2]]))
    w = 0.5 * (1 - np.cos(np.pi * np.clip((s - 0.4) / 0.2, 0.0, 1.0)))[:, None]   # 0 -> 1 smoothly
    xyz = (1 - w) * world[0] + w * world[1]
    g = ((s >= 0.4) & (s < 0.9)).astype(float)
    return np.column_stack([DURATION * s, xyz, g])


@dataclasses.dataclass(frozen=True)
class SyntheticTask:
    """Demonstrations and their frames.

    data : (M, T, 5);  pos : (M, P, 2);  ang : (M, P);  conf : (P,)
    objects : (P,) int, the true object of each frame (0 object, 1 box, 2.. one per irrelevant frame)
    relevant : (2,), one frame of the object and one of the box (the most confident of each)
    """

    data: np.ndarray
    pos: np.ndarray
    ang: np.ndarray
    conf: np.ndarray
    objects: np.ndarray
    relevant: np.ndarray

    def frames(self, frames=None) -> tuple[np.ndarray, np.ndarray]:
        """A (M, Q, 5, 5), b (M, Q, 5) of the frames named (all if None)."""
        sel = slice(None) if frames is None else np.asarray(frames)
        return frames_from_poses(self.pos[:, sel], self.ang[:, sel])


def _uniform(rng: np.random.Generator, area, size) -> np.ndarray:
    (x0, x1), (y0, y1) = area
    return np.stack([rng.uniform(x0, x1, size), rng.uniform(y0, y1, size)], -1)


def random_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n object poses and n box poses, each array shape (n, 3): x, y, angle."""
    obj = np.column_stack([_uniform(rng, _OBJECT_AREA, n), rng.uniform(-ANGLE, ANGLE, n)])
    box = np.column_stack([_uniform(rng, _BOX_AREA, n), rng.uniform(-ANGLE, ANGLE, n)])
    return obj, box


def feature_poses(object_pose: np.ndarray, box_pose: np.ndarray, n_features: int,
                  seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The rigid features of an object and a box at the given poses.

    object_pose, box_pose : (M, 3). Returns pos (M, 2 * n_features, 2), ang (M, 2 * n_features);
    feature 0 of each object sits at its origin with its orientation, half of the others share it.
    The layout depends on ``seed`` only, so features are the same across demonstrations.
    """
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-0.04, 0.04, (2, n_features, 2))
    offsets[:, 0] = 0.0
    turns = np.where(np.arange(n_features) % 2 == 0, 0.0, rng.uniform(-np.pi, np.pi, (2, n_features)))
    pos, ang = [], []
    for pose, off, turn in zip((object_pose, box_pose), offsets, turns):
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)            # (M, 2, 2)
        pos.append(pose[:, None, :2] + np.einsum("mij,fj->mfi", R, off))
        ang.append(np.angle(np.exp(1j * (pose[:, 2:3] + turn))))
    return np.concatenate(pos, 1), np.concatenate(ang, 1)


def make_task(n_demos: int = 5, n_features: int = 3, n_irrelevant: int = 4, n_points: int = 200,
              noise: float = 0.0, seed: int = 0) -> SyntheticTask:
    """Demonstrations of the pick-and-place with 2 * n_features object frames + n_irrelevant others.

    noise : standard deviation of the detected positions (metres) and angles (radians x 10).
    """
    rng = np.random.default_rng(seed)
    obj, box = random_poses(rng, n_demos)
    data = np.stack([demonstrate(o, b, n_points) for o, b in zip(obj, box)])
    pos, ang = feature_poses(obj, box, n_features, seed)
    pos = np.concatenate([pos, _uniform(rng, _TABLE, (n_demos, n_irrelevant))], 1)
    ang = np.concatenate([ang, rng.uniform(-np.pi, np.pi, (n_demos, n_irrelevant))], 1)
    pos = pos + rng.normal(0.0, noise, pos.shape)
    ang = np.angle(np.exp(1j * (ang + rng.normal(0.0, 10 * noise, ang.shape))))
    objects = np.r_[np.zeros(n_features, int), np.ones(n_features, int), 2 + np.arange(n_irrelevant)]
    conf = rng.uniform(0.5, 1.0, objects.size)
    relevant = np.array([int(np.argmax(np.where(objects == k, conf, -1))) for k in (0, 1)])
    return SyntheticTask(data, pos, ang, conf, objects, relevant)
