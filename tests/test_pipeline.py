"""The teach and reproduce flows end to end on a simulated task (tplfd.pipeline, tplfd teach/reproduce)."""

import dataclasses

import cv2
import numpy as np
import pytest

from tplfd import cli
from tplfd.demos import DemoSet, load_path_csv
from tplfd.errors import FrameNotFoundError, InputError
from tplfd.evaluate import compare_to_truth, frame_parts
from tplfd.learn import GMMConfig
from tplfd.model import TaskModel
from tplfd.reproduce_flow import scene_observation
from tplfd.pipeline import (Observation, TeachConfig, image_observation, localise, reproduce,
                            reproduce_from_poses, teach, teach_from_observations)
from tplfd.sim import make_task, simulate, simulate_demos, simulate_scene
from tplfd.sim.objects import part
from tplfd.vision import locate

TASK, SEED = "pick_place", 1
# A fixed K near the one the BIC picks for this task: one EM fit instead of the search (fast)
CONFIG = TeachConfig(gmm=GMMConfig(n_components=30), hands="off")


@pytest.fixture(scope="module")
def demos():
    camera, images, paths, poses = simulate_demos(TASK, 5, SEED)
    return DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(5)], [], []), poses


@pytest.fixture(scope="module")
def taught(demos):
    demo_set, _ = demos
    return teach(demo_set, CONFIG, task=TASK)


@pytest.fixture(scope="module")
def observations(demos):
    demo_set, _ = demos
    return [image_observation(im, CONFIG.vision, name, with_hands=False)
            for im, name in zip(demo_set.images, demo_set.names)]


def footprints():
    return {name: (part(kind).length, part(kind).width) for name, kind in make_task(TASK).kinds.items()}


def test_teach_finds_frames_on_the_cube_and_the_box(demos, taught):
    _, poses = demos
    model, report = taught
    parts = frame_parts(report.diagnostics["relevant_pos"], poses, footprints())
    assert sorted(parts) == ["box", "cube"]
    assert [f.kind for f in model.frames] == ["object", "object"]
    assert report.n_components == 30
    assert report.relevant == [f.name for f in model.frames]


def test_a_new_scene_is_reproduced_within_a_few_mm_at_the_parts(taught):
    model, _ = taught
    image, truth, _ = simulate_scene(TASK, SEED, 0)
    path, located = reproduce(model, image)
    assert path.shape == (model.n_points, 6)          # t, x, y, z, g, yaw: the demonstrations carry the yaw
    assert set(np.unique(path[:, 4])) == {0.0, 1.0}
    errors = compare_to_truth(path, truth, model.camera.table_z)
    assert errors["parts"] < 0.004
    assert errors["grasp_release"] < 0.004


def test_the_poses_the_focused_pass_found_are_those_a_localisation_finds_in_its_features(taught):
    # tplfd.vision.focus.located_features: its check that every object is in the windows' features
    # locates each one; localise takes those poses instead of fitting the objects again
    model, _ = taught
    image, _, _ = simulate_scene(TASK, SEED, 1)
    observation = scene_observation(model, image)
    objects = [f.object_model for f in model.frames if f.kind == "object"]
    assert [known.model for known in observation.poses] == objects
    vision = observation.poses[0].config
    for known in observation.poses:
        pos, ang, n = locate(known.model, observation.features, model.camera, vision)
        np.testing.assert_array_equal(known.pose[0], pos)
        assert known.pose[1:] == (ang, n) and n >= vision.min_inliers
        # another camera or another config is not what the pose was found with
        assert observation.known_pose(known.model, dataclasses.replace(model.camera), vision) is None
        assert observation.known_pose(known.model, model.camera, dataclasses.replace(vision, min_inliers=4)) is None
    fitted = localise(model, dataclasses.replace(observation, poses=[]))
    taken = localise(model, observation)
    np.testing.assert_array_equal(taken.pos, fitted.pos)
    np.testing.assert_array_equal(taken.ang, fitted.ang)
    np.testing.assert_array_equal(taken.support, fitted.support)


def test_the_cut_in_starts_at_the_robot_and_keeps_the_grasp(taught):
    model, _ = taught
    image, truth, _ = simulate_scene(TASK, SEED, 0)
    plain, located = reproduce(model, image)
    start = (0.45, 0.1, 0.3)
    cut = reproduce_from_poses(model, located, start=start)
    np.testing.assert_allclose(cut[0, 1:4], start, atol=1e-9)
    grasp = lambda p: p[np.argmax(p[:, 4] > 0.5), 1:4]          # noqa: E731
    np.testing.assert_allclose(grasp(cut), grasp(plain), atol=1e-3)


