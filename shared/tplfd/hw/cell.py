"""The devices of a cell file (``deploy/cell.toml``): its ``[workspace]``, ``[robot]`` and ``[camera]``.

    [workspace]                # where the tool point may go (tplfd.hw.workspace.Workspace)
    table_z = 0.0
    [robot]                    # the robot type (tplfd.hw.robots) and its options
    type = "sim_ur5"
    clock = "realtime"
    [camera]                   # the camera type (tplfd.hw.cameras) and its options
    type = "sim"
    [camera.cell]              # the simulated camera's own: the cell it renders (tplfd.sim.CellConfig)
    projection = "pinhole"

The launcher hands the file to the services that read it (``cell_config = true`` in their
``[services.NAME]`` table: ``--cell-config FILE``).
"""

from __future__ import annotations

import pathlib
import tomllib
from typing import Any

from tplfd.config import apply_path_overrides
from tplfd.errors import InputError
from tplfd.hw.camera import CameraConfig
from tplfd.hw.cameras import camera_config
from tplfd.hw.robot import RobotConfig
from tplfd.hw.robots import robot_config
from tplfd.hw.workspace import Workspace

SERVICE_ROBOT = {"type": "sim_ur5", "clock": "realtime"}   # the robot service without a cell file
SERVICE_CAMERA = {"type": "sim"}                            # the camera service without a cell file


def read_cell_file(cell_file) -> dict[str, Any]:
    """The tables of a cell file; InputError naming the file if it cannot be read or parsed."""
    path = pathlib.Path(cell_file)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise InputError(f"cell file {path}: cannot read: {error.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"cell file {path}: not valid TOML: {error}") from None


def load_workspace(cell_file=None) -> Workspace:
    """The ``[workspace]`` of a cell file; the default workspace without a file or table."""
    if cell_file is None:
        return Workspace()
    table = read_cell_file(cell_file).get("workspace")
    return Workspace.from_table(table, f"cell file {cell_file}: [workspace]")


def device_table(cell_file, name: str, default: dict | None) -> tuple[dict | None, str]:
    """The ``[name]`` table of a cell file (``default`` without a file or table) and where it is
    from, for errors; InputError if it is not a table."""
    table = None if cell_file is None else read_cell_file(cell_file).get(name)
    if table is not None and not isinstance(table, dict):
        raise InputError(f"cell file {cell_file}: [{name}] must be a table, got {table!r}")
    where = f"[{name}]" if cell_file is None else f"cell file {cell_file}: [{name}]"
    return (table if table is not None else default), where


def load_robot_config(cell_file=None, default: dict | None = None) -> RobotConfig:
    """The ``[robot]`` of a cell file with the file's workspace; ``default`` (a ``[robot]`` table)
    without a file or table."""
    table, where = device_table(cell_file, "robot", default)
    return robot_config(table, load_workspace(cell_file), where)


def load_camera_config(cell_file=None, default: dict | None = None, overrides: list[str] = ()) -> CameraConfig:
    """The ``[camera]`` of a cell file, ``default`` (a ``[camera]`` table) without a file or table,
    with ``overrides`` (``field=value``, ``cell.projection=top_view``: the camera service's ``--set``)."""
    table, where = device_table(cell_file, "camera", default)
    return camera_config(apply_path_overrides(table or {}, list(overrides)), where)
