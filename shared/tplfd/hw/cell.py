"""The devices of a cell file (``deploy/cell.toml``): its ``[workspace]`` and its ``[robot]``.

    [workspace]                # where the tool point may go (tplfd.hw.workspace.Workspace)
    table_z = 0.0
    [robot]                    # the robot type (tplfd.hw.robots) and its options
    type = "sim_ur5"
    clock = "realtime"

The launcher hands the file to the services that read it (``cell_config = true`` in their
``[services.NAME]`` table: ``--cell-config FILE``).
"""

from __future__ import annotations

import pathlib
import tomllib
from typing import Any

from tplfd.errors import InputError
from tplfd.hw.robot import RobotConfig
from tplfd.hw.robots import robot_config
from tplfd.hw.workspace import Workspace

SERVICE_ROBOT = {"type": "sim_ur5", "clock": "realtime"}   # the robot service without a cell file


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


def load_robot_config(cell_file=None, default: dict | None = None) -> RobotConfig:
    """The ``[robot]`` of a cell file with the file's workspace; ``default`` (a ``[robot]`` table)
    without a file or table."""
    table = None if cell_file is None else read_cell_file(cell_file).get("robot")
    if table is not None and not isinstance(table, dict):
        raise InputError(f"cell file {cell_file}: [robot] must be a table, got {table!r}")
    where = "[robot]" if cell_file is None else f"cell file {cell_file}: [robot]"
    return robot_config(table if table is not None else default, load_workspace(cell_file), where)
