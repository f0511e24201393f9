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

    def solutions(self, rotation: np.ndarray, position: np.ndarray, q6: float = 0.0) -> list[list[float]]:
        """Every joint solution (at most 8, each 6 angles in rad) putting the flange at
        ``rotation`` (3, 3) and ``position`` (3,) of the URDF base; ``q6`` where the wrist is
        singular (theta6 free). Empty if the pose is out of reach. (Python floats: a numpy
        expression per 4-vector costs several times the arithmetic.)"""
        rows = np.column_stack([rotation, position]).tolist() + [[0.0, 0.0, 0.0, 1.0]]
        rows[0] = [-v for v in rows[0]]                       # into the DH base: Rz(pi)
        rows[1] = [-v for v in rows[1]]
        (r00, r01, r02, px), (r10, r11, r12, py) = rows[0], rows[1]
        wx, wy = px - self.d6 * r02, py - self.d6 * r12      # the wrist centre p05
        radius = math.hypot(wx, wy)
        if radius < abs(self.d4) or radius == 0.0:
            return []
        psi, phi = math.atan2(wy, wx), math.acos(self.d4 / radius)
        found = []
        for theta1 in (psi + phi + math.pi / 2, psi - phi + math.pi / 2):
            s1, c1 = math.sin(theta1), math.cos(theta1)
            c5 = (px * s1 - py * c1 - self.d4) / self.d6
            if abs(c5) > 1 + REACH_SLACK:
                continue
            wrist = math.acos(max(-1.0, min(1.0, c5)))
            # rows 0 and 1 of A1^-1 T06: c1 T[0] + s1 T[1] and T[2] - d1 e_3 (alpha1 = pi/2)
            row0 = [c1 * u + s1 * v for u, v in zip(rows[0], rows[1])]
            row1 = [*rows[2][:3], rows[2][3] - self.d1]
            for theta5 in (wrist, -wrist):
                s5, c5 = math.sin(theta5), math.cos(theta5)
                theta6 = (q6 if abs(s5) < 1e-12 else
                          math.atan2((-r01 * s1 + r11 * c1) / s5, (r00 * s1 - r10 * c1) / s5))
                s6, c6 = math.sin(theta6), math.cos(theta6)
                # frame 4 in frame 1, T14 = A1^-1 T06 A6^-1 A5^-1 (alpha5 = -pi/2, alpha6 = 0):
                # its x axis is A1^-1 T06 (c5 c6, -c5 s6, -s5, 0), its origin
                # A1^-1 T06 (d5 s6, d5 c6, -d6, 1)
                axis, point = (c5 * c6, -c5 * s6, -s5, 0.0), (self.d5 * s6, self.d5 * c6, -self.d6, 1.0)
                x_axis = (_dot(row0, axis), _dot(row1, axis))
                origin = (_dot(row0, point), _dot(row1, point))
                x, y = origin[0], origin[1]
                c3 = (x * x + y * y - self.a2**2 - self.a3**2) / (2 * self.a2 * self.a3)
                if abs(c3) > 1 + REACH_SLACK:
                    continue
                elbow = math.acos(max(-1.0, min(1.0, c3)))
                for theta3 in (elbow, -elbow):
                    theta2 = math.atan2(y, x) - math.atan2(self.a3 * math.sin(theta3),
                                                           self.a2 + self.a3 * math.cos(theta3))
                    theta4 = math.atan2(x_axis[1], x_axis[0]) - theta2 - theta3
                    found.append([theta1, theta2, theta3, theta4, theta5, theta6])
        return found

    def nearest(self, rotation: np.ndarray, position: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        """The solution (6,) nearest ``seed`` (6,), each joint taken by whole turns to within pi
        of the seed's (the elbow, within +-pi, never needs one), or None out of reach."""
        candidates = self.solutions(rotation, position, float(seed[5]))
        if not candidates:
            return None
        Q = np.asarray(candidates)
        Q += TWO_PI * np.round((seed - Q) / TWO_PI)
        return Q[int(np.argmin(np.sum((Q - seed) ** 2, axis=1)))]


def _dh(theta: float, j: int, geometry: URGeometry) -> np.ndarray:
    """The DH transform (4, 4) of joint ``j`` at angle ``theta``."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(DH_ALPHA[j]), math.sin(DH_ALPHA[j])
    a, d = geometry.a[j], geometry.d[j]
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def _dot(a, b) -> float:
    """The dot product of two 4-vectors of Python floats."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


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
