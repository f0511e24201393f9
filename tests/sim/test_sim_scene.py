"""The renderer: parts appear where their poses say, through the ideal top view's homography (the
pinhole's geometry: tests/sim/test_sim_pinhole.py)."""

import numpy as np
import pytest
from scipy.ndimage import binary_dilation

from tplfd.sim import TASKS, CellConfig, Task, make_task, render_scene
from tplfd.sim.objects import LID_CONTACT, holder_cell, part, part_texture
from tplfd.sim.scene import label_image

QUIET = CellConfig(projection="top_view", noise_sigma=0.0, light_variation=0.0, shadow_strength=0.0)


def _poses(task: Task, seed: int) -> dict:
    return task.sample_poses(np.random.default_rng(seed), QUIET.table_bounds)


@pytest.mark.parametrize("name", list(TASKS))
def test_part_centroid_maps_back_to_its_pose(name):
    task = make_task(name)
    poses = _poses(task, 11)
    labels = label_image(task, poses, QUIET)
    for index, (item, kind) in enumerate(task.kinds.items()):
        spec = part(kind)
        if spec.shape == "hand":
            continue
        # where the centroid should be: the centroid of the part's outline in its own frame
        _, alpha = part_texture(kind, QUIET.metres_per_pixel)
        rows, cols = np.nonzero(alpha > 0.5)
        h, w = alpha.shape
        local = np.array([(cols.mean() - 0.5 * (w - 1)) * spec.length / w,
                          -(rows.mean() - 0.5 * (h - 1)) * spec.width / h])
        x, y, theta = poses[item]
        c, s = np.cos(theta), np.sin(theta)
        expected = np.array([x, y]) + np.array([[c, -s], [s, c]]) @ local
        v, u = np.nonzero(labels == index)
        xy = QUIET.camera.pixel_to_table(np.array([[u.mean(), v.mean()]]))[0]
        assert np.linalg.norm(xy - expected) < 1e-3, item


def test_part_orientation_and_area_follow_the_pose():
    task = Task("one_book", "a book alone", (make_task("glue").parts[0],), ())
    spec = part("book")
    for theta in (-2.5, -0.4, 0.0, 0.9, 2.0):
        poses = {"book": np.array([0.5, 0.05, theta])}
        v, u = np.nonzero(label_image(task, poses, QUIET) == 0)
        xy = QUIET.camera.pixel_to_table(np.column_stack([u, v]).astype(float))
        area = len(u) * QUIET.metres_per_pixel ** 2
        assert area == pytest.approx(spec.length * spec.width, rel=0.02)
        centred = xy - xy.mean(axis=0)
        _, vectors = np.linalg.eigh(centred.T @ centred)
        major = vectors[:, -1]  # the book's long side, its x axis (up to sign)
        assert abs(abs(major @ [np.cos(theta), np.sin(theta)]) - 1.0) < 1e-3


def test_rendered_pixels_change_exactly_where_the_parts_lie():
    task = make_task("pick_place")
    poses = _poses(task, 4)
    empty = Task("empty", "nothing on the table", (), ())
    image = render_scene(task, poses, np.random.default_rng(0), QUIET).astype(int)
    table = render_scene(empty, {}, np.random.default_rng(0), QUIET).astype(int)
    changed = np.abs(image - table).max(axis=2) > 12
    covered = label_image(task, poses, QUIET) >= 0
    assert changed[covered].mean() > 0.6  # textured parts differ from the wood almost everywhere
    near = binary_dilation(covered, structure=np.ones((3, 3)))  # anti-aliased rims
    assert not changed[~near].any()