@pytest.mark.parametrize("start", ["demonstrations", (0.45, 0.1, 0.3), (0.3, -0.2, 0.25), (0.6, 0.2, 0.35)])
def test_the_joined_path_keeps_the_demonstrations_pace_whatever_the_start(taught, demos, start):
    model, _ = taught
    image, _, _ = simulate_scene(TASK, SEED, 0)
    _, located = reproduce(model, image)
    demo_set, _ = demos
    if start == "demonstrations":     # where the path rests: it crawled at 5.7x the demonstrations' time
        start = np.mean([p[0, 1:4] for p in demo_set.paths], axis=0)
    joined = reproduce_from_poses(model, located, start=start)
    demo_time = np.mean([p[-1, 0] - p[0, 0] for p in demo_set.paths])
    assert 0.7 <= (joined[-1, 0] - joined[0, 0]) / demo_time <= 1.5


def test_the_models_smoothing_shortens_the_path_and_keeps_the_parts(taught):
    model, _ = taught
    image, truth, _ = simulate_scene(TASK, SEED, 0)
    smoothed, located = reproduce(model, image)
    raw = reproduce_from_poses(dataclasses.replace(model, config={**model.config, "smoothing_accel": 0.0}), located)

    def length(path):
        return np.linalg.norm(np.diff(path[:, 1:4], axis=0), axis=1).sum()

    assert model.smoothing_accel == CONFIG.smoothing_accel > 0
    # the zig-zag between the parts is gone: 2.9-4.2 % shorter on scenes 0-3 through the pinhole, whose
    # raw paths are nearer the truth than the top view's (2.3-6.8 % shorter there)
    assert length(smoothed) < 0.98 * length(raw)
    table_z = model.camera.table_z
    assert compare_to_truth(smoothed, truth, table_z)["parts"] <= compare_to_truth(raw, truth, table_z)["parts"] + 2e-4


def test_model_save_and_load_reproduce_the_same_path(taught, tmp_path):
    model, _ = taught
    model.save(tmp_path / "model.json")
    loaded = TaskModel.load(tmp_path / "model.json")
    image, _, _ = simulate_scene(TASK, SEED, 1)
    before, located = reproduce(model, image)
    after, located_after = reproduce(loaded, image)
    np.testing.assert_allclose(after, before, atol=1e-9)
    np.testing.assert_allclose(located_after.pos, located.pos)
    assert loaded.summary["relevant"] == model.summary["relevant"]


def test_a_covered_part_is_a_frame_not_found_naming_it(demos, taught):
    _, poses = demos
    model, report = taught
    parts = frame_parts(report.diagnostics["relevant_pos"], poses, footprints())
    cube_frame = model.frames[parts.index("cube")].name
    image, _, scene_poses = simulate_scene(TASK, SEED, 2)
    corners = part("cube").corners(scene_poses["cube"])
    centre = scene_poses["cube"][:2]
    cover = centre + 1.8 * (corners - centre)                     # cube and its shadow
    pixels = model.camera.table_to_pixel(cover).round().astype(np.int32)
    covered = cv2.fillPoly(image.copy(), [pixels], (128, 128, 128))
    with pytest.raises(FrameNotFoundError, match=cube_frame):
        reproduce(model, covered)


def test_a_model_file_that_is_not_one_is_refused(tmp_path):
    (tmp_path / "bad.json").write_text('{"format": "other"}')
    with pytest.raises(InputError, match="not a tplfd model"):
        TaskModel.load(tmp_path / "bad.json")
    with pytest.raises(InputError, match="model file not found"):
        TaskModel.load(tmp_path / "missing.json")


def test_bad_demonstration_sets_are_refused(demos, observations):
    demo_set, _ = demos
    camera, paths = demo_set.camera, demo_set.paths
    with pytest.raises(InputError, match="at least 2 demonstrations"):
        teach_from_observations(observations[:1], paths[:1], camera, CONFIG)
    with pytest.raises(InputError, match="5 images but 4 paths"):
        teach_from_observations(observations, paths[:4], camera, CONFIG)
    nan = [p.copy() for p in paths]
    nan[2][7, 1] = np.nan
    with pytest.raises(InputError, match="demonstration 3: path holds NaN"):
        teach_from_observations(observations, nan, camera, CONFIG)
    with pytest.raises(InputError, match="n_relevant=40 but only"):
        teach_from_observations(observations, paths, camera, dataclasses.replace(CONFIG, n_relevant=40))


