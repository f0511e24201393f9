"""Outline frames of plain parts: the table learnt, regions matched, poses sub-pixel, bad scenes named."""

import dataclasses
import json

import numpy as np
import pytest
from scipy.ndimage import binary_dilation

from tplfd.bench.outline import RIGID, frames_on_parts
from tplfd.errors import FrameNotFoundError, InputError
from tplfd.evaluate import frame_parts
from tplfd.sim import CellConfig, Task, make_task, render_scene, simulate_demos, simulate_scene
from tplfd.sim.objects import part
from tplfd.vision.edge_fit import fit_outline
from tplfd.vision.faces import split_faces
from tplfd.vision.outline import CARRIED, OutlineModel, locate_outline, outline_frames, see
from tplfd.vision.table_look import foreground, learn_table
from tplfd.sim.scene import label_image

PLAIN = CellConfig(look="plain", projection="top_view")   # plain parts through the pinhole: issue 9, under way


@pytest.fixture(scope="module")
def plain_pick_place():
    camera, images, _, poses = simulate_demos("pick_place", 5, 0, PLAIN)
    return camera, images, poses, outline_frames(images, camera)


def _part_of(model: OutlineModel, demo_poses: list[dict]):
    """The scene item a model rides on, its offset in that item's frame and its angle offset."""
    best = None
    for name in demo_poses[0]:
        truth = np.array([d[name] for d in demo_poses])
        d = model.demo_poses[:, :2] - truth[:, :2]
        c, s = np.cos(truth[:, 2]), np.sin(truth[:, 2])
        local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
        spread = np.linalg.norm(local - local.mean(axis=0), axis=1).max()
        if best is None or spread < best[1]:
            turn = np.angle(np.exp(1j * (model.demo_poses[:, 2] - truth[:, 2])))
            best = (name, spread, local.mean(axis=0), turn)
    return best


def _angle_gap(a: float, b: float, period: float) -> float:
    if period == 0:
        return 0.0
    return abs((a - b + period / 2) % period - period / 2)


def test_the_table_is_learnt_where_parts_covered_it_in_most_demonstrations(plain_pick_place):
    camera, images, poses, _ = plain_pick_place
    table = learn_table(images)
    empty = Task("empty", "nothing on the table", (), ())
    bare = render_scene(empty, {}, np.random.default_rng(0), PLAIN).astype(float)
    task = make_task("pick_place")
    covered = np.stack([label_image(task, p, PLAIN) >= 0 for p in poses]).sum(axis=0)
    most = covered >= 3
    assert most.sum() > 500                                   # the box lay here in 3 of 5 demonstrations
    ratio = np.log1p(table[most]) - np.log1p(bare[most])
    assert np.median(np.abs(ratio - np.median(ratio))) < 0.05
    image, _, scene = simulate_scene("pick_place", 0, 1, PLAIN)
    truth = label_image(task, scene, PLAIN) >= 0
    fg = foreground(image, table)
    assert (fg & truth).sum() > 0.97 * truth.sum()
    near = binary_dilation(truth, iterations=3)              # the parts' soft edges
    assert (fg & ~near).sum() < 0.03 * truth.sum()               # a few small stray regions


def test_outline_frames_ride_on_the_parts_with_their_symmetry(plain_pick_place):
    _, _, poses, frames = plain_pick_place
    found = {}
    for model in frames.models:
        name, spread, _, turn = _part_of(model, poses)
        assert spread < 0.5e-3, (model.name, name)            # fixed on its part within 0.5 mm
        assert all(_angle_gap(t, turn[0], model.period) < np.radians(0.5) for t in turn), model.name
        found[name] = model
    assert {"cube", "box"} <= set(found)
    assert found["cube"].period == pytest.approx(np.pi / 2) and found["box"].period == pytest.approx(np.pi)
    assert found["clutter_tape"].period == 0 and not found["clutter_tape"].oriented
    assert frames.pos.shape == (5, len(frames), 2) and frames.oriented.tolist() == [m.oriented for m in frames.models]


def test_parts_are_located_in_new_scenes_within_half_a_millimetre(plain_pick_place):
    camera, _, poses, frames = plain_pick_place
    for k in range(2):
        image, _, scene = simulate_scene("pick_place", 0, k, PLAIN)
        seen = see(image, frames.models[0].table, camera)
        for model in frames.models:
            name = _part_of(model, poses)[0]
            _assert_located(model, seen, camera, poses, scene[name], (k, name))
            assert locate_outline(model, seen, camera)[2] > 0.6 * len(model)


