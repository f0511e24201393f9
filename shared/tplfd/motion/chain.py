"""Forward kinematics of many configurations at once, from the Pinocchio model's own placements.

Pinocchio computes one configuration per call; along a trajectory (500 Hz samples, the planner's
deviation checks) the Python loop around it costs more than the kinematics. For a serial chain of
revolute joints about the x, y or z axis of their frames (the UR5), the tool pose is the product

    oMtool = M_1 R(q_1) M_2 R(q_2) ... M_6 R(q_6) M_tool

of the model's joint placements M_j, the joint rotations R(q_j) and the tool frame's placement,
which numpy evaluates for all N configurations in one pass per joint. A model with another kind
of joint or a branch is not handled here (:func:`batch_chain` returns None and the caller loops).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


@dataclasses.dataclass(frozen=True)
class Chain:
    """A serial chain of revolute joints ending in a frame.

    rotations : array, shape (J, 3, 3), and offsets : array, shape (J, 3), the joint placements in
        their parents; axes : tuple of J ints (0 x, 1 y, 2 z), each joint's axis in its frame;
    tool_rotation : (3, 3) and tool_offset : (3,), the frame's placement in the last joint.
    """

    rotations: np.ndarray
    offsets: np.ndarray
    axes: tuple[int, ...]
    tool_rotation: np.ndarray
    tool_offset: np.ndarray

    def tool_points(self, Q: np.ndarray) -> np.ndarray:
        """The frame's origin at every configuration of ``Q`` (N, J) -> (N, 3), base frame."""
        return self._walk(Q)[0]

    def jacobians(self, Q: np.ndarray) -> np.ndarray:
        """The frame origin's Jacobian at every configuration of ``Q`` (N, J) -> (N, 6, J): rows
        linear then angular velocity in base axes (Pinocchio's LOCAL_WORLD_ALIGNED); column j is
        (z_j x (p - o_j), z_j) for joint j's axis z_j and origin o_j and the frame's origin p."""
        return self.poses_and_jacobians(Q)[2]

    def poses_and_jacobians(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frame's origin (N, 3), rotation (N, 3, 3) and Jacobian (N, 6, J) (as
        :meth:`jacobians`) at every configuration of ``Q`` (N, J), from one walk of the chain."""
        tool, origins, axes, R = self._walk(Q)
        linear = np.cross(axes, tool[:, None, :] - origins)                   # (N, J, 3)
        return (tool, R @ self.tool_rotation,
                np.concatenate([linear, axes], axis=2).transpose(0, 2, 1))

    def _walk(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The frame's origin (N, 3), every joint's origin and axis (N, J, 3) and the last joint's
        rotation (N, 3, 3) at ``Q`` (N, J)."""
        n = len(Q)
        R = np.broadcast_to(np.eye(3), (n, 3, 3))
        p = np.zeros((n, 3))
        origins, axes = [], []
        for j, axis in enumerate(self.axes):
            p = p + _apply(R, self.offsets[j])
            R = (R.reshape(3 * n, 3) @ self.rotations[j]).reshape(n, 3, 3)
            origins.append(p)
            axes.append(R[:, :, axis])              # a turn about the axis leaves it in place
            R = _turned(R, Q[:, j], axis)
        return (p + _apply(R, self.tool_offset), np.stack(origins, axis=1),
                np.stack(axes, axis=1), R)


def _apply(R: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """R (N, 3, 3) times one ``vector`` (3,) -> (N, 3)."""
    return (R.reshape(-1, 3) @ vector).reshape(-1, 3)


def _turned(R: np.ndarray, angles: np.ndarray, axis: int) -> np.ndarray:
    """R (N, 3, 3) @ the rotations by ``angles`` (N,) about the coordinate axis ``axis``: the
    rotation mixes two columns of R (y and z for x, z and x for y, x and y for z)."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    i, k = [(1, 2), (2, 0), (0, 1)][axis]
    out = R.copy()
    out[:, :, i] = c * R[:, :, i] + s * R[:, :, k]
    out[:, :, k] = c * R[:, :, k] - s * R[:, :, i]
    return out


def batch_chain(model: pin.Model, frame_id: int) -> Chain | None:
    """The chain from the base to frame ``frame_id`` of ``model``, or None if it is not a serial
    chain of x/y/z revolute joints in configuration order (then compute pose by pose)."""
    frame = model.frames[frame_id]
    joints = list(range(1, frame.parentJoint + 1))
    if (model.nq != len(joints)
            or any(model.parents[j] != j - 1 or model.joints[j].shortname() not in AXES
                   or model.joints[j].idx_q != j - 1 for j in joints)):
        return None
    placements = [model.jointPlacements[j] for j in joints]
    return Chain(np.array([m.rotation for m in placements]), np.array([m.translation for m in placements]),
                 tuple(AXES[model.joints[j].shortname()] for j in joints),
                 frame.placement.rotation.copy(), frame.placement.translation.copy())
