"""The tasks of the simulated cell: their parts, where the parts may lie, and the path.

A path is a list of waypoints given in the frames of the task's parts (section 3.2: the user saves
way points and the path is interpolated between them); :mod:`tplfd.sim.demonstrator` turns them into
recorded paths. Tasks: the paper's four simulated ones (section 4.1) and the battery and bolt
experiments (sections 4.2, 4.3)::

    glue               trace a glue line along the spine of a book (book moves)
    pick_place         pick a cube, place it in a box (both move)
    sort_boards        pick the smaller of two circuit boards, place it in the green of two boxes
    handover           pick a package, hand it to a human hand (the hand is an orientation-less frame)
    battery_holder     pick the battery holder, place it on the cooling plate (plate stationary)
    battery_in_holder  pick an upright battery, insert it in one cell of the holder (both move)
    battery_contact    trace a circle around a contact point of the holder lid (lid moves)
    bolt               pick a bolt, drop it in the storage box (box stationary)

Poses: a new scene is uniform over the parts' ranges (:meth:`Task.sample_poses`); the
demonstrations of a task are spread over them (:meth:`Task.sample_spread_poses`, a Latin
hypercube), as a user is told to do when teaching (why: :mod:`tplfd.sim.cell`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError, TplfdError
from tplfd.sim.objects import LID_CONTACT, holder_cell, part


@dataclasses.dataclass(frozen=True)
class Placement:
    """Where part ``name`` (catalogue entry ``kind``) may lie: uniform ranges (lo, hi) of x, y, theta.

    lo == hi makes a coordinate stationary.
    """

    name: str
    kind: str
    x: tuple[float, float]
    y: tuple[float, float]
    theta: tuple[float, float] = (-np.pi, np.pi)

    def __post_init__(self) -> None:
        part(self.kind)  # an unknown kind fails here
        for axis in ("x", "y", "theta"):
            lo, hi = getattr(self, axis)
            if lo > hi:
                raise InputError(f"placement {self.name!r}: {axis} range ({lo}, {hi}) is empty")

    @property
    def stationary(self) -> bool:
        return all(getattr(self, a)[0] == getattr(self, a)[1] for a in ("x", "y", "theta"))

    def stratum(self, index: np.ndarray, n: int) -> "Placement":
        """The cell ``index`` of this range cut in ``n`` equal strata along each of x, y, theta.

        index : array-like of int, shape (3,)   the stratum of x, y and theta, each in [0, n)
        """
        def cut(bounds: tuple[float, float], k: int) -> tuple[float, float]:
            lo, hi = bounds
            return lo + (hi - lo) * k / n, lo + (hi - lo) * (k + 1) / n

        kx, ky, kt = (int(k) for k in index)
        return dataclasses.replace(self, x=cut(self.x, kx), y=cut(self.y, ky),
                                   theta=cut(self.theta, kt))


@dataclasses.dataclass(frozen=True)
class Waypoint:
    """A waypoint of the path, in the frame of part ``frame`` (None: the robot base frame).

    points : array-like, shape (K, 3)    local x, y and height above the table, metres; K > 1 is a
        trace, followed continuously from the first to the last point (a glue line, a circle)
    g : gripper state after the waypoint (0 open, 1 closed); a change happens at the waypoint
    precise : the tool works at the part here: demonstrated within a millimetre, never varied
    """

    frame: str | None
    points: tuple[tuple[float, float, float], ...]
    g: float
    precise: bool = False

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
            raise InputError(f"waypoint points must have shape (K, 3), got {pts.shape}")
        if self.g not in (0.0, 1.0):
            raise InputError(f"waypoint gripper state must be 0 or 1, got {self.g!r}")

    def world(self, poses: dict[str, np.ndarray]) -> np.ndarray:
        """The waypoint's points in the base frame for the parts at ``poses``, shape (K, 3)."""
        pts = np.asarray(self.points, dtype=float)
        if self.frame is None:
            return pts.copy()
        x, y, theta = poses[self.frame]
        c, s = np.cos(theta), np.sin(theta)
        xy = pts[:, :2] @ np.array([[c, s], [-s, c]]) + [x, y]
        return np.column_stack([xy, pts[:, 2]])


