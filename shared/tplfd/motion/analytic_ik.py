"""Closed-form inverse kinematics of the UR5's flange, the branch nearest a seed.

A UR arm (three parallel middle joints, a spherical-less wrist of three offsets) has the standard
analytic solution with up to eight branches (Hawkins, "Analytic inverse kinematics for the
Universal Robots UR-5/UR-10 arms", 2013): shoulder left/right (theta1), wrist up/down (theta5),
elbow up/down (theta3). In Denavit-Hartenberg terms (d1, a2, a3, d4, d5, d6; alpha = pi/2, 0, 0,
pi/2, -pi/2, 0), for the flange pose T06 in the DH base frame:

- theta1 from the wrist centre p05 = p06 - d6 z6: psi +- acos(d4 / |p05_xy|) + pi/2;
- theta5 = +-acos((p06_x s1 - p06_y c1 - d4) / d6);
- theta6 from the base axes seen from the flange, over s5 (free at the wrist singularity s5 = 0:
  the seed's is kept);
- theta2, theta3 as a planar two-link arm reaching the origin of frame 4 in frame 1, and theta4
  as what is left of the planar angle theta2 + theta3 + theta4.

The parameters are read off the Pinocchio model (:func:`ur_geometry`), and accepted only if the
DH chain they give reproduces Pinocchio's flange poses; the UR5's URDF base is the DH base
turned by pi about z. :class:`tplfd.motion.kinematics.UR5Kinematics` uses the nearest branch as
the seed of its damped least squares, which then stops at its first check (the pose is met to
rounding), so Pinocchio's forward kinematics remain the judge of every solution.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

DH_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
REACH_SLACK = 1e-9      # |cos| up to 1 + this is rounding at the edge of reach, taken as 1
GEOMETRY_CHECK = 1e-9   # m and rad: the DH chain must reproduce Pinocchio's flange poses this well
TWO_PI = 2 * math.pi


@dataclasses.dataclass(frozen=True)
class URGeometry:
    """The DH lengths of a UR arm, m: d1, a2, a3, d4, d5, d6 (a2, a3 negative, as UR gives them)."""

    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float

    @property
    def d(self) -> tuple[float, ...]:
        return (self.d1, 0.0, 0.0, self.d4, self.d5, self.d6)

    @property
    def a(self) -> tuple[float, ...]:
        return (0.0, self.a2, self.a3, 0.0, 0.0, 0.0)

    def flange(self, q) -> np.ndarray:
        """The flange pose (4, 4) at joint angles ``q`` (6,), rad, in the URDF base frame."""
        T = np.diag([-1.0, -1.0, 1.0, 1.0])                  # the DH base: Rz(pi) from the URDF's
        for j in range(6):
            T = T @ _dh(float(q[j]), j, self)
        return T

    def branches(self, rotations: np.ndarray, positions: np.ndarray, q6: np.ndarray) -> np.ndarray:
        """All eight branches (N, 8, 6) of the joint solutions putting the flange at
        ``rotations`` (N, 3, 3) and ``positions`` (N, 3) of the URDF base, rad, NaN where a
        branch does not reach; ``q6`` (N,) where the wrist is singular (theta6 free). Branch
        order: theta1 (+, -), then theta5 (+, -), then theta3 (+, -)."""
        R, p = np.asarray(rotations, dtype=float), np.asarray(positions, dtype=float)
        T = np.concatenate([R, p[:, :, None]], axis=2)          # (N, 3, 4)
        T[:, :2] *= -1                                           # into the DH base: Rz(pi)
        (r00, r01, r02, px), (r10, r11, r12, py) = T[:, 0].T, T[:, 1].T
        wx, wy = px - self.d6 * r02, py - self.d6 * r12          # the wrist centre p05
        radius = np.hypot(wx, wy)
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.arccos(np.clip(self.d4 / radius, -1.0, 1.0))
            reach = radius >= abs(self.d4)                        # (N,)
            theta1 = np.arctan2(wy, wx)[:, None] + np.stack([phi, -phi], axis=1) + np.pi / 2
            s1, c1 = np.sin(theta1), np.cos(theta1)               # (N, 2)
            cos5 = (px[:, None] * s1 - py[:, None] * c1 - self.d4) / self.d6
            wrist = np.arccos(np.clip(cos5, -1.0, 1.0))
            theta5 = np.stack([wrist, -wrist], axis=2)            # (N, 2, 2)
            s5, c5 = np.sin(theta5), np.cos(theta5)
            sx, cx = s1[:, :, None], c1[:, :, None]
            free = np.abs(s5) < 1e-12
            theta6 = np.where(free, np.asarray(q6, dtype=float)[:, None, None], np.arctan2(
                (-r01[:, None, None] * sx + r11[:, None, None] * cx) / np.where(free, 1.0, s5),
                (r00[:, None, None] * sx - r10[:, None, None] * cx) / np.where(free, 1.0, s5)))
            s6, c6 = np.sin(theta6), np.cos(theta6)
            # frame 4 in frame 1, T14 = A1^-1 T06 A6^-1 A5^-1 (alpha1 = pi/2, alpha5 = -pi/2,
            # alpha6 = 0): rows 0 and 1 of A1^-1 T06 are c1 T[0] + s1 T[1] and T[2] - d1 e_3;
            # frame 4's x axis is A1^-1 T06 (c5 c6, -c5 s6, -s5, 0), its origin
            # A1^-1 T06 (d5 s6, d5 c6, -d6, 1)
            row0 = c1[:, :, None] * T[:, None, 0] + s1[:, :, None] * T[:, None, 1]     # (N, 2, 4)
            row1 = T[:, 2] - [0.0, 0.0, 0.0, self.d1]                                  # (N, 4)
            axis = np.stack([c5 * c6, -c5 * s6, -s5, np.zeros_like(s5)], axis=-1)    # (N, 2, 2, 4)
            point = np.stack([self.d5 * s6, self.d5 * c6, np.full_like(s6, -self.d6),
                              np.ones_like(s6)], axis=-1)
            axis_x, axis_y = (np.einsum("nak,nabk->nab", row0, axis),
                              np.einsum("nk,nabk->nab", row1, axis))
            x, y = np.einsum("nak,nabk->nab", row0, point), np.einsum("nk,nabk->nab", row1, point)
            cos3 = (x * x + y * y - self.a2**2 - self.a3**2) / (2 * self.a2 * self.a3)
            elbow = np.arccos(np.clip(cos3, -1.0, 1.0))
            theta3 = np.stack([elbow, -elbow], axis=3)                                  # (N, 2, 2, 2)
            theta2 = (np.arctan2(y, x)[..., None]
                      - np.arctan2(self.a3 * np.sin(theta3), self.a2 + self.a3 * np.cos(theta3)))
            theta4 = np.arctan2(axis_y, axis_x)[..., None] - theta2 - theta3
        shape = theta3.shape
        Q = np.stack([np.broadcast_to(theta1[:, :, None, None], shape), theta2, theta3, theta4,
                      np.broadcast_to(theta5[..., None], shape),
                      np.broadcast_to(theta6[..., None], shape)], axis=-1)
        valid = (reach[:, None, None, None] & (np.abs(cos5) <= 1 + REACH_SLACK)[:, :, None, None]
                 & (np.abs(cos3) <= 1 + REACH_SLACK)[..., None])
        return np.where(valid[..., None], Q, np.nan).reshape(len(p), 8, 6)

    def solutions(self, rotation: np.ndarray, position: np.ndarray, q6: float = 0.0) -> np.ndarray:
        """The joint solutions (k, 6), k at most 8, rad, putting the flange at ``rotation``
        (3, 3) and ``position`` (3,) of the URDF base; ``q6`` where the wrist is singular. None
        (k = 0) if the pose is out of reach."""
        Q = self.branches(np.asarray(rotation)[None], np.asarray(position)[None], np.array([q6]))[0]
        return Q[~np.isnan(Q[:, 0])]

    def nearest(self, rotation: np.ndarray, position: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        """The solution (6,) nearest ``seed`` (6,), or None out of reach: :func:`nearest_branches`."""
        seed = np.asarray(seed, dtype=float)[None]
        q = nearest_branches(self.branches(np.asarray(rotation)[None], np.asarray(position)[None],
                                           seed[:, 5]), seed)[0]
        return None if np.isnan(q[0]) else q


def turned_to(branches: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """``branches`` (N, 8, 6) with each joint taken by whole turns to within pi of ``seeds``
    (N, 6) (the elbow, within +-pi, never needs one)."""
    return branches + TWO_PI * np.round((seeds[:, None] - branches) / TWO_PI)


def distances(branches: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The joint-space distances (N, 8) of ``branches`` (N, 8, 6) from ``seeds`` (N, 6), whole
    turns taken off (:func:`turned_to`); inf for the branches that do not reach (NaN)."""
    distance = np.sum((turned_to(branches, seeds) - seeds[:, None]) ** 2, axis=2)
    return np.where(np.isnan(distance), np.inf, distance)