@pytest.mark.parametrize("fields, message", [
    ({"n_points": 5}, "n_points must be an int >= 10"),
    ({"n_relevant": 0}, "n_relevant must be an int >= 1 or 'auto'"),
    ({"n_relevant": "some"}, "n_relevant must be an int >= 1 or 'auto'"),
    ({"relevance_method": "guess"}, "relevance_method must be"),
    ({"hands": "maybe"}, "hands must be"),
    ({"auto_max": 0}, "auto_max must be an int >= 1"),
    ({"smoothing_accel": -0.1}, "smoothing_accel must be a finite number >= 0"),
    ({"smoothing_accel": float("nan")}, "smoothing_accel must be a finite number >= 0"),
    ({"transfer_frame": "yes"}, "transfer_frame must be true or false"),
])
def test_teach_config_errors_name_the_field(fields, message):
    with pytest.raises(InputError, match=message):
        TeachConfig(**fields)


def test_config_tables_refuse_unknown_tables_and_fields():
    with pytest.raises(InputError, match="unknown config table"):
        TeachConfig.from_tables({"planner": {}})
    with pytest.raises(InputError, match="nope"):
        TeachConfig.from_tables({"gmm": {"nope": 1}})
    with pytest.raises(InputError, match="nope"):
        TeachConfig.from_tables({"teach": {"nope": 1}})
    assert TeachConfig.from_tables({"teach": {"n_relevant": "auto"}}).n_relevant == "auto"


def test_a_missing_hand_frame_is_named(taught):
    model, _ = taught
    with_hand = dataclasses.replace(model, frames=model.frames[:1] + [dataclasses.replace(model.frames[0],
                                                                                         name="hand", kind="hand")])
    image, _, _ = simulate_scene(TASK, SEED, 0)
    observation = Observation(image_observation(image, CONFIG.vision, "scene", with_hands=False).features, [])
    with pytest.raises(FrameNotFoundError, match="hand frame is not found in scene"):
        localise(with_hand, observation)


# --------------------------------------------------------------------------- the commands
@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("pick_place")
    simulate(TASK, out, n_demos=4, n_scenes=1, seed=SEED)
    return out


def test_teach_and_reproduce_commands_end_to_end(folder, tmp_path, capsys):
    model = tmp_path / "model.json"
    assert cli.main(["teach", str(folder), "--model", str(model), "--quiet", "--set", "gmm.n_components=20",
                     "--set", 'teach.hands="off"']) == 0
    out = capsys.readouterr().out
    assert "relevant frames: ['frame" in out and model.exists()
    path_csv = tmp_path / "path.csv"
    assert cli.main(["reproduce", str(model), str(folder / "scene_01.png"), "--out", str(path_csv),
                     "--start", "0.4,0.0,0.3", "--truth", str(folder / "truth_01.csv"),
                     "--frames-out", str(tmp_path / "frames.json")]) == 0
    out = capsys.readouterr().out
    assert "errors against the truth (mm): d_all" in out
    path = load_path_csv(path_csv)
    np.testing.assert_allclose(path[0, 1:4], [0.4, 0.0, 0.3], atol=1e-6)
    assert (tmp_path / "frames.json").exists()


def test_teach_command_refuses_an_unknown_field_and_a_missing_folder(folder, tmp_path, capsys):
    model = str(tmp_path / "model.json")
    assert cli.main(["teach", str(folder), "--model", model, "--set", "gmm.nope=1"]) == 2
    assert "nope" in capsys.readouterr().err
    assert cli.main(["teach", str(tmp_path / "none"), "--model", model]) == 2
    assert cli.main(["teach", str(folder), "--model", model, "--relevant", "two"]) == 2
    assert "--relevant takes a whole number" in capsys.readouterr().err


def test_reproduce_command_names_a_missing_model(folder, tmp_path, capsys):
    assert cli.main(["reproduce", str(tmp_path / "none.json"), str(folder / "scene_01.png"),
                     "--out", str(tmp_path / "p.csv")]) == 2
    assert "model file not found" in capsys.readouterr().err


def test_one_lead_per_moving_part_merges_a_split_part_and_leaves_the_static_frames():
    from tplfd.learn import GroupingConfig
    from tplfd.learn.selection import one_lead_per_moving_part

    rng = np.random.default_rng(0)
    centre = rng.uniform(0.3, 0.6, (5, 2))
    turn = rng.uniform(-1.0, 1.0, 5)
    c, s = np.cos(turn), np.sin(turn)
    offset = np.stack([0.04 * c, 0.04 * s], axis=1)              # a second frame 4 cm along the part
    other = rng.uniform(0.3, 0.6, (5, 2))                         # another moving part
    table = np.tile([[0.5, 0.0]], (5, 1))                         # a static frame
    pos = np.stack([centre, centre + offset, other, table, table + [0.1, 0.0]], axis=1)
    ang = np.stack([turn, turn, rng.uniform(-1, 1, 5), np.zeros(5), np.zeros(5)], axis=1)
    sizes = np.array([10, 30, 20, 50, 40])                        # model sizes: the second frame is richer
    keep = one_lead_per_moving_part(pos, ang, sizes, GroupingConfig())
    assert keep.tolist() == [1, 2, 3, 4]
