"""The cell's workspace: where the tool point may go (robot base frame, metres).

A box above the table (the table plane plus a margin below, ``x_range``, ``y_range`` and ``z_max``
around it), cut by the arm's reach (a sphere about the base origin) and kept clear of the robot's
own base column (``inner_radius`` about the base's z axis). Every motion, taught or planned, is
checked against it (:mod:`tplfd.hw.safety`, ``tplfd plan``, the planner) and refused with the row
and the reason if a tool point leaves it. Configured in the ``[workspace]`` table of
``deploy/cell.toml`` (:func:`tplfd.hw.cell.load_workspace`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from tplfd.errors import InputError


@dataclasses.dataclass(frozen=True)
class Workspace:
    """The region the tool point must stay in, robot base frame, metres.

    Parameters
    ----------
    table_z : float
        m, height of the table plane.
    table_margin : float
        m, the tool point stays at least this far above the table plane.
    x_range, y_range : (float, float)
        m, (low, high) of the box over the table.
    z_max : float
        m, the top of the box.
    reach : float
        m, the largest distance of the tool point from the base origin.
    inner_radius : float
        m, the smallest distance of the tool point from the base's z axis (the robot's own
        column).

    Raises
    ------
    InputError
        Naming the field, if one is not finite, a range is empty or the box is empty.
    """

    table_z: float = 0.0
    table_margin: float = 0.002
    x_range: tuple[float, float] = (0.1, 0.85)
    y_range: tuple[float, float] = (-0.5, 0.5)
    z_max: float = 0.6
    reach: float = 0.9
    inner_radius: float = 0.15

    def __post_init__(self) -> None:
        for name in ("table_z", "table_margin", "z_max", "reach", "inner_radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"workspace.{name} must be a finite number, got {value!r}")
        for name in ("x_range", "y_range"):
            value = getattr(self, name)
            try:
                low, high = (float(v) for v in value)
            except (TypeError, ValueError):
                raise InputError(f"workspace.{name} must be [low, high] in m, got {value!r}") from None
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise InputError(f"workspace.{name} must be finite with low < high, got {value!r}")
        if self.table_margin < 0 or self.inner_radius < 0:
            raise InputError(f"workspace.table_margin and inner_radius must be >= 0, got "
                             f"{self.table_margin!r}, {self.inner_radius!r}")
        if not self.z_max > self.floor:
            raise InputError(f"workspace.z_max {self.z_max} must lie above the table plane + margin "
                             f"{self.floor}")
        if not self.reach > self.inner_radius:
            raise InputError(f"workspace.reach {self.reach} must exceed inner_radius {self.inner_radius}")

    @property
    def floor(self) -> float:
        """The lowest height the tool point may take: the table plane + the margin, m."""
        return self.table_z + self.table_margin

    def reasons(self, points: np.ndarray) -> list[str | None]:
        """Why each point is outside the workspace.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            Tool points in the base frame, m.

        Returns
        -------
        list of str or None
            N entries: the reason, or None where the point is inside.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        x, y, z = points.T
        tests = [
            (~np.isfinite(points).all(axis=1), lambda p: "is not finite"),
            (z < self.floor, lambda p: f"is {(self.floor - p[2]) * 1e3:.1f} mm below the table plane "
                                       f"z = {self.table_z:g} m + margin {self.table_margin * 1e3:g} mm"),
            (z > self.z_max, lambda p: f"is above the workspace's top z = {self.z_max:g} m"),
            ((x < self.x_range[0]) | (x > self.x_range[1]),
             lambda p: f"has x outside the workspace's [{self.x_range[0]:g}, {self.x_range[1]:g}] m"),
            ((y < self.y_range[0]) | (y > self.y_range[1]),
             lambda p: f"has y outside the workspace's [{self.y_range[0]:g}, {self.y_range[1]:g}] m"),
            (np.linalg.norm(points, axis=1) > self.reach,
             lambda p: f"is {np.linalg.norm(p):.3f} m from the base, beyond the reach {self.reach:g} m"),
            (np.hypot(x, y) < self.inner_radius,
             lambda p: f"is {np.hypot(p[0], p[1]):.3f} m from the base's axis, inside its column "
                       f"(inner radius {self.inner_radius:g} m)"),
        ]
        found: list[str | None] = [None] * len(points)
        for outside, reason in tests:
            for row in np.flatnonzero(outside):
                if found[row] is None:
                    found[row] = reason(points[row])
        return found

    def first_outside(self, points) -> tuple[int, str] | None:
        """The first of ``points`` outside the workspace.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            As in :meth:`reasons`.

        Returns
        -------
        (int, str) or None
            Its row and the reason; None if all are inside.
        """
        for row, reason in enumerate(self.reasons(points)):
            if reason is not None:
                return row, reason
        return None

    @classmethod
    def from_table(cls, table: dict | None, where: str = "[workspace]") -> "Workspace":
        """The workspace of a TOML table (absent keys keep their defaults).

        Parameters
        ----------
        table : dict or None
            The ``[workspace]`` table; None: the defaults.
        where : str
            The table's name in error messages.

        Returns
        -------
        Workspace

        Raises
        ------
        InputError
            Naming ``where``, for something that is no table, an unknown key or a bad value.
        """
        if table is not None and not isinstance(table, dict):
            raise InputError(f"{where} must be a table, got {table!r}")
        table = dict(table or {})
        known = {field.name for field in dataclasses.fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise InputError(f"{where}: unknown key(s) {unknown}; known: {sorted(known)}")
        for name in ("x_range", "y_range"):
            if isinstance(table.get(name), list):
                table[name] = tuple(table[name])
        try:
            return cls(**table)
        except InputError as error:
            raise InputError(f"{where}: {error}") from None