def _assert_located(model, seen, camera, demo_poses, placed, what) -> None:
    """``model`` is located in ``seen`` within 0.5 mm / 0.5 deg of where the demonstrations put it on its
    part, placed at ``placed`` (x, y, theta)."""
    _, _, offset, turn = _part_of(model, demo_poses)
    pos, ang, _ = locate_outline(model, seen, camera)
    x, y, theta = placed
    expected = np.array([x, y]) + np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]) @ offset
    assert np.linalg.norm(pos - expected) < 0.5e-3, what
    assert _angle_gap(ang, theta + turn[0], model.period) < np.radians(0.5), what


def test_a_missing_or_ambiguous_part_is_named(plain_pick_place):
    camera, _, poses, frames = plain_pick_place
    cube = next(m for m in frames.models if _part_of(m, poses)[0] == "cube")
    task = make_task("pick_place")
    _, _, scene = simulate_scene("pick_place", 0, 0, PLAIN)
    without = Task("no_cube", "the cube is gone", task.parts[1:], (), task.clutter)
    image = render_scene(without, scene, np.random.default_rng(1), PLAIN)
    with pytest.raises(FrameNotFoundError, match=f"{cube.name} not found: no region of its size"):
        locate_outline(cube, see(image, cube.table, camera), camera)
    twins = Task("twins", "two cubes", (task.parts[0], dataclasses.replace(task.parts[0], name="cube_2")), ())
    two = {"cube": np.array([0.36, -0.1, 0.3]), "cube_2": np.array([0.42, 0.15, -0.2])}
    image = render_scene(twins, two, np.random.default_rng(1), PLAIN)
    with pytest.raises(FrameNotFoundError, match=f"{cube.name} is ambiguous: two regions"):
        locate_outline(cube, see(image, cube.table, camera), camera)
    touching = {"cube": np.array([0.40, 0.0, 0.0]), "cube_2": np.array([0.40, 0.044, 0.0])}
    image = render_scene(twins, touching, np.random.default_rng(1), PLAIN)
    with pytest.raises(FrameNotFoundError, match=f"{cube.name} is ambiguous: it touches a part of its colour"):
        locate_outline(cube, see(image, cube.table, camera), camera)          # two cubes side by side fit alike


def test_outline_model_round_trips_and_rejects_malformed_data(plain_pick_place):
    camera, images, _, frames = plain_pick_place
    model = frames.models[0]
    back = OutlineModel.from_dict(json.loads(json.dumps(model.to_dict())), "m.json")
    np.testing.assert_array_equal(back.table, model.table)
    np.testing.assert_allclose(back.outline, model.outline)
    walled = dataclasses.replace(model, textured=True, walls=0.012)
    assert OutlineModel.from_dict(json.loads(json.dumps(walled.to_dict()))).walls == 0.012
    image, _, _ = simulate_scene("pick_place", 0, 0, PLAIN)
    seen = see(image, back.table, camera)
    np.testing.assert_allclose(locate_outline(back, seen, camera)[0], locate_outline(model, seen, camera)[0])
    data = model.to_dict()
    del data["outline"]
    with pytest.raises(InputError, match="m.json: outline model lacks"):
        OutlineModel.from_dict(data, "m.json")
    with pytest.raises(InputError, match="does not match the table look"):
        see(image[:100], model.table, camera)


# Through the pinhole: parts with height and side walls (issue 9)

PINHOLE = CellConfig(look="plain", projection="pinhole")


def _face_scene(wall_shade: float, wall_rows: int = 6):
    """A green top face with a side wall below it (``wall_shade`` x its colour, ``wall_rows`` tall) and a
    red part touching both, at the table's light: (40, 60, 3) image and its region's mask."""
    lit = np.full((40, 60, 3), (150.0, 180.0, 200.0), np.float32)           # the table at its light
    lit[5:25, 5:30] = (40, 120, 110)                                        # a green top face ...
    lit[25:25 + wall_rows, 5:30] = np.multiply((40, 120, 110), wall_shade)  # ... its side wall below
    lit[10:30, 30:50] = (60, 60, 200)                                       # a red part touching it
    return lit, (lit != (150, 180, 200)).any(axis=2)


