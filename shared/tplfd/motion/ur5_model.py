"""The real UR5 model: the URDF of ``example-robot-data`` (BSD) loaded into Pinocchio.

The robot base frame of tplfd is the URDF's ``base_link`` (Pinocchio's world frame here). The UR
controller's own ``base`` frame is rotated by pi about z from it: a real driver that reports
controller poses rotates them by ``Rz(pi)``.
"""

from __future__ import annotations

import functools
import importlib.metadata
import pathlib

import numpy as np
import pinocchio as pin

from tplfd.errors import InputError

URDF_SUFFIX = "robots/ur_description/urdf/ur5_robot.urdf"
FLANGE_FRAME = "tool0"
TOOL_FRAME = "tool"


@functools.cache
def ur5_urdf_path() -> pathlib.Path:
    """The path of ``ur5_robot.urdf`` inside the installed ``example-robot-data`` distribution."""
    try:
        files = importlib.metadata.distribution("example-robot-data").files or []
    except importlib.metadata.PackageNotFoundError as error:
        raise InputError("the UR5 model needs the package example-robot-data; "
                         "install it with `pip install example-robot-data`") from error
    for file in files:
        if str(file).endswith(URDF_SUFFIX):
            path = pathlib.Path(file.locate())
            if path.is_file():
                return path
    raise InputError(f"example-robot-data is installed but holds no file ending in {URDF_SUFFIX}")


def build_ur5_model(tool_offset=(0.0, 0.0, 0.15)) -> tuple[pin.Model, int]:
    """The UR5 model with a frame ``tool`` at ``tool_offset`` in the flange frame ``tool0``.

    tool_offset : array, shape (3,), metres in the flange frame (z points out of the flange).

    Returns the model and the frame id of the tool point.
    """
    offset = np.asarray(tool_offset, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise InputError(f"tool_offset needs 3 finite values (x, y, z in m), got {tool_offset!r}")
    model = pin.buildModelFromUrdf(str(ur5_urdf_path()))
    flange_id = model.getFrameId(FLANGE_FRAME)
    flange = model.frames[flange_id]
    # The tool frame hangs off the flange's joint, at the flange's placement shifted by the offset.
    placement = flange.placement * pin.SE3(np.eye(3), offset)
    tool_id = model.addFrame(pin.Frame(TOOL_FRAME, flange.parentJoint, flange_id, placement,
                                       pin.FrameType.OP_FRAME))
    return model, tool_id
