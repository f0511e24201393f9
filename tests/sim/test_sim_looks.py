"""The simulator's looks: plain parts of one matte colour, mixed, tables, light between scenes."""

import numpy as np
import pytest

from tplfd import cli
from tplfd.demos import load_demo_folder
from tplfd.errors import InputError
from tplfd.sim import CellConfig, make_task, render_scene, simulate_scene
from tplfd.sim.looks import PLAIN_COLOURS, is_plain
from tplfd.sim.objects import PARTS
from tplfd.sim.scene import label_image

QUIET = dict(noise_sigma=0.0, light_variation=0.0, shadow_strength=0.0, scene_light=0.0)


def _part_pixels(task_name: str, look: str, seed: int = 3, projection: str = "pinhole"):
    cell = CellConfig(look=look, projection=projection, **QUIET)
    task = make_task(task_name)
    poses = task.sample_poses(np.random.default_rng(seed), cell.table_bounds)
    image = render_scene(task, poses, np.random.default_rng(0), cell)
    labels = label_image(task, poses, cell)
    return task, image, labels


def _inner(labels: np.ndarray, index: int) -> np.ndarray:
    from scipy.ndimage import binary_erosion

    return binary_erosion(labels == index, iterations=3)


def test_plain_parts_are_one_matte_colour_and_the_two_boards_alike():
    # the top view: through the pinhole the tall parts' labels hold their shaded side walls too
    task, image, labels = _part_pixels("sort_boards", "plain", projection="top_view")
    colours = {}
    for index, (name, kind) in enumerate(task.kinds.items()):
        pixels = image[_inner(labels, index)].astype(float)
        assert len(pixels) > 50, name
        # one colour with a light gradient: every channel within 15 % of the part's palette colour
        np.testing.assert_allclose(np.median(pixels, axis=0), PLAIN_COLOURS[kind], rtol=0.15, atol=8, err_msg=name)
        assert np.percentile(np.abs(pixels - np.median(pixels, axis=0)), 95) < 0.15 * max(PLAIN_COLOURS[kind]), name
        colours[name] = np.median(pixels, axis=0)
    assert np.linalg.norm(colours["board_large"] - colours["board_small"]) < 15       # two grey boards
    assert np.linalg.norm(colours["green_box"] - colours["red_box"]) > 100


def test_textured_parts_keep_their_print_and_mixed_has_both():
    task, textured, labels = _part_pixels("sort_boards", "textured")
    _, plain, _ = _part_pixels("sort_boards", "plain")
    _, mixed, _ = _part_pixels("sort_boards", "mixed")
    board = list(task.kinds).index("board_large")
    inner = _inner(labels, board)
    assert textured[inner].astype(float).std(axis=0).max() > 2 * plain[inner].astype(float).std(axis=0).max()
    kinds = [PARTS[k] for k in task.kinds.values()]
    flags = [is_plain(kind, spec.seed, "mixed") for kind, spec in zip(task.kinds.values(), kinds)]
    assert any(flags) and not all(flags)
    for index, flag in enumerate(flags):
        inner = _inner(labels, index)
        np.testing.assert_array_equal(mixed[inner], (plain if flag else textured)[inner])


def test_every_look_and_table_draws_the_same_scene():
    (a, truth_a, poses_a), (b, truth_b, poses_b) = (
        simulate_scene("pick_place", 1, 0, CellConfig(look=look, table=table))
        for look, table in (("textured", "wood"), ("plain", "stone")))
    np.testing.assert_array_equal(truth_a, truth_b)
    assert poses_a.keys() == poses_b.keys() and all(np.array_equal(poses_a[k], poses_b[k]) for k in poses_a)
    assert np.abs(b.astype(float) - a).mean() > 20


def test_light_changes_between_scenes():
    cell = CellConfig(look="plain", light_variation=0.0, noise_sigma=0.0)
    still = CellConfig(look="plain", light_variation=0.0, noise_sigma=0.0, scene_light=0.0)
    means = [simulate_scene("glue", 0, k, cell)[0].reshape(-1, 3).mean(axis=0) for k in range(3)]
    flat = [simulate_scene("glue", 0, k, still)[0].reshape(-1, 3).mean(axis=0) for k in range(3)]
    ratio = np.array(means) / np.array(flat)                  # the same scenes, only the light differs
    assert np.ptp(ratio.mean(axis=1)) > 0.02                  # brightness
    assert np.ptp(ratio[:, 2] / ratio[:, 0]) > 0.01           # colour temperature


def test_looks_are_validated():
    with pytest.raises(InputError, match="look must be one of"):
        CellConfig(look="shiny")
    with pytest.raises(InputError, match="table must be one of"):
        CellConfig(table="glass")
    with pytest.raises(InputError, match="scene_light"):
        CellConfig(scene_light=0.9)


def test_sim_command_takes_look_and_table(tmp_path, capsys):
    args = ["sim", "bolt", "--demos", "1", "--scenes", "0", "--look", "plain"]
    assert cli.main(args + ["--out", str(tmp_path / "brick"), "--table", "brick"]) == 0
    assert cli.main(args + ["--out", str(tmp_path / "wood")]) == 0
    brick, wood = (load_demo_folder(tmp_path / name).images[0].astype(float) for name in ("brick", "wood"))
    assert np.abs(brick - wood).mean() > 20
    same = wood == brick
    assert same.all(axis=2).mean() < 0.2
    with pytest.raises(SystemExit):
        cli.main(["sim", "bolt", "--out", str(tmp_path / "x"), "--look", "glossy"])
    assert "invalid choice" in capsys.readouterr().err