def test_a_region_is_split_into_its_faces_and_a_side_wall_is_dropped():
    lit, mask = _face_scene(0.55)
    below = lambda uv: np.array([0.0, 4.0])       # noqa: E731  a point 5 cm up sinks 4 px down the image
    faces = split_faces(lit, mask, 20, down=below)
    assert len(faces) == 2
    assert len(split_faces(lit, mask, 20)) == 3                          # a camera that sees no walls
    assert len(split_faces(lit, mask, 20, down=lambda uv: np.array([0.0, -4.0]))) == 3   # above: a darker part
    top, red = sorted(faces, key=lambda f: np.flatnonzero(f.any(axis=0))[0])
    assert top[5:25, 5:30].all() and not top[26:].any() and not top[:, 31:].any()
    assert red[10:30, 31:50].all() and not red[:, :29].any()
    textured = np.random.default_rng(0).uniform(0, 255, (30, 30, 3)).astype(np.float32)
    whole = np.ones((30, 30), bool)
    assert len(split_faces(textured, whole, 20)) == 1 and split_faces(textured, whole, 20)[0].all()


def test_a_wall_is_told_by_where_it_lies_not_by_its_light():
    below = lambda uv: np.array([0.0, 4.0])       # noqa: E731  walls up to 8 px (10 cm) below their top
    lit, mask = _face_scene(1.6)                   # a lamp from the side: the wall brighter than its top
    faces = split_faces(lit, mask, 20, down=below)
    assert len(faces) == 2 and not any(f[27:31, 5:30].any() for f in faces)
    assert any(f[5:25, 5:30].all() and not f[25:].any() for f in faces)     # the top face is kept, alone
    lit, mask = _face_scene(0.55, wall_rows=14)    # a darker part 14 px tall: beyond any wall's reach
    assert len(split_faces(lit, mask, 20, down=below)) == 3


@pytest.fixture(scope="module")
def pinhole_pick_place():
    camera, images, _, poses = simulate_demos("pick_place", 5, 0, PINHOLE)
    frames = outline_frames(images, camera)
    kinds = make_task("pick_place").kinds
    parts = {_part_of(m, poses)[0]: m for m in frames.models}
    return camera, poses, {name: (m, part(kinds[name])) for name, m in parts.items() if name in ("cube", "box")}


def test_through_a_pinhole_the_outline_is_the_top_face_not_its_walls(pinhole_pick_place):
    camera, poses, parts = pinhole_pick_place
    for name, (model, spec) in parts.items():
        corners = spec.corners(poses[0][name])                                # the top face, on its plane
        top = np.column_stack([corners, np.full(len(corners), camera.table_z + spec.height)])
        seen = camera.pixel_to_table(camera.point_to_pixel(top))              # where its rays meet the table
        assert _polygon_area(model.outline) == pytest.approx(_polygon_area(seen), rel=0.02), name
        assert model.area < _polygon_area(seen), name      # the region too (its walls would add 10-25 %)


def _polygon_area(points: np.ndarray) -> float:
    x, y = points.T
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_through_a_pinhole_parts_are_located_on_their_top_face_even_when_touching(pinhole_pick_place):
    camera, poses, parts = pinhole_pick_place
    lifted = {name: model.lifted(camera, spec.height) for name, (model, spec) in parts.items()}
    task = make_task("pick_place")
    _, _, scene = simulate_scene("pick_place", 0, 0, PINHOLE)
    box, cube = part("box"), part("cube")
    touching = {**scene, "box": np.array([0.55, 0.0, 0.0]),
                "cube": np.array([0.55, -(box.width + cube.width) / 2 - 0.0005, 0.0])}   # against its wall
    for k, placed in enumerate([scene, touching]):
        image = render_scene(task, placed, np.random.default_rng(3), PINHOLE)
        seen = see(image, lifted["box"].table, camera)
        for name, model in lifted.items():
            assert _part_of(model, poses)[1] < 0.5e-3, name          # rigid with the part on its top face
            _assert_located(model, seen, camera, poses, placed[name], (k, name))
    twins = Task("twins", "two cubes", (task.parts[0], dataclasses.replace(task.parts[0], name="cube_2")), ())
    side_by_side = {"cube": np.array([0.40, 0.0, 0.0]), "cube_2": np.array([0.40, 0.044, 0.0])}  # one colour
    image = render_scene(twins, side_by_side, np.random.default_rng(1), PINHOLE)
    with pytest.raises(FrameNotFoundError, match=r"ambiguous: it touches a part of its colour and its outline fits "
                                                 r"that region at \(0\.40\d, 0\.0[04]\d\) and \(0\.40\d, 0\.0[04]\d\) m"):
        locate_outline(lifted["cube"], see(image, lifted["cube"].table, camera), camera)
    with pytest.raises(InputError, match="already on the plane"):
        lifted["box"].lifted(camera, 0.01)


