"""How the simulated cell's parallel gripper holds a part: its grip axis and symmetry (issue 11).

The tool's yaw is its turn about the vertical from ``MotionConfig.tool_rpy``; at yaw 0 the fingers
close along the base's x axis. A rectangular part is gripped across its short side (a board, a
bolt: the fingers close along the part's width), a square one (the cube) on either face pair,
a disc (the upright battery) at any yaw. Gripping and placing are the same at every
:func:`symmetry_period` of the yaw: half a turn for a rectangle (the gripper and the part are both
symmetric), a quarter turn for a square, any turn for a disc (period 0).
"""

from __future__ import annotations

import numpy as np

from tplfd.sim.objects import Part

SQUARE = 1e-3      # m: a rectangle whose sides differ by less is a square


def symmetry_period(spec: Part) -> float:
    """The yaw period (rad) after which a grip of ``spec`` or its placement looks the same; 0: any."""
    if spec.shape == "disc":
        return 0.0
    return np.pi / 2 if abs(spec.length - spec.width) < SQUARE else np.pi


def nearest_equivalent(angle: float, period: float, near: float) -> float:
    """``angle`` + k ``period`` nearest ``near`` (rad); period 0 (any angle will do): ``near``."""
    if period <= 0:
        return float(near)
    return float(angle + np.round((near - angle) / period) * period)


def grip_yaw(spec: Part, theta: float, near: float) -> float:
    """The tool's yaw gripping ``spec`` lying at angle ``theta`` across its short side, the
    equivalent nearest ``near`` (the yaw the hand comes from)."""
    across = theta + np.pi / 2 if spec.length >= spec.width else theta
    return nearest_equivalent(across, symmetry_period(spec), near)


def place_yaw(spec: Part, grip_offset: float, target_theta: float, near: float) -> float:
    """The tool's yaw that sets ``spec``, held at ``grip_offset`` (tool yaw - part angle, rad),
    down aligned with a target at angle ``target_theta``, the equivalent nearest ``near``."""
    return nearest_equivalent(target_theta + grip_offset, symmetry_period(spec), near)
