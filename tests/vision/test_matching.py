"""Matching across all demonstrations (section 3.3) and candidate frames on the table."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import BOOK, CUP, inside, texture_coords, true_group
from synthetic import CAMERA, Placement, render
from tplfd.errors import InputError
from tplfd.vision import (VisionConfig, candidate_frames, detect_features, match_across, match_pair,
                          top_view_camera)
from tplfd.vision.matching import descriptor_distances, geometric_check

CONFIG = VisionConfig()
BOOK_PART, CUP_PART, SMALL_PART, SYM = range(4)


@pytest.fixture(scope="module")
def demo_features(demo_set):
    return [detect_features(image, CONFIG, f"demo_{m + 1:02d}.png") for m, image in enumerate(demo_set.images)]


def test_tracks_join_the_same_point_of_rotated_and_shifted_parts(demo_set, demo_features):
    tracks = match_across(demo_features, CONFIG)
    assert tracks.shape[1] == 5 and len(tracks) >= 40
    assert len(np.unique(tracks[:, 0])) == len(tracks)
    for part in range(4):
        placements = [p[part] for p in demo_set.placements]
        on_part = inside(placements[0], demo_features[0].uv[tracks[:, 0]])
        right = np.zeros(len(tracks), dtype=bool)
        right[true_group(placements, demo_features, tracks)] = True
        if part != SYM:                     # the parts moved and turned; every track follows its point
            assert on_part.sum() >= 5 and np.all(right[on_part]), part
        else:                               # a half-turn symmetric part: a track may hop to the twin point
            coords = np.stack([texture_coords(placements[m], f.uv[tracks[on_part, m]])
                               for m, f in enumerate(demo_features)])
            same = np.linalg.norm(coords - coords[:1], axis=-1) < 2.0
            twin = np.linalg.norm(coords + coords[:1], axis=-1) < 2.0
            assert np.all(same | twin) and right[on_part].mean() > 0.5


def test_geometric_check_rejects_matches_no_motion_explains(demo_features):
    """Wrong matches (random pairs, as the ratio test lets through on repetitive texture) are rejected;
    matches that move with a part are kept."""
    a, b = demo_features[0], demo_features[2]
    ia, ib = match_pair(a, b, CONFIG)
    rng = np.random.default_rng(4)
    wrong_a, wrong_b = rng.integers(0, len(a), 60), rng.integers(0, len(b), 60)
    keep = geometric_check(a, b, np.r_[ia, wrong_a], np.r_[ib, wrong_b], CONFIG)
    assert keep[:len(ia)].mean() > 0.9
    assert keep[len(ia):].sum() <= 1


def test_nothing_matched_is_an_input_error_naming_the_image():
    book = detect_features(render([Placement(BOOK, (200.0, 200.0), 0.0)], seed=1), CONFIG, "demo_01.png")
    cup = detect_features(render([Placement(CUP, (400.0, 300.0), 1.0)], seed=2), CONFIG, "demo_02.png")
    with pytest.raises(InputError, match="no feature of demo_01.png is matched in demo_02.png"):
        match_across([book, cup], CONFIG)


def test_matching_needs_two_images_of_one_detector(demo_features, demo_set):
    with pytest.raises(InputError, match="at least 2"):
        match_across(demo_features[:1], CONFIG)
    orb = detect_features(demo_set.images[1], VisionConfig(detector="orb"), "demo_02.png")
    with pytest.raises(InputError, match="different kinds"):
        match_across([demo_features[0], orb], CONFIG)


def test_descriptor_distances_are_exhaustive_l2_and_hamming():
    rng = np.random.default_rng(0)
    a, b = rng.random((5, 16)).astype(np.float32), rng.random((7, 16)).astype(np.float32)
    expected = np.linalg.norm(a[:, None] - b[None], axis=-1)
    np.testing.assert_allclose(descriptor_distances(a, b), expected, atol=1e-5)
    bits_a, bits_b = rng.integers(0, 256, (4, 8), dtype=np.uint8), rng.integers(0, 256, (3, 8), dtype=np.uint8)
    hamming = np.unpackbits(bits_a[:, None] ^ bits_b[None], axis=-1).sum(-1)
    np.testing.assert_array_equal(descriptor_distances(bits_a, bits_b), hamming)


def test_candidate_frames_follow_the_parts_on_the_table(demo_set, demo_features):
    tracks = match_across(demo_features, CONFIG)
    frames = candidate_frames(demo_features, tracks, CAMERA)
    p = len(tracks)
    assert frames.pos.shape == (5, p, 2) and frames.ang.shape == (5, p) and frames.conf.shape == (p,)
    assert frames.oriented.all() and frames.descriptors.shape == (p, 128)
    book = true_group([d[0] for d in demo_set.placements], demo_features, tracks)
    for m in range(5):
        # positions: the pixel -> table homography of the camera
        np.testing.assert_allclose(frames.pos[m, book], CAMERA.pixel_to_table(demo_features[m].uv[tracks[book, m]]))
        # orientations: a frame turns on the table as its part does (mirrored axes included)
        _, part_angle = demo_set.placements[m][0].pose_on_table()
        _, part_angle_0 = demo_set.placements[0][0].pose_on_table()
        turn = np.angle(np.exp(1j * (frames.ang[m, book] - frames.ang[0, book] - (part_angle - part_angle_0))))
        assert np.median(np.abs(turn)) < np.radians(3.0)


def test_swapped_mirrored_camera_maps_orientation_consistently():
    """Image u along table -y and v along -x: an image rotation is the opposite table rotation,
    and the direction between two pixels maps to the direction between their table points."""
    camera = top_view_camera((0.8, 0.3), 0.001)
    uv = np.array([[100.0, 50.0], [130.0, 90.0]])
    xy = camera.pixel_to_table(uv)
    np.testing.assert_allclose(xy[0], [0.8 - 0.05, 0.3 - 0.1])
    np.testing.assert_allclose(camera.table_to_pixel(xy), uv)
    image_dir = np.arctan2(*(uv[1] - uv[0])[::-1])
    table_dir = np.arctan2(*(xy[1] - xy[0])[::-1])
    np.testing.assert_allclose(camera.angle_to_table(uv[:1], np.array([image_dir])), [table_dir], atol=1e-6)
    turned = camera.angle_to_table(uv[:1], np.array([image_dir + 0.3]))
    np.testing.assert_allclose(np.angle(np.exp(1j * (turned - table_dir))), [-0.3], atol=1e-6)
    np.testing.assert_allclose(camera.angle_to_image(xy[:1], turned), [image_dir + 0.3], atol=1e-6)


def test_tracks_shape_is_checked(demo_features):
    with pytest.raises(InputError, match="tracks must have shape"):
        candidate_frames(demo_features, np.zeros((3, 2), int), CAMERA)