def nearest_branches(branches: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """For each point, the branch of ``branches`` (N, 8, 6) nearest its seed of ``seeds`` (N, 6)
    (Euclidean in joint space, :func:`turned_to`) -> (N, 6); NaN where no branch reaches."""
    distance = distances(branches, seeds)
    best = np.argmin(distance, axis=1)
    rows = np.arange(len(seeds))
    chosen = turned_to(branches, seeds)[rows, best]
    chosen[np.isinf(distance[rows, best])] = np.nan
    return chosen


def _dh(theta: float, j: int, geometry: URGeometry) -> np.ndarray:
    """The DH transform (4, 4) of joint ``j`` at angle ``theta``."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(DH_ALPHA[j]), math.sin(DH_ALPHA[j])
    a, d = geometry.a[j], geometry.d[j]
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def ur_geometry(model: pin.Model, flange_id: int) -> URGeometry | None:
    """The DH lengths of the UR arm in ``model`` up to frame ``flange_id`` (the URDF's ``tool0``),
    or None if the model is not such an arm (the DH chain of its lengths misses Pinocchio's
    flange poses at a few configurations by more than GEOMETRY_CHECK)."""
    if model.nq != 6 or model.njoints != 7:
        return None
    offset = [model.jointPlacements[j].translation for j in range(1, 7)]
    geometry = URGeometry(d1=float(offset[0][2]), a2=-float(offset[2][2]), a3=-float(offset[3][2]),
                          d4=float(offset[1][1] + offset[2][1] + offset[4][1]), d5=float(offset[5][2]),
                          d6=float(model.frames[flange_id].placement.translation[1]))
    data = model.createData()
    for q in np.random.default_rng(0).uniform(-math.pi, math.pi, size=(8, 6)):
        pin.framesForwardKinematics(model, data, q)
        if not np.allclose(data.oMf[flange_id].homogeneous, geometry.flange(q), atol=GEOMETRY_CHECK):
            return None
    return geometry
