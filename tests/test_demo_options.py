"""tplfd demo's options for the simulated camera reach the cell it renders (and the demonstrator's)."""

import argparse
import dataclasses

from tplfd.commands import demo
from tplfd.launch import default_cell_file


def parsed(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    return parser.parse_args(argv)


def test_look_and_projection_set_the_simulated_cell_and_default_to_the_cell_file():
    overrides = demo.camera_overrides(parsed(["--look", "plain", "--projection", "top_view"]))
    cell = demo.simulated_camera_cell(default_cell_file(), overrides)
    assert (cell.look, cell.projection) == ("plain", "top_view")
    assert demo.camera_overrides(parsed([])) == []
    cell_file = demo.simulated_camera_cell(default_cell_file(), [])
    plain = demo.simulated_camera_cell(default_cell_file(), demo.camera_overrides(parsed(["--look", "plain"])))
    assert plain == dataclasses.replace(cell_file, look="plain") and cell_file.look == "textured"