def test_the_bench_finds_the_frames_on_the_parts_through_a_pinhole(pinhole_pick_place):
    # tplfd bench vision's plain table: on the table plane a part with height is seen magnified about
    # the nadir, so its frame moves on it by millimetres between demonstrations (before: 0/2 parts).
    camera, poses, parts = pinhole_pick_place
    models = [model for model, _ in parts.values()]
    on_part = frames_on_parts("pick_place", models, poses, camera)
    assert set(on_part) == {"box", "cube"}
    assert all(model.height == part(make_task("pick_place").kinds[name]).height
               for name, (model, _, _) in on_part.items())
    assert all(_part_of(model, poses)[1] > RIGID for model in models)      # on the table plane


def test_walls_lit_brighter_than_their_top_by_a_side_lamp_are_dropped(pinhole_pick_place):
    camera, _, parts = pinhole_pick_place
    task = make_task("pick_place")
    _, _, scene = simulate_scene("pick_place", 0, 1, PINHOLE)
    lit = dataclasses.replace(PINHOLE, side_light=1.0, side_light_azimuth_deg=200.0)   # the walls seen face it
    image = render_scene(task, scene, np.random.default_rng(3), lit)
    labels = label_image(task, scene, lit)
    seen = see(image, parts["box"][0].table, camera)
    on = {}
    for shape in seen.shapes:
        u, v = np.round(shape.region.pixels() * 4 + 1.5).astype(int).T
        values, counts = np.unique(labels[v, u], return_counts=True)
        on.setdefault(task.part_names[values[np.argmax(counts)]], []).append(shape)
    for name, (_, spec) in parts.items():
        assert len(on[name]) == 1, name                                   # its top face, no wall beside it
        corners = spec.corners(scene[name])
        top = np.column_stack([corners, np.full(len(corners), camera.table_z + spec.height)])
        face = _polygon_area(camera.pixel_to_table(camera.point_to_pixel(top)))
        assert on[name][0].area == pytest.approx(face, rel=0.03), name


def test_a_textured_part_the_keypoints_miss_gets_an_outline_frame_with_its_heavier_end():
    # The bolt through the default pinhole, the light changing between demonstrations: its thread
    # repeats, so few of its keypoints are matched in every demonstration; its outline (a hex head on a
    # thinner shaft: a faint skew in each image) carries it, the head's side known in every one, and
    # its edge is fitted where its walls (of its hue) meet the table where they face the camera.
    camera, images, _, poses = simulate_demos("bolt", 5, 1, CellConfig())
    bolt = part("bolt")
    truth = np.array([p["bolt"] for p in poses])
    frames = outline_frames(images, camera)
    on_bolt = [m.lifted(camera, bolt.height) for m in frames.models
               if np.linalg.norm(m.demo_poses[:, :2] - truth[:, :2], axis=1).max() < 0.02]
    assert len(on_bolt) == 1 and on_bolt[0].period == pytest.approx(2 * np.pi)
    model = on_bolt[0]
    assert 0.5 * bolt.height < model.walls < 1.2 * bolt.height  # its walls' foot seen beyond its outline
    _, spread, offset, turn = _part_of(model, poses)
    assert spread < 0.6e-3                                      # without the walls modelled: 1.4 mm
    assert np.abs(np.angle(np.exp(1j * (turn - turn[0])))).max() < np.radians(5)    # never a half turn off
    for k in range(3):                                          # without the walls: 0.3, 0.7, 1.0 mm off
        image, _, scene = simulate_scene("bolt", 1, k, CellConfig())
        seen = see(image, model.table, camera)
        pos, _, _ = locate_outline(model, seen, camera)
        x, y, theta = scene["bolt"]
        expected = np.array([x, y]) + np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]) @ offset
        assert np.linalg.norm(pos - expected) < 0.3e-3, k
    shape = min(seen.shapes, key=model.cost)                    # a fit slid 8 mm along the bolt holds it worse
    on = fit_outline(seen.lit, shape.colour, model.outline, np.r_[shape.centre, shape.angle(model.period)], camera,
                     chroma=True, walls=model.walls)
    slid = fit_outline(seen.lit, shape.colour, model.outline, on.pose + [0.008 * np.cos(on.pose[2]),
                       0.008 * np.sin(on.pose[2]), 0.0], camera, chroma=True, walls=model.walls)
    assert on.held > 0.1 and slid.held < 0.25 * on.held
    carried = [camera.table_to_pixel(np.repeat(t[None, :2], CARRIED, axis=0), camera.table_z + bolt.height) for t in truth]
    kept = outline_frames(images, camera, carried)               # keypoints on the bolt: no outline frame
    assert not any(np.linalg.norm(m.demo_poses[:, :2] - truth[:, :2], axis=1).max() < 0.02 for m in kept.models)