def at(frame: str | None, x: float, y: float, z: float, g: float, precise: bool = False) -> Waypoint:
    """One waypoint at local (x, y, z) of ``frame``."""
    return Waypoint(frame, ((x, y, z),), float(g), precise)


def trace(frame: str, points: np.ndarray, g: float) -> Waypoint:
    """A precise trace through local points (K, 3) of ``frame``."""
    return Waypoint(frame, tuple(map(tuple, np.asarray(points, float))), float(g), True)


def pick_and_place(start: tuple[float, float, float], item: str, grasp_z: float, hover_z: float,
                   target: str, target_xy: tuple[float, float], place_z: float,
                   target_hover_z: float) -> tuple[Waypoint, ...]:
    """Start, hover over ``item``, grasp at ``grasp_z``, lift, hover over ``target``, release,
    retreat."""
    tx, ty = target_xy
    return (at(None, *start, 0),
            at(item, 0, 0, hover_z, 0),
            at(item, 0, 0, grasp_z, 1, precise=True),
            at(item, 0, 0, hover_z, 1),
            at(target, tx, ty, target_hover_z, 1),
            at(target, tx, ty, place_z, 0, precise=True),
            at(target, tx, ty, target_hover_z, 0))


@dataclasses.dataclass(frozen=True)
class Task:
    """A task of the simulated cell.

    Parameters
    ----------
    name : str
        The task's name (``tplfd sim NAME``).
    description : str
        One line on what it does.
    parts : tuple of Placement
        The task's parts and where they may lie (ranges of x, y in m and theta in rad).
    waypoints : tuple of Waypoint
        The path, each way point in a part's frame (or the base's).
    clutter : tuple of str
        Catalogue kinds of the items that are not part of the task (placed anywhere, anew in
        every scene).

    Raises
    ------
    InputError
        If part names repeat, a way point names an unknown part or a clutter kind is unknown.
    """

    name: str
    description: str
    parts: tuple[Placement, ...]
    waypoints: tuple[Waypoint, ...]
    clutter: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        names = [p.name for p in self.parts]
        if len(set(names)) != len(names):
            raise InputError(f"task {self.name!r}: part names repeat: {names}")
        unknown = {w.frame for w in self.waypoints} - set(names) - {None}
        if unknown:
            raise InputError(f"task {self.name!r}: waypoints refer to unknown parts {sorted(unknown)}")
        for kind in self.clutter:
            part(kind)

    @property
    def kinds(self) -> dict[str, str]:
        """Every item in the scene: name -> catalogue kind (task parts, then clutter)."""
        kinds = {p.name: p.kind for p in self.parts}
        kinds.update({f"clutter_{kind}": kind for kind in self.clutter})
        return kinds

    @property
    def part_names(self) -> list[str]:
        """Every item's name: task parts, then clutter (the keys of :attr:`kinds`)."""
        return list(self.kinds)

    @property
    def relevant(self) -> list[str]:
        """The parts the path is defined in (the frames a learner should find relevant)."""
        return [p.name for p in self.parts if any(w.frame == p.name for w in self.waypoints)]

    def sample_poses(self, rng: np.random.Generator, bounds: np.ndarray, margin: float = 0.01,
                     attempts: int = 200) -> dict[str, np.ndarray]:
        """Poses of every part and clutter item of a new scene.

        Uniform over their ranges, on the table and not overlapping (the parts may lie anywhere
        in their ranges).

        Parameters
        ----------
        rng : numpy.random.Generator
            The draws.
        bounds : ndarray, shape (2, 2)
            The table, [[x_min, x_max], [y_min, y_max]], m.
        margin : float
            m, how far every item stays inside the table.
        attempts : int
            Tries of a placement without overlap.

        Returns
        -------
        dict of str to ndarray, shape (3,)
            Name -> x, y (m), theta (rad).

        Raises
        ------
        TplfdError
            If no placement without overlap is found in ``attempts`` tries.
        """
        bounds = np.asarray(bounds, dtype=float)
        poses = self._place(list(self.parts) + self._clutter(bounds), rng, bounds, margin, attempts)
        if poses is None:
            raise TplfdError(f"task {self.name!r}: could not place its parts without overlap in "
                             f"{attempts} attempts; widen the ranges or use fewer clutter items")
        return poses

    def sample_spread_poses(self, rng: np.random.Generator, bounds: np.ndarray, n: int,
                            margin: float = 0.01, attempts: int = 50) -> list[dict[str, np.ndarray]]:
        """Poses of ``n`` scenes whose task parts are spread over their ranges (demonstrations).

        A Latin hypercube over x, y and theta of every task part: each coordinate's range is cut
        in ``n`` equal strata and every stratum holds the part in exactly one scene (a random
        permutation per part and coordinate), the pose drawn uniformly inside its cell; clutter is
        uniform as in :meth:`sample_poses`. A scene whose cells admit no placement without overlap
        (after a few draws inside them) makes the whole design drawn anew.

        Parameters
        ----------
        rng, bounds, margin
            As in :meth:`sample_poses`.
        n : int
            Scenes, >= 1.
        attempts : int
            Designs drawn before giving up.

        Returns
        -------
        list of dict of str to ndarray, shape (3,)
            n scenes: name -> x, y (m), theta (rad).

        Raises
        ------
        InputError
            If ``n`` < 1.
        TplfdError
            If no design places every scene without overlap in ``attempts`` tries.
        """
        if n < 1:
            raise InputError(f"n must be at least 1, got {n}")
        bounds = np.asarray(bounds, dtype=float)
        clutter = self._clutter(bounds)
        for _ in range(attempts):
            design = rng.permuted(np.tile(np.arange(n), (len(self.parts), 3, 1)), axis=2)  # (P, 3, n)
            scenes = []
            for m in range(n):
                cells = [p.stratum(design[i, :, m], n) for i, p in enumerate(self.parts)]
                poses = self._place(cells + clutter, rng, bounds, margin, attempts=10)
                if poses is None:
                    break
                scenes.append(poses)
            else:
                return scenes
        raise TplfdError(f"task {self.name!r}: could not spread {n} scenes' parts over their ranges "
                         f"without overlap in {attempts} designs; widen the ranges or use fewer "
                         f"clutter items")

    def _clutter(self, bounds: np.ndarray) -> list[Placement]:
        """The clutter items, anywhere on the table."""
        return [Placement(name, kind, tuple(bounds[0]), tuple(bounds[1]))
                for name, kind in self.kinds.items() if name.startswith("clutter_")]

    @staticmethod
    def _place(placements, rng, bounds, margin, attempts) -> dict[str, np.ndarray] | None:
        """Up to ``attempts`` tries of :meth:`_try_place`; None when all fail."""
        for _ in range(attempts):
            poses = Task._try_place(placements, rng, bounds, margin)
            if poses is not None:
                return poses
        return None

    @staticmethod
    def _try_place(placements, rng, bounds, margin) -> dict[str, np.ndarray] | None:
        poses: dict[str, np.ndarray] = {}
        circles: list[tuple[np.ndarray, float]] = []
        for placement in placements:
            spec = part(placement.kind)
            for _ in range(100):
                pose = np.array([rng.uniform(*placement.x), rng.uniform(*placement.y),
                                 rng.uniform(*placement.theta)])
                corners = spec.corners(pose)
                inside = np.all((corners >= bounds[:, 0] + margin) & (corners <= bounds[:, 1] - margin))
                free = all(np.linalg.norm(pose[:2] - c) >= spec.radius + r + margin for c, r in circles)
                if inside and free:
                    break
            else:
                return None
            poses[placement.name] = pose
            circles.append((pose[:2], spec.radius))
        return poses


