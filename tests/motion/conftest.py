"""Shared paths and planned trajectories of the motion tests (planned once per session)."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.motion import MotionConfig, UR5Kinematics, plan_trajectory


def pick_and_place_path(n: int = 41) -> np.ndarray:
    """A path (n, 5) over the work table: down to a part, close, up and across, open at the end.

    x 0.35 -> 0.65, y -0.2 -> 0.2, z 0.30 -> 0.02 -> 0.25 m; g closes at the middle row.
    """
    s = np.linspace(0.0, 1.0, n)
    z = np.where(s < 0.5, 0.30 - 0.28 * np.sin(np.pi * s), 0.02 + 0.23 * np.sin(np.pi * (s - 0.5)))
    return np.column_stack([4.0 * s, 0.35 + 0.3 * s, -0.2 + 0.4 * s, z, s >= 0.5])


@pytest.fixture(scope="session")
def kinematics() -> UR5Kinematics:
    return UR5Kinematics()


@pytest.fixture(scope="session")
def config() -> MotionConfig:
    return MotionConfig()


@pytest.fixture(scope="session")
def path() -> np.ndarray:
    return pick_and_place_path()


@pytest.fixture(scope="session")
def trajectory(path, config, kinematics):
    return plan_trajectory(path, config, kinematics=kinematics)