def _pixel_bgr(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    u, v = np.round(QUIET.camera.table_to_pixel(np.atleast_2d(xy))).astype(int).T
    return image[v, u].astype(int)


def test_glue_line_runs_on_the_book_spine():
    task = make_task("glue")
    poses = _poses(task, 2)
    image = render_scene(task, poses, np.random.default_rng(0), QUIET)
    line = task.waypoints[2].world(poses)
    along = line[0] + np.linspace(0.05, 0.95, 20)[:, None] * (line[1] - line[0])
    bgr = _pixel_bgr(image, along[:, :2])
    spine = (bgr[:, 0] > bgr[:, 2] + 15) & (bgr[:, 2] < 70)  # dark blue, except where the title is
    assert spine.mean() > 0.6
    u, v = np.round(QUIET.camera.table_to_pixel(along[:, :2])).astype(int).T
    assert np.all(label_image(task, poses, QUIET)[v, u] == 0)  # all on the book


def test_battery_slot_and_lid_contact_are_drawn_where_the_path_works():
    task = make_task("battery_in_holder")
    poses = _poses(task, 5)
    image = render_scene(task, poses, np.random.default_rng(0), QUIET)
    slot = [w for w in task.waypoints if w.precise and w.frame == "holder"][0].world(poses)[0]
    x, y, theta = poses["holder"]
    c, s = np.cos(theta), np.sin(theta)
    expected = np.array([x, y]) + np.array([[c, -s], [s, c]]) @ holder_cell(1, 1)
    np.testing.assert_allclose(slot[:2], expected, atol=1e-9)
    assert np.all(_pixel_bgr(image, slot[:2]) > 140)  # the bright terminal in the middle of a cell

    task = make_task("battery_contact")
    poses = _poses(task, 6)
    image = render_scene(task, poses, np.random.default_rng(0), QUIET)
    circle = task.waypoints[2].world(poses)
    centre = circle[:-1, :2].mean(axis=0)  # the last point closes the circle
    x, y, theta = poses["lid"]
    c, s = np.cos(theta), np.sin(theta)
    np.testing.assert_allclose(centre, np.array([x, y]) + np.array([[c, -s], [s, c]]) @ LID_CONTACT,
                               atol=1e-4)
    tab = centre + 0.006 * np.array([c, s])  # on the metal tab, beside the screw in its middle
    assert np.all(_pixel_bgr(image, tab) > 150)


def test_rendering_is_deterministic_for_a_seed_and_varies_between_seeds():
    task = make_task("handover")
    poses = _poses(task, 1)
    a = render_scene(task, poses, np.random.default_rng(3))
    b = render_scene(task, poses, np.random.default_rng(3))
    c = render_scene(task, poses, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (720, 960, 3) and a.dtype == np.uint8
    assert np.abs(a.astype(int) - c).mean() > 1.0  # light, noise and the hand's fingers differ


def test_cell_config_is_validated_and_camera_covers_the_table():
    bounds = CellConfig().table_bounds
    assert bounds[0, 0] < 0.25 and bounds[0, 1] >= 0.75 - 1e-9
    assert bounds[1, 0] <= -0.35 + 1e-3 and bounds[1, 1] >= 0.35 - 1e-9
    with pytest.raises(ValueError, match="noise_sigma"):
        CellConfig(noise_sigma=-1)
    with pytest.raises(ValueError, match="image_size"):
        CellConfig(image_size=(10, 10))


def test_missing_pose_is_named():
    task = make_task("pick_place")
    poses = _poses(task, 0)
    del poses["box"]
    with pytest.raises(ValueError, match="box"):
        render_scene(task, poses, np.random.default_rng(0))


def test_battery_holder_is_locally_symmetric_and_the_bolt_has_few_features():
    import cv2

    texture, _ = part_texture("battery_holder", QUIET.metres_per_pixel)
    h, w = texture.shape[:2]
    body = texture[:, : int(0.65 * w)].astype(int)  # the cells, away from the sticker and the tab
    mirrored = texture[::-1, : int(0.65 * w)].astype(int)  # mirrored across the holder's x axis
    assert np.mean(np.abs(body - mirrored).max(axis=2) < 40) > 0.85
    whole = np.abs(texture.astype(int) - texture[::-1, ::-1]).max(axis=2)
    assert np.mean(whole > 40) > 0.02  # the tab and the sticker tell its ends apart

    sift = cv2.SIFT_create()
    counts = {}
    for name, item in [("bolt", "bolt"), ("glue", "book"), ("battery_in_holder", "holder")]:
        task = make_task(name)
        poses = _poses(task, 3)
        image = render_scene(task, poses, np.random.default_rng(0))
        uv = np.round([k.pt for k in sift.detect(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))]).astype(int)
        labels = label_image(task, poses)[uv[:, 1], uv[:, 0]]
        counts[item] = int(np.sum(labels == task.part_names.index(item)))
    assert 3 <= counts["bolt"] < 50
    assert counts["book"] > 200 and counts["holder"] > 100


@pytest.mark.parametrize("projection", ["top_view", "pinhole"])
def test_the_hands_drawn_are_reported_with_their_boxes(projection):
    """render_scene(hand_boxes=...) gets the box of each hand it draws (the hand detector's ground
    truth): one for the hand-over, centred on the hand's pose seen at its height; the image is the
    same with or without the list, and a scene without a hand adds none."""
    cell = CellConfig(projection=projection, noise_sigma=0.0, light_variation=0.0, scene_light=0.0)
    task = make_task("handover")
    poses = task.sample_poses(np.random.default_rng(5), cell.table_bounds)
    boxes = []
    image = render_scene(task, poses, np.random.default_rng(0), cell, hand_boxes=boxes)
    assert len(boxes) == 1
    u0, v0, u1, v1 = boxes[0]
    centre = cell.camera.pixel_to_table(np.array([[(u0 + u1) / 2, (v0 + v1) / 2]]), part("hand").height)[0]
    assert np.linalg.norm(centre - poses["hand"][:2]) < 0.002      # draw_hand centres the box there
    np.testing.assert_array_equal(image, render_scene(task, poses, np.random.default_rng(0), cell))
    other = make_task("pick_place")
    render_scene(other, _poses(other, 1), np.random.default_rng(0), cell, hand_boxes=boxes)
    assert len(boxes) == 1
