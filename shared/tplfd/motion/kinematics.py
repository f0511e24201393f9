"""Forward and inverse kinematics of the UR5 tool point (Pinocchio, the real UR5 model).

The IK is a damped least-squares (Levenberg-Marquardt) iteration on the SE(3) error
``log6(oMf^-1 oMdes)``, as in Pinocchio's CLIK example, started from the closed-form solution of
the UR arm's branch nearest the seed (``tplfd.motion.analytic_ik``, where the model is such an
arm): it then stops at its first check, the pose met to rounding by Pinocchio's forward
kinematics, and costs a fifth of the iterations from the seed itself (the start out of reach in
closed form, or another model: from the seed). Along a path each point is seeded with the
solution of the previous one, so the solution stays on one branch (no elbow or wrist flips); a
joint jump larger than ``max_joint_step`` between two points is retried over halves of the step,
and one that does not shrink with the step is reported as an error, not followed. ``ik_path`` can
solve chosen rows only (the planner's knots), each continued from the one before over the straight
line between them; ``check_configurations`` then checks the configurations the planner
interpolates at the other rows (joint limits and singular values, the Jacobians of all at once).

The tool's yaw (issue 11) turns the tool about the base's vertical from ``tool_rpy``: the target
rotation is Rz(yaw) @ Rpy(tool_rpy), so yaw 0 is the fixed orientation of a position-only path.
Seeded from the previous point, the wrist turns the shortest way from there, and a yaw that takes
the last joint past its limit is an UnreachableError naming the row.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tplfd.errors import InputError, UnreachableError
from tplfd.motion.analytic_ik import distances, nearest_branches, ur_geometry
from tplfd.motion.chain import batch_chain
from tplfd.motion.config import LimitsConfig, MotionConfig
from tplfd.motion.ur5_model import FLANGE_FRAME, build_ur5_model

# Elbow up, wrist down, above the middle of the work table: the tool point with the default
# 0.15 m offset is at about (0.49, 0.11, 0.28) m pointing down.
HOME_Q = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])

IK_POSITION_TOLERANCE = 1e-9   # m
IK_ROTATION_TOLERANCE = 1e-9   # rad
IK_MAX_ITERATIONS = 200
IK_DAMPING = 1e-8
IK_MAX_STEP = 0.3              # rad per iteration, keeps far seeds from overshooting
STRETCHED_ELBOW = 0.05        # |sin(elbow)| below this: the arm is stretched out (elbow singular)
CONTINUATION_DEPTH = 8         # a path step is halved at most this often to stay on the branch


def as_points(points, name: str = "points") -> np.ndarray:
    """``points`` as a finite float array of shape (T, 3), or an InputError naming ``name``."""
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) == 0:
        raise InputError(f"{name} must have shape (T, 3) with T >= 1, got {array.shape}")
    bad = ~np.all(np.isfinite(array), axis=1)
    if np.any(bad):
        raise InputError(f"{name} row {int(np.flatnonzero(bad)[0])} is not finite: "
                         f"{array[bad][0].tolist()}")
    return array


def as_configuration(q, name: str = "q") -> np.ndarray:
    """``q`` as a finite float array of shape (6,), or an InputError naming ``name``."""
    array = np.asarray(q, dtype=float)
    if array.shape != (6,) or not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be 6 finite joint angles in rad, got {q!r}")
    return array


class UR5Kinematics:
    """The UR5's tool point: ``fk``, ``jacobian``, ``ik`` and ``ik_path``.

    Holds the model (what never changes) and one data (the workspace of a computation), so one
    instance is not to be shared between threads.

    Parameters
    ----------
    tool_offset : array_like, shape (3,)
        The tool point in the flange frame ``tool0``, m.
    tool_rpy : array_like, shape (3,)
        The target tool orientation in the base frame, roll-pitch-yaw in rad (default: pointing
        down).
    limits : LimitsConfig or None
        The joint position limits the IK respects; None: ``LimitsConfig()``.
    max_joint_step : float
        rad; ``ik_path`` halves a step between path points whose joints move more than this.
    min_singular_value : float
        The IK refuses a configuration whose Jacobian's smallest singular value is below this.
    """

    def __init__(self, tool_offset=(0.0, 0.0, 0.15), tool_rpy=MotionConfig.tool_rpy,
                 limits: LimitsConfig | None = None, max_joint_step: float = 0.35,
                 min_singular_value: float = 0.01) -> None:
        self.model, self.tool_id = build_ur5_model(tool_offset)
        self.data = self.model.createData()
        self.chain = batch_chain(self.model, self.tool_id)     # fk_path of many at once (or None)
        flange_id = self.model.getFrameId(FLANGE_FRAME)
        self.geometry = ur_geometry(self.model, flange_id)      # the closed-form IK (or None)
        # oMflange = oMtool * toolMflange: both frames hang off the last joint
        self.flange_in_tool = (self.model.frames[self.tool_id].placement.inverse()
                               * self.model.frames[flange_id].placement)
        rpy = np.asarray(tool_rpy, dtype=float)
        if rpy.shape != (3,) or not np.all(np.isfinite(rpy)):
            raise InputError(f"tool_rpy needs 3 finite angles in rad, got {tool_rpy!r}")
        self.tool_rotation = pin.rpy.rpyToMatrix(rpy)
        limits = limits or LimitsConfig()
        self.lower = np.asarray(limits.position_lower, dtype=float)
        self.upper = np.asarray(limits.position_upper, dtype=float)
        self.max_joint_step = float(max_joint_step)
        self.min_singular_value = float(min_singular_value)
        self.joint_names = list(self.model.names[1:])
        self.reach = self._chain_length()

    @classmethod
    def from_config(cls, config: MotionConfig) -> "UR5Kinematics":
        """The kinematics of ``config``'s tool, orientation and limits.

        Parameters
        ----------
        config : MotionConfig
            The tool offset, tool rpy, limits, max joint step and min singular value used.

        Returns
        -------
        UR5Kinematics
        """
        return cls(config.tool_offset, config.tool_rpy, config.limits, config.max_joint_step,
                   config.min_singular_value)

    def _chain_length(self) -> float:
        """Sum of the link lengths from the shoulder pan joint to the tool: a bound on the reach."""
        links = [self.model.jointPlacements[j].translation for j in range(2, self.model.njoints)]
        links.append(self.model.frames[self.tool_id].placement.translation)
        return float(sum(np.linalg.norm(link) for link in links))

    def _placement(self, q: np.ndarray) -> pin.SE3:
        """oMf of the tool point at q (updates ``self.data``)."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tool_id)

    def fk(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The tool pose at a configuration, in the base frame.

        Parameters
        ----------
        q : array_like, shape (6,)
            Joint angles, rad.

        Returns
        -------
        position : ndarray, shape (3,)
            The tool point, m.
        rotation : ndarray, shape (3, 3)
            The tool's orientation.
        """
        oMf = self._placement(as_configuration(q))
        return oMf.translation.copy(), oMf.rotation.copy()

    def fk_path(self, Q) -> np.ndarray:
        """The tool points of many configurations.

        Parameters
        ----------
        Q : array_like, shape (N, 6)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (N, 3)
            The tool points in the base frame, m.

        Raises
        ------
        InputError
            If ``Q`` is not of shape (N, 6).
        """
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != 6:
            raise InputError(f"Q must have shape (N, 6), got {Q.shape}")
        if self.chain is not None:
            return self.chain.tool_points(Q)
        return np.array([self._placement(q).translation for q in Q]).reshape(len(Q), 3)

    def jacobian(self, q) -> np.ndarray:
        """The tool Jacobian at a configuration, in the base-aligned frame at the tool.

        Parameters
        ----------
        q : array_like, shape (6,)
            The configuration where the Jacobian is taken, rad.

        Returns
        -------
        ndarray, shape (6, 6)
            Rows: linear (m/rad), then angular (rad/rad) velocity of the tool.
        """
        q = as_configuration(q)
        return pin.computeFrameJacobian(self.model, self.data, q, self.tool_id,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def _solve(self, oMdes: pin.SE3, q: np.ndarray, n_rows: int = 6) -> tuple[np.ndarray, bool]:
        """Damped least squares from ``q`` on the first ``n_rows`` components of the SE(3) error
        (6: the pose, 3: the position only); returns (q, converged)."""
        damping = IK_DAMPING * np.eye(n_rows)
        for _ in range(IK_MAX_ITERATIONS):
            fMd = self._placement(q).actInv(oMdes)
            error = pin.log6(fMd).vector[:n_rows]
            if (np.linalg.norm(error[:3]) < IK_POSITION_TOLERANCE
                    and np.linalg.norm(error[3:]) < IK_ROTATION_TOLERANCE):
                return q, True
            J = (pin.Jlog6(fMd.inverse())
                 @ pin.computeFrameJacobian(self.model, self.data, q, self.tool_id))[:n_rows]
            step = J.T @ np.linalg.solve(J @ J.T + damping, error)
            largest = np.max(np.abs(step))
            if largest > IK_MAX_STEP:
                step *= IK_MAX_STEP / largest
            q = pin.integrate(self.model, q, step)
        return q, False

    def _smallest_singular_value(self, q: np.ndarray) -> float:
        J = pin.computeFrameJacobian(self.model, self.data, q, self.tool_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return float(np.linalg.svd(J, compute_uv=False)[-1])

    def tool_rotation_at(self, yaw: float = 0.0) -> np.ndarray:
        """The tool's rotation at a yaw about the base's vertical from ``tool_rpy``.

        Parameters
        ----------
        yaw : float
            rad.

        Returns
        -------
        ndarray, shape (3, 3)
        """
        return pin.rpy.rpyToMatrix(0.0, 0.0, float(yaw)) @ self.tool_rotation

    def yaw_of(self, rotation: np.ndarray) -> float:
        """The yaw of a tool rotation about the base's vertical from ``tool_rpy``.

        The tool's tilt, if any, is ignored.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            The tool's orientation in the base frame.

        Returns
        -------
        float
            rad, in (-pi, pi].
        """
        relative = np.asarray(rotation, dtype=float) @ self.tool_rotation.T
        return float(np.arctan2(relative[1, 0], relative[0, 0]))

    def ik(self, point, q_seed=None, yaw: float = 0.0) -> np.ndarray:
        """The configuration putting the tool point at ``point``, the tool turned by ``yaw``.

        Parameters
        ----------
        point : array_like, shape (3,)
            The tool point in the base frame, m.
        q_seed : array_like, shape (6,), or None
            Where the damped least squares start, rad; None: ``HOME_Q``.
        yaw : float
            rad about the vertical from ``tool_rpy``.

        Returns
        -------
        ndarray, shape (6,)
            Joint angles, rad, within the limits.

        Raises
        ------
        UnreachableError
            With the reason: out of reach, a joint limit, or singular.
        """
        point = as_points(np.reshape(point, (1, -1)), "point")[0]
        q_seed = HOME_Q if q_seed is None else as_configuration(q_seed, "q_seed")
        return self._ik(point, q_seed, float(yaw))

    def _ik(self, point: np.ndarray, q_seed: np.ndarray, yaw: float) -> np.ndarray:
        """:meth:`ik` of a checked ``point`` (3,) and ``q_seed`` (6,)."""
        problem = self._reach_problem(point)
        if problem:
            raise UnreachableError(problem)
        oMdes = pin.SE3(self.tool_rotation_at(yaw), point)
        start = self._closed_form(oMdes, q_seed)
        q, converged = self._solve(oMdes, q_seed.copy() if start is None else start)
        if not converged:
            residual = np.linalg.norm(self._placement(q).actInv(oMdes).translation)
            stretched = abs(np.sin(q[2])) < STRETCHED_ELBOW
            if not stretched and self._smallest_singular_value(q) < self.min_singular_value:
                reason = "singular (the IK stalls at a shoulder or wrist singularity)"
            elif self._solve(oMdes, q_seed.copy(), n_rows=3)[1]:
                reason = ("out of reach with the tool orientation (the tool point alone could "
                          "get there)")
            else:
                reason = "out of reach"
            raise UnreachableError(f"point {point.round(4).tolist()} is {reason}: the IK stops "
                                   f"{residual * 1e3:.1f} mm away")
        problem = (self._limit_problem(point, q)
                   or self._singular_problem(point, self._smallest_singular_value(q)))
        if problem:
            raise UnreachableError(problem)
        return q

    def _closed_form(self, oMdes: pin.SE3, q_seed: np.ndarray) -> np.ndarray | None:
        """The closed-form solution (6,) for the tool at ``oMdes`` on the branch nearest
        ``q_seed`` (6,), or None (out of reach in closed form, or a model it does not know)."""
        if self.geometry is None:
            return None
        flange = oMdes * self.flange_in_tool
        return self.geometry.nearest(flange.rotation, flange.translation, q_seed)

    def _flange_targets(self, points: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, ...]:
        """The tool rotations (N, 3, 3) for ``points`` (N, 3) turned by ``yaw`` (N,), and the
        flange poses (rotations (N, 3, 3), positions (N, 3)) that put the tool there."""
        c, s = np.cos(yaw), np.sin(yaw)
        turn = np.zeros((len(yaw), 3, 3))
        turn[:, 0, 0], turn[:, 0, 1], turn[:, 1, 0], turn[:, 1, 1], turn[:, 2, 2] = c, -s, s, c, 1.0
        tool = turn @ self.tool_rotation                        # Rz(yaw) @ Rpy(tool_rpy), as ik's
        return (tool, tool @ self.flange_in_tool.rotation,
                points + tool @ self.flange_in_tool.translation)

    def _passes(self, Q: np.ndarray, points: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        """Which closed-form solutions ``Q`` (N, 6) pass :meth:`ik`'s checks (N,) for the tool at
        ``points`` (N, 3) with ``rotations`` (N, 3, 3): the pose met within the IK's tolerances
        (by the batched forward kinematics, equal to Pinocchio's to 1e-12), the joint limits and
        the smallest singular value of the Jacobian."""
        if len(Q) == 0:
            return np.zeros(0, dtype=bool)
        finite = np.all(np.isfinite(Q), axis=1)
        Q = np.where(finite[:, None], Q, 0.0)
        position, rotation, jacobians = self.chain.poses_and_jacobians(Q)
        error = np.swapaxes(rotations, 1, 2) @ rotation                          # (N, 3, 3)
        turn = np.stack([error[:, 2, 1] - error[:, 1, 2], error[:, 0, 2] - error[:, 2, 0],
                         error[:, 1, 0] - error[:, 0, 1]], axis=1) / 2          # sin(angle) axis
        sigma = np.linalg.svd(jacobians, compute_uv=False)[:, -1]
        return (finite & (np.linalg.norm(position - points, axis=1) < IK_POSITION_TOLERANCE)
                & (np.linalg.norm(turn, axis=1) < IK_ROTATION_TOLERANCE)
                & np.all((Q >= self.lower) & (Q <= self.upper), axis=1)
                & (sigma >= self.min_singular_value))

    def closed_form(self, points, yaw, seeds) -> np.ndarray:
        """:meth:`ik` of many points at once, each on the branch nearest its seed, where the
        closed-form solution passes ik's checks; NaN rows where it does not (out of reach, a joint
        limit, singular, or a model without the closed form): solve those by :meth:`ik`, which
        says why.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            Tool points in the base frame, m.
        yaw : array_like, shape (N,)
            rad about the vertical from ``tool_rpy``.
        seeds : array_like, shape (N, 6)
            The configurations to be nearest to, rad.

        Returns
        -------
        ndarray, shape (N, 6)
            rad; NaN rows where :meth:`ik` is needed.
        """
        points, yaw = np.asarray(points, dtype=float).reshape(-1, 3), np.asarray(yaw, dtype=float)
        seeds = np.asarray(seeds, dtype=float).reshape(-1, 6)
        Q = np.full((len(points), 6), np.nan)
        if self.geometry is None or self.chain is None:
            return Q
        tool, flange_rotation, flange_position = self._flange_targets(points, yaw)
        Q = nearest_branches(self.geometry.branches(flange_rotation, flange_position, seeds[:, 5]),
                             seeds)
        Q[~self._passes(Q, points, tool)] = np.nan
        return Q

    def _continued_in_closed_form(self, Q: np.ndarray, poses: np.ndarray) -> int:
        """Fill ``Q`` (K, 6) from row 1 on with the closed-form solutions at ``poses`` (K, 4: x,
        y, z, yaw), each on the branch nearest the row before, as :meth:`_follow` gives them
        where no step needs halving; returns the first row that needs :meth:`_follow` (K if
        none): a joint or the yaw stepping more than ``max_joint_step``, another branch nearer,
        or a check failed.

        All rows at once: row 1's nearest branch is followed through every row (whole turns
        unwrapped along the rows), then each row is checked to be the nearest to the row before.
        """
        if self.geometry is None or self.chain is None or len(Q) < 2:
            return 1
        tool, flange_rotation, flange_position = self._flange_targets(poses[1:, :3], poses[1:, 3])
        branches = self.geometry.branches(flange_rotation, flange_position, np.zeros(len(Q) - 1))
        first = distances(branches[:1], Q[:1])[0]
        if np.isinf(first.min()):
            return 1
        branch = int(np.argmin(first))
        along = np.unwrap(np.vstack([Q[:1], branches[:, branch]]), axis=0)   # (K, 6)
        nearest = np.argmin(distances(branches, along[:-1]), axis=1) == branch
        fine = (nearest & ~np.isnan(along[1:, 0])
                & (np.abs(np.diff(along, axis=0)).max(axis=1) <= self.max_joint_step)
                & (np.abs(np.diff(poses[:, 3])) <= self.max_joint_step))
        end = 1 + (len(fine) if fine.all() else int(np.argmin(fine)))
        Q[1:end] = along[1:end]
        failed = np.flatnonzero(~self._passes(Q[1:end], poses[1:end, :3], tool[:end - 1]))
        return 1 + int(failed[0]) if len(failed) else end

    def _reach_problem(self, point: np.ndarray) -> str | None:
        """Why ``point`` (3,) is beyond the arm's reach from the shoulder, or None."""
        distance = float(np.linalg.norm(point - self.model.jointPlacements[1].translation))
        if distance <= self.reach:
            return None
        return (f"point {point.round(4).tolist()} is out of reach: {distance:.3f} m from the "
                f"shoulder, the arm reaches at most {self.reach:.3f} m")

    def _limit_problem(self, point: np.ndarray, q: np.ndarray) -> str | None:
        """Which joint limit ``q`` (6,), the configuration at ``point`` (3,), breaks, or None."""
        outside = np.flatnonzero((q < self.lower) | (q > self.upper))
        if len(outside) == 0:
            return None
        j = int(outside[0])
        return (f"point {point.round(4).tolist()} breaks a joint limit: {self.joint_names[j]} "
                f"would be {q[j]:.3f} rad, outside [{self.lower[j]:.3f}, {self.upper[j]:.3f}]")

    def _singular_problem(self, point: np.ndarray, sigma: float) -> str | None:
        """Why the smallest singular value ``sigma`` of the Jacobian at ``point`` is too small."""
        if sigma >= self.min_singular_value:
            return None
        return (f"point {point.round(4).tolist()} is singular: smallest singular value of the "
                f"Jacobian {sigma:.4f} < {self.min_singular_value}")

    def jacobians(self, Q) -> np.ndarray:
        """:meth:`jacobian` at every configuration of ``Q``, all at once.

        Parameters
        ----------
        Q : array_like, shape (N, 6)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (N, 6, 6)
            The tool Jacobians in the base-aligned frame at the tool (linear rows first).
        """
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        if self.chain is not None:
            return self.chain.jacobians(Q)
        return np.array([self.jacobian(q) for q in Q]).reshape(len(Q), 6, 6)

    def check_configurations(self, points: np.ndarray, Q: np.ndarray, rows) -> None:
        """Check configurations the planner interpolates between its IK solutions, as :meth:`ik`
        checks its own: joint limits and the smallest singular value of the Jacobian.

        Parameters
        ----------
        points : ndarray, shape (N, 3)
            The tool points the configurations are for, m (named in the message).
        Q : ndarray, shape (N, 6)
            The configurations, rad.
        rows : array_like, shape (N,)
            Their path rows.

        Raises
        ------
        UnreachableError
            Naming the first row that breaks a joint limit or is singular, and the reason.
        """
        sigma = np.linalg.svd(self.jacobians(Q), compute_uv=False)[:, -1]
        bad = np.flatnonzero(np.any((Q < self.lower) | (Q > self.upper), axis=1)
                             | (sigma < self.min_singular_value))
        if len(bad):
            i = int(bad[0])
            problem = (self._limit_problem(points[i], Q[i])
                       or self._singular_problem(points[i], float(sigma[i])))
            raise UnreachableError(f"path row {rows[i]}: {problem}")

    def _follow(self, q_from: np.ndarray, p_from: np.ndarray, p_to: np.ndarray,
                depth: int = 0) -> np.ndarray:
        """The IK at ``p_to`` continued from ``q_from`` at ``p_from``: a joint step larger than
        ``max_joint_step`` is retried in two halves, so a long straight step stays on the branch;
        a jump that persists over a step of 1/2^CONTINUATION_DEPTH is a singularity or a flip. A
        yaw step larger than ``max_joint_step`` is halved first.

        p_from, p_to : (4,) x, y, z, yaw."""
        if abs(p_to[3] - p_from[3]) > self.max_joint_step and depth < CONTINUATION_DEPTH:
            # The tool's rotation knows its yaw up to whole turns, and the IK finds the solution
            # nearest q_from: a knot interval turning nearly a whole turn (a turn on the spot is one
            # straight interval) came out as a small step the other way round, within
            # max_joint_step, so it was not halved below (6.26 rad on the spot -> -0.02 rad).
            middle = (p_from + p_to) / 2
            return self._follow(self._follow(q_from, p_from, middle, depth + 1), middle, p_to, depth + 1)
        q = self._ik(p_to[:3], q_from, p_to[3])
        step = np.abs(q - q_from)
        if step.max() <= self.max_joint_step:
            return q
        if depth == CONTINUATION_DEPTH:
            j = int(np.argmax(step))
            raise UnreachableError(
                f"point {p_to[:3].round(4).tolist()} is singular or flips branch: "
                f"{self.joint_names[j]} jumps {step[j]:.3f} rad over "
                f"{np.linalg.norm(p_to[:3] - p_from[:3]) * 1e3:.2f} mm and "
                f"{abs(p_to[3] - p_from[3]):.3f} rad of yaw (at most {self.max_joint_step} rad)")
        middle = (p_from + p_to) / 2
        q_middle = self._follow(q_from, p_from, middle, depth + 1)
        return self._follow(q_middle, middle, p_to, depth + 1)

    def ik_path(self, points, q_seed=None, yaw=None, rows=None) -> np.ndarray:
        """Configurations along a path, each continued from the previous one (no flips).

        Parameters
        ----------
        points : array_like, shape (T, 3)
            Tool points in the base frame, m.
        q_seed : array_like, shape (6,), or None
            The seed of the first point, rad; None: ``HOME_Q``.
        yaw : array_like, shape (T,), or None
            The tool's yaw at each point (rad, continuous); None: 0.
        rows : array_like, shape (K,), or None
            Increasing row indices to solve; None: every row. Each is continued from the one
            before over the straight line between their poses; where that fails, row by row
            through the rows between, so an error names the first row that fails. Every row is
            checked to be within the arm's reach.

        Returns
        -------
        ndarray, shape (K, 6)
            Joint angles at ``rows``, rad (K = T by default).

        Raises
        ------
        InputError
            If ``points``, ``yaw`` or ``rows`` is malformed.
        UnreachableError
            Naming the row and the reason.
        """
        points = as_points(points)
        yaw = np.zeros(len(points)) if yaw is None else np.asarray(yaw, dtype=float)
        if yaw.shape != (len(points),) or not np.all(np.isfinite(yaw)):
            raise InputError(f"yaw must be {len(points)} finite angles in rad, one per point, "
                             f"got shape {yaw.shape}")
        rows = np.arange(len(points)) if rows is None else np.asarray(rows, dtype=int)
        if (rows.ndim != 1 or len(rows) == 0 or np.any(np.diff(rows) <= 0) or rows[0] < 0
                or rows[-1] >= len(points)):
            raise InputError(f"rows must be increasing indices into the {len(points)} points")
        self._check_reach(points)
        poses = np.column_stack([points, yaw])
        Q = np.empty((len(rows), 6))
        seed = HOME_Q if q_seed is None else as_configuration(q_seed, "q_seed")
        try:
            Q[0] = self._ik(poses[rows[0], :3], seed, poses[rows[0], 3])
        except UnreachableError as error:
            raise UnreachableError(f"path row {rows[0]}: {error}") from None
        # Closed form for as long as it goes (the same solutions, at once), then row by row.
        for i in range(self._continued_in_closed_form(Q, poses[rows]), len(rows)):
            try:
                Q[i] = self._follow(Q[i - 1], poses[rows[i - 1]], poses[rows[i]])
            except UnreachableError:
                Q[i] = self._row_by_row(Q[i - 1], poses, rows[i - 1], rows[i])
        return Q

    def _check_reach(self, points: np.ndarray) -> None:
        """Raise UnreachableError naming the first row of ``points`` (T, 3) beyond the reach."""
        shoulder = self.model.jointPlacements[1].translation
        far = np.flatnonzero(np.linalg.norm(points - shoulder, axis=1) > self.reach)
        if len(far):
            raise UnreachableError(f"path row {far[0]}: {self._reach_problem(points[far[0]])}")

    def _row_by_row(self, q: np.ndarray, poses: np.ndarray, first: int, last: int) -> np.ndarray:
        """The configuration at row ``last`` of ``poses`` (T, 4: x, y, z, yaw), continued from
        ``q`` at row ``first`` through every row between; an error names its row."""
        for row in range(first + 1, last + 1):
            try:
                q = self._follow(q, poses[row - 1], poses[row])
            except UnreachableError as error:
                raise UnreachableError(f"path row {row}: {error}") from None
        return q
