"""Teach and reproduce through the simulated pinhole camera: part heights inferred, stored, used."""

import numpy as np
import pytest

from tplfd.demos import DemoSet
from tplfd.evaluate import compare_to_truth, frame_parts
from tplfd.learn import GMMConfig
from tplfd.model import TaskModel
from tplfd.pipeline import TeachConfig, reproduce, teach
from tplfd.sim import CellConfig, make_task, simulate_demos, simulate_scene
from tplfd.sim.objects import part

TASK, SEED = "pick_place", 1
CELL = CellConfig(projection="pinhole")
CONFIG = TeachConfig(gmm=GMMConfig(n_components=30), hands="off")   # one EM fit instead of the search


@pytest.mark.slow
def test_pinhole_heights_are_inferred_and_new_scenes_reproduced(tmp_path):
    camera, images, paths, poses = simulate_demos(TASK, 5, SEED, CELL)
    model, report = teach(DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(5)], [], []),
                          CONFIG, task=TASK)
    task = make_task(TASK)
    footprints = {name: (part(kind).length, part(kind).width) for name, kind in task.kinds.items()}
    parts = frame_parts(report.diagnostics["relevant_pos"], poses, footprints)
    assert sorted(parts) == ["box", "cube"]
    for spec, name in zip(model.frames, parts):
        true_height = part(task.kinds[name]).height
        assert abs(spec.height - true_height) < 4e-3, (name, spec.height)
        assert spec.object_model.height == spec.height
        assert report.heights[spec.name]["reason"] == "rigid with the tool"
    assert any("heights of the relevant frames" in line and "mm" in line for line in report.lines())
    model.save(tmp_path / "model.json")
    loaded = TaskModel.load(tmp_path / "model.json")
    assert [f.height for f in loaded.frames] == [f.height for f in model.frames]
    image, truth, _ = simulate_scene(TASK, SEED, 0, CELL)
    path, _ = reproduce(loaded, image)
    errors = compare_to_truth(path, truth, camera.table_z)
    assert errors["parts"] < 3e-3 and errors["grasp_release"] < 3e-3