def test_a_plain_bolt_is_held_along_its_axis_by_its_ends_through_a_pinhole():
    # The plain bolt, seed 5, default pinhole: its region's centre lies up to 4.4 px off the frame
    # along the bolt's axis (its walls, in the region or not as its place shows them), beyond what a
    # fit from one start reaches; before, scenes 0 and 2 were refused (the ends unseen: 3 % across).
    camera, images, _, poses = simulate_demos("bolt", 5, 5, PINHOLE)
    bolt = part("bolt")
    on_bolt = [m for m in outline_frames(images, camera).models if _part_of(m, poses)[0] == "bolt"]
    assert len(on_bolt) == 1 and not on_bolt[0].textured
    model = on_bolt[0].lifted(camera, bolt.height)
    assert _part_of(model, poses)[1] < 0.5e-3                    # rigid with the bolt on its top face
    for k in (0, 2):
        image, _, scene = simulate_scene("bolt", 5, k, PINHOLE)
        _assert_located(model, see(image, model.table, camera), camera, poses, scene["bolt"], k)


def test_a_plain_bolt_s_frame_is_never_a_half_turn_off_in_a_demonstration():
    # Seed 1, default pinhole: the region's skew, which tells the head's end, was 0.007 in the fourth
    # demonstration (the bolt's walls in its region), and its frame was a half turn off there (2.5 mm
    # off the bolt at its true height); the moved template tells the ends apart.
    camera, images, _, poses = simulate_demos("bolt", 5, 1, PINHOLE)
    model = next(m for m in outline_frames(images, camera).models if _part_of(m, poses)[0] == "bolt")
    _, spread, _, turn = _part_of(model.lifted(camera, part("bolt").height), poses)
    assert np.abs(np.angle(np.exp(1j * (turn - turn[0])))).max() < np.radians(5)
    assert spread < 0.5e-3


def test_a_box_heavier_at_one_end_only_by_its_walls_keeps_one_turn_over_the_demonstrations():
    # sort_boards seed 3, textured, default pinhole: each box's region holds its walls at one end
    # (skew 0.3: "heavier-ended"), but its moved outline is within 1.1 px of its half turn; the
    # half-turn refit took the half turn by one outline point of 240 in 2 of 5 demonstrations, the
    # frame 11 mm apart in the box's coordinates: on no part (tplfd.evaluate.frame_parts: '?').
    camera, images, _, poses = simulate_demos("sort_boards", 5, 3, CellConfig())
    kinds = make_task("sort_boards").kinds
    boxes = [m.lifted(camera, part(kinds["green_box"]).height)
             for m in outline_frames(images, camera).models if m.length > 0.1]
    footprints = {name: (part(kind).length, part(kind).width) for name, kind in kinds.items()}
    on = frame_parts(np.stack([m.demo_poses[:, :2] for m in boxes], axis=1), poses, footprints)
    assert sorted(on) == ["green_box", "red_box"]
    assert all(_part_of(m, poses)[1] < 1e-3 for m in boxes)


@pytest.fixture(scope="module")
def pinhole_boards():
    """sort_boards' two boards (one grey, two sizes) as outline models on their top faces."""
    camera, images, _, poses = simulate_demos("sort_boards", 5, 0, PINHOLE)
    kinds = make_task("sort_boards").kinds
    models = {_part_of(m, poses)[0]: m for m in outline_frames(images, camera).models}
    return camera, poses, {name: models[name].lifted(camera, part(kinds[name]).height)
                           for name in ("board_small", "board_large")}


def test_touching_parts_of_one_colour_are_separated_by_their_outlines(pinhole_boards):
    camera, poses, boards = pinhole_boards
    task = make_task("sort_boards")
    _, _, scene = simulate_scene("sort_boards", 0, 0, PINHOLE)
    large, small = part("board_large"), part("board_small")
    against_side = {"board_large": np.array([0.40, 0.0, 0.0]),       # the small one's end on the large one's side
                    "board_small": np.array([0.40, (large.width + small.length) / 2 + 3e-4, np.pi / 2])}
    along = (large.length + small.length) / 2 + 3e-4                  # end to end, turned 0.3 rad
    end_to_end = {"board_large": np.array([0.40, 0.0, 0.3]),
                  "board_small": np.array([0.40 + along * np.cos(0.3), along * np.sin(0.3), 0.3])}
    for k, touching in enumerate([against_side, end_to_end]):
        placed = {**scene, **touching}
        seen = see(render_scene(task, placed, np.random.default_rng(1), PINHOLE), boards["board_small"].table, camera)
        assert min(boards["board_small"].cost(s) for s in seen.shapes) > 3.0, k     # one region: no board's size
        for name, model in boards.items():
            _assert_located(model, seen, camera, poses, placed[name], (k, name))
