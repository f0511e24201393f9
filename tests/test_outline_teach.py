"""Plain parts end to end: outline frames in the pool, teach refuses what it cannot explain, bad scenes."""

import dataclasses

import numpy as np
import pytest

from tplfd import cli
from tplfd.demos import DemoSet
from tplfd.errors import FrameNotFoundError, InputError, ModelCheckError
from tplfd.evaluate import compare_to_truth, frame_parts
from tplfd.learn import GMMConfig
from tplfd.model import TaskModel
from tplfd.reproduce_flow import reproduce
from tplfd.sim import CellConfig, Task, make_task, render_scene, simulate, simulate_demos, simulate_scene
from tplfd.sim.objects import part
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import teach

TASK, SEED = "pick_place", 0
PLAIN = CellConfig(look="plain")
CONFIG = TeachConfig(gmm=GMMConfig(n_components=30), hands="off")   # one EM fit instead of the K search


@pytest.fixture(scope="module")
def demos():
    camera, images, paths, poses = simulate_demos(TASK, 5, SEED, PLAIN)
    return DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(5)], [], []), poses


@pytest.fixture(scope="module")
def taught(demos):
    return teach(demos[0], CONFIG, task=TASK)


def _footprints():
    return {name: (part(kind).length, part(kind).width) for name, kind in make_task(TASK).kinds.items()}


def test_plain_parts_get_outline_frames_that_reproduce_new_scenes(demos, taught):
    _, poses = demos
    model, report = taught
    assert report.outlines >= 2 and report.held_out_mm is not None and report.held_out_mm < 5
    assert {f.kind for f in model.frames} == {"outline"}
    parts = frame_parts(report.diagnostics["relevant_pos"], poses, _footprints())
    assert sorted(parts) == ["box", "cube"]
    for k in range(2):
        image, truth, _ = simulate_scene(TASK, SEED, k, PLAIN)
        path, located = reproduce(model, image, source=f"scene {k}")
        errors = compare_to_truth(path, truth)
        assert errors["parts"] < 3e-3 and errors["grasp_release"] < 3e-3, (k, errors)
        assert (located.support > 100).all()


def test_a_model_with_outline_frames_is_saved_and_reproduces_the_same(tmp_path, taught):
    model, _ = taught
    model.save(tmp_path / "m.json")
    back = TaskModel.load(tmp_path / "m.json")
    image, _, _ = simulate_scene(TASK, SEED, 0, PLAIN)
    np.testing.assert_allclose(reproduce(back, image)[0], reproduce(model, image)[0])


def test_a_missing_part_in_a_new_scene_is_named_and_no_path_comes_out(demos, taught):
    model, report = taught
    task = make_task(TASK)
    _, _, scene = simulate_scene(TASK, SEED, 1, PLAIN)
    without_cube = Task("no_cube", "", task.parts[1:], (), task.clutter)
    image = render_scene(without_cube, scene, np.random.default_rng(2), PLAIN)
    parts = frame_parts(report.diagnostics["relevant_pos"], demos[1], _footprints())
    cube = next(f.name for f, p in zip(model.frames, parts) if p == "cube")
    with pytest.raises(FrameNotFoundError, match=f"{cube} not found"):
        reproduce(model, image)
    cube_part = task.parts[0]
    twins = Task("twins", "", (cube_part, dataclasses.replace(cube_part, name="cube_2"), *task.parts[1:]), (),
                 task.clutter)
    side_by_side = {**scene, "cube": np.array([0.40, 0.0, 0.0]),             # a second cube of its colour
                    "cube_2": np.array([0.40, part("cube").width + 3e-4, 0.0])}   # touching it
    image = render_scene(twins, side_by_side, np.random.default_rng(2), PLAIN)
    with pytest.raises(FrameNotFoundError, match=f"{cube} is ambiguous: it touches a part of its colour"):
        reproduce(model, image)                                     # named, and no path comes out


@pytest.mark.slow
def test_teach_refuses_a_model_that_misses_its_demonstrations_and_says_why(demos):
    demo_set, _ = demos
    keypoints_only = dataclasses.replace(CONFIG, outline_frames=False)
    with pytest.raises(InputError, match="only 1 lead frames were found; the grasp at .* is fixed in no frame"):
        teach(demo_set, keypoints_only, task=TASK)               # the failure, now with its cause
    keypoints_only = dataclasses.replace(keypoints_only, n_relevant=1)
    with pytest.raises(ModelCheckError) as refused:
        teach(demo_set, keypoints_only, task=TASK)
    text = str(refused.value)
    assert "misses its demonstrations at the parts by" in text
    assert "the grasp at (" in text and "is fixed in no frame" in text and "near it in demo_01" in text
    assert "--force" in text
    model, report = teach(demo_set, keypoints_only, task=TASK, force=True)
    assert report.warnings and report.warnings[0] in text and report.held_out_mm > 5


def test_teach_command_refuses_then_writes_with_force(tmp_path, capsys):
    folder = tmp_path / "plain"
    simulate("glue", folder, n_demos=4, n_scenes=0, seed=1, cell=PLAIN)
    args = ["teach", str(folder), "--model", str(tmp_path / "m.json"), "--quiet",
            "--set", "teach.outline_frames=false", "--set", "gmm.n_components=12", "--set", 'teach.hands="off"']
    assert cli.main(args) == 2                                  # the table's frame alone, before any fit
    assert "only 1 lead frames were found; the start of the work at the parts" in capsys.readouterr().err
    args += ["--relevant", "1"]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert "misses its demonstrations at the parts" in err and "is fixed in no frame" in err
    assert not (tmp_path / "m.json").exists()
    assert cli.main(args + ["--force"]) == 0
    assert "WARNING: the model misses its demonstrations" in capsys.readouterr().out
    assert (tmp_path / "m.json").exists()
    with pytest.raises(InputError, match="max_held_out_mm"):
        TeachConfig(max_held_out_mm=-1)


def test_a_dark_holder_and_a_battery_with_one_keypoint_are_taught_by_their_outlines():
    """Plain battery_in_holder, seed 4, through the pinhole: the dark holder's side walls lie between
    its top face and the table, and their foot is the steeper step; the edge fit takes the top face's
    edge, so the holder's height comes out near its 30 mm (24.5 with the steepest step). One keypoint
    on the battery's rim is matched in every demonstration; fewer features than a new scene's fit
    needs, it is no candidate frame (it was chosen over the battery's outline, and located 3 mm off)."""
    task, seed = "battery_in_holder", 4
    camera, images, paths, poses = simulate_demos(task, 5, seed, PLAIN)
    model, report = teach(DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(5)], [], []),
                          CONFIG, task=task)
    footprints = {name: (part(kind).length, part(kind).width) for name, kind in make_task(task).kinds.items()}
    parts = frame_parts(report.diagnostics["relevant_pos"], poses, footprints)
    assert sorted(parts) == ["battery", "holder"] and {f.kind for f in model.frames} == {"outline"}
    holder = report.relevant[parts.index("holder")]
    assert abs(report.heights[holder]["height"] - 0.030) < 2e-3, report.heights
    image, truth, _ = simulate_scene(task, seed, 0, PLAIN)
    errors = compare_to_truth(reproduce(model, image)[0], truth)
    assert errors["parts"] < 3e-3 and errors["grasp_release"] < 3e-3, errors