_START = (0.40, 0.0, 0.28)
_CIRCLE = np.linspace(0.0, 2 * np.pi, 49)  # the paste circle around the lid's contact point
_RADIUS = 0.015

TASKS: dict[str, Task] = {task.name: task for task in [
    Task("glue", "trace a glue line along the spine of a book",
         (Placement("book", "book", (0.42, 0.58), (-0.15, 0.15), (-0.6, 0.6)),),
         (at(None, *_START, 0),
          at("book", -0.085, -0.061, 0.10, 0),
          trace("book", [(-0.085, -0.061, 0.035), (0.085, -0.061, 0.035)], 0),
          at("book", 0.085, -0.061, 0.12, 0)),
         ("note", "pen", "coin")),
    Task("pick_place", "pick a cube and place it in a box; both move",
         (Placement("cube", "cube", (0.32, 0.45), (-0.25, 0.25), (-1.5, 1.5)),
          Placement("box", "box", (0.54, 0.65), (-0.2, 0.2), (-0.5, 0.5))),
         pick_and_place(_START, "cube", 0.0225, 0.12, "box", (0, 0), 0.05, 0.17),
         ("card", "tape", "coin")),
    Task("sort_boards", "pick the smaller of two circuit boards and place it in the green box",
         (Placement("board_large", "board_large", (0.32, 0.48), (-0.27, 0.27), (-0.8, 0.8)),
          Placement("board_small", "board_small", (0.32, 0.48), (-0.27, 0.27), (-0.8, 0.8)),
          Placement("green_box", "green_box", (0.56, 0.67), (-0.24, 0.24), (-0.4, 0.4)),
          Placement("red_box", "red_box", (0.56, 0.67), (-0.24, 0.24), (-0.4, 0.4))),
         pick_and_place(_START, "board_small", 0.005, 0.10, "green_box", (0, 0), 0.06, 0.14),
         ("pen", "note")),
    Task("handover", "pick a package and hand it to a human hand",
         (Placement("package", "package", (0.32, 0.5), (-0.25, 0.25), (-0.8, 0.8)),
          Placement("hand", "hand", (0.62, 0.66), (-0.22, 0.22), (np.pi, np.pi))),
         pick_and_place(_START, "package", 0.025, 0.13, "hand", (0, 0), 0.12, 0.20),
         ("coin", "card")),
    Task("battery_holder", "pick the battery holder and place it on the stationary cooling plate",
         (Placement("holder", "battery_holder", (0.33, 0.5), (-0.27, -0.05), (-0.5, 0.5)),
          Placement("plate", "cooling_plate", (0.6, 0.6), (0.15, 0.15), (0.0, 0.0))),
         pick_and_place(_START, "holder", 0.03, 0.12, "plate", (0, 0), 0.045, 0.15),
         ("pen", "coin", "note")),
    Task("battery_in_holder", "pick an upright battery and insert it in a cell of the holder",
         (Placement("battery", "battery", (0.32, 0.45), (-0.25, 0.25), (-np.pi, np.pi)),
          Placement("holder", "battery_holder", (0.53, 0.65), (-0.2, 0.2), (-0.6, 0.6))),
         pick_and_place(_START, "battery", 0.05, 0.14, "holder", holder_cell(1, 1), 0.065, 0.16),
         ("coin", "card")),
    Task("battery_contact", "trace insulating paste around a contact point of the holder lid",
         (Placement("lid", "holder_lid", (0.38, 0.62), (-0.2, 0.2), (-0.8, 0.8)),),
         (at(None, *_START, 0),
          at("lid", LID_CONTACT[0] + _RADIUS, LID_CONTACT[1], 0.10, 0),
          trace("lid", np.column_stack([LID_CONTACT[0] + _RADIUS * np.cos(_CIRCLE),
                                        LID_CONTACT[1] + _RADIUS * np.sin(_CIRCLE),
                                        np.full_like(_CIRCLE, 0.04)]), 0),
          at("lid", LID_CONTACT[0] + _RADIUS, LID_CONTACT[1], 0.12, 0)),
         ("note", "pen", "tape")),
    Task("bolt", "pick a bolt and drop it in the stationary storage box",
         (Placement("bolt", "bolt", (0.32, 0.48), (-0.25, 0.25), (-1.5, 1.5)),
          Placement("storage_box", "storage_box", (0.62, 0.62), (-0.15, -0.15), (0.0, 0.0))),
         pick_and_place(_START, "bolt", 0.008, 0.10, "storage_box", (0, 0), 0.08, 0.15),
         ("coin", "card", "pen")),
]}


def make_task(name: str) -> Task:
    """The task ``name`` of :data:`TASKS`.

    Parameters
    ----------
    name : str
        A key of :data:`TASKS`.

    Returns
    -------
    Task

    Raises
    ------
    InputError
        For an unknown name, listing the known ones.
    """
    if name not in TASKS:
        raise InputError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    return TASKS[name]
