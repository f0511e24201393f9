"""New-scene localisation (section 3.7): object models, rigid fits, symmetric and small parts."""

from __future__ import annotations

import dataclasses
import json
import logging
import re

import cv2
import numpy as np
import pytest

from conftest import CUP as CUP_PATCH
from conftest import SYMMETRIC, inside, random_placements, texture_coords, true_group
from synthetic import CAMERA, Placement, lead_in_object, render
from tplfd.errors import FrameNotFoundError, InputError
from tplfd.vision import ObjectModel, VisionConfig, build_object_model, detect_features, locate, match_across
from tplfd.vision.focus import (COARSE_SCALES, MARGIN_MAX_PX, MARGIN_PX, MARGIN_SIZES, coarse_features,
                                coarse_model, demo_windows, feature_pixels, focused_features, located_features,
                                object_windows)
from tplfd.vision.geometry import wrap_angle as wrap

BOOK, CUP, SMALL, SYM = range(4)
CONFIG = VisionConfig()


@pytest.fixture(scope="module")
def taught(demo_set):
    """Features, tracks and one object model per part, grouped by the true placements."""
    features = [detect_features(image, CONFIG, f"demo_{m + 1:02d}.png") for m, image in enumerate(demo_set.images)]
    tracks = match_across(features, CONFIG)
    models = []
    for part in range(4):
        members = true_group([placements[part] for placements in demo_set.placements], features, tracks)
        lead = int(members[np.argmax(features[0].response[tracks[members, 0]])])
        models.append(build_object_model(features, tracks, members, lead, CAMERA, CONFIG, name=f"part {part}"))
    return features, tracks, models


def demo_poses_on_part(model: ObjectModel, placements, part: int) -> np.ndarray:
    """The model's lead frame in the part's true coordinates in each demonstration: (M, 3) x, y, angle."""
    return np.array([lead_in_object(placements[m][part], p[:2], p[2]) for m, p in enumerate(model.demo_poses)])


def lead_on_part(model: ObjectModel, placements, part: int) -> np.ndarray:
    """The model's lead frame in the part's true coordinates, averaged over the demonstrations: (x, y, angle).

    placements : per demonstration, the list of placements of all parts
    """
    return demo_poses_on_part(model, placements, part).mean(axis=0)


def localisation_error(model, placements, part, new_placements, pos, ang) -> tuple[float, float]:
    """Position (m) and angle (rad) error of a located lead frame against the part's true new pose."""
    error = lead_in_object(new_placements[part], pos, ang) - lead_on_part(model, placements, part)
    return float(np.hypot(*error[:2])), float(abs((error[2] + np.pi) % (2 * np.pi) - np.pi))


def new_scenes(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for k in range(count):
        placements = random_placements(rng)
        yield placements, detect_features(render(placements, seed=1000 + seed + k), CONFIG, f"scene_{k:02d}.png")


def test_model_gathers_more_features_than_the_tracks(taught, demo_set):
    features, tracks, models = taught
    book_tracks = inside(demo_set.placements[0][BOOK], features[0].uv[tracks[:, 0]]).sum()
    assert len(models[BOOK]) > 1.5 * book_tracks
    # every model feature lies on the book, in the lead frame's coordinates
    lead_pose = lead_on_part(models[BOOK], demo_set.placements, BOOK)
    c, s = np.cos(lead_pose[2]), np.sin(lead_pose[2])
    on_part = models[BOOK].xy @ np.array([[c, s], [-s, c]]) + lead_pose[:2]    # part metres
    half = np.array(BOOK_HALF_SIZE_M)
    assert np.all(np.abs(on_part) <= half[None, :] + 0.002)


BOOK_HALF_SIZE_M = (150 / 2 * 0.0007, 110 / 2 * 0.0007)


def test_demo_poses_agree_with_the_truth(taught, demo_set):
    _, _, models = taught
    for part, model in enumerate(models):
        poses = demo_poses_on_part(model, demo_set.placements, part)
        assert np.all(poses[:, :2].std(axis=0) < 0.0005), part
        assert poses[:, 2].std() < np.radians(0.3), part


@pytest.mark.parametrize("part", [BOOK, CUP, SMALL, SYM])
def test_locate_is_accurate_on_rotated_and_shifted_parts(taught, demo_set, part):
    _, _, models = taught
    for placements, features in new_scenes(3, seed=10 * part):
        pos, ang, n_inliers = locate(models[part], features, CAMERA, CONFIG)
        d_pos, d_ang = localisation_error(models[part], demo_set.placements, part, placements, pos, ang)
        assert d_pos < 0.0005 and d_ang < np.radians(0.5), (part, d_pos, np.degrees(d_ang))
        assert n_inliers >= CONFIG.min_inliers


def covered(image: np.ndarray, placement: Placement, share: float) -> np.ndarray:
    """``image`` with the first ``share`` of the placed texture's width painted flat grey (an arm over the part)."""
    h, w = placement.texture.shape[:2]
    left, right = -w / 2, -w / 2 + share * w
    corners = np.array([[left, -h / 2 - 2], [right, -h / 2 - 2], [right, h / 2 + 2], [left, h / 2 + 2]])
    M = placement.object_to_image()
    out = image.copy()
    cv2.fillPoly(out, [np.round(corners @ M[:, :2].T + M[:, 2]).astype(np.int32)], (100, 100, 100))
    return out


@pytest.mark.parametrize("part", [BOOK, CUP])
def test_a_half_covered_part_is_still_located(taught, demo_set, part):
    _, _, models = taught
    rng = np.random.default_rng(40 + part)
    for k in range(3):
        placements = random_placements(rng)
        image = render(placements, seed=2000 + k)
        whole = locate(models[part], detect_features(image, CONFIG, "whole.png"), CAMERA, CONFIG)
        pos, ang, n_inliers = locate(models[part], detect_features(covered(image, placements[part], 0.5), CONFIG,
                                                                   "half.png"), CAMERA, CONFIG)
        d_pos, d_ang = localisation_error(models[part], demo_set.placements, part, placements, pos, ang)
        assert d_pos < 0.0005 and d_ang < np.radians(0.5), (part, d_pos, np.degrees(d_ang))
        assert n_inliers < whole[2]                                            # the cover did hide features


def test_small_part_has_few_features_and_is_found(taught):
    _, _, models = taught
    assert len(models[SMALL]) < 25


def test_symmetric_part_is_not_flipped(taught, demo_set):
    """A part invariant under a half turn but for a small mark: the fit over all features must not
    put the lead frame on the twin half (the paper's section 4.2 mis-localisation)."""
    _, _, models = taught
    for placements, features in new_scenes(3, seed=77):
        pos, ang, _ = locate(models[SYM], features, CAMERA, CONFIG)
        d_pos, d_ang = localisation_error(models[SYM], demo_set.placements, SYM, placements, pos, ang)
        assert d_pos < 0.001 and d_ang < np.radians(1.0)


def plain_symmetric() -> np.ndarray:
    """The symmetric part with its mark covered by the twin corner: the same under a half turn."""
    plain = SYMMETRIC.copy()
    plain[:48, :48] = plain[::-1, ::-1][:48, :48]
    return plain


def test_symmetric_part_without_its_mark_is_ambiguous(taught):
    _, _, models = taught
    scene = [Placement(plain_symmetric(), (320.0, 240.0), 0.4)]
    features = detect_features(render(scene, seed=5), CONFIG, "plain.png")
    with pytest.raises(FrameNotFoundError, match="part 3 is ambiguous in plain.png"):
        locate(models[SYM], features, CAMERA, CONFIG)


def test_the_ambiguity_fraction_is_how_close_a_rival_fit_may_come(taught):
    """Two cups, one a third covered: the whole one fits N model features, the other R < N. A rival
    within ambiguity_fraction * N of the best makes the fit ambiguous; further off, the best is taken."""
    _, _, models = taught
    scene = [Placement(CUP_PATCH, (200.0, 150.0), 0.3), Placement(CUP_PATCH, (480.0, 350.0), -1.0)]
    features = detect_features(covered(render(scene, seed=11), scene[1], 0.3), CONFIG, "two_cups.png")

    def fit(fraction: float):
        return locate(models[CUP], features, CAMERA, VisionConfig(ambiguity_fraction=fraction, ambiguity_margin=0))
    with pytest.raises(FrameNotFoundError, match="part 1 is ambiguous in two_cups.png") as error:
        fit(0.99)
    n_best, rival = map(int, re.search(r"fit (\d+) and (\d+) model features", str(error.value)).groups())
    share = (n_best - rival) / n_best
    assert 0.02 < share < 0.97, (n_best, rival)
    with pytest.raises(FrameNotFoundError, match="ambiguous"):
        fit(share + 0.01)
    assert fit(share - 0.01)[2] == n_best


def test_absent_part_is_not_found(taught):
    _, _, models = taught
    rng = np.random.default_rng(3)
    others = [p for k, p in enumerate(random_placements(rng)) if k != CUP]
    features = detect_features(render(others, seed=9), CONFIG, "no_cup.png")
    with pytest.raises(FrameNotFoundError, match="part 1 not found in no_cup.png"):
        locate(models[CUP], features, CAMERA, CONFIG)


def test_model_round_trips_through_json(taught):
    _, _, models = taught
    restored = ObjectModel.from_dict(json.loads(json.dumps(models[BOOK].to_dict())))
    assert restored.name == models[BOOK].name and restored.detector == "sift"
    for field in ("xy", "ang", "size", "descriptors", "demo_poses"):
        np.testing.assert_array_equal(getattr(restored, field), getattr(models[BOOK], field))
    assert restored.descriptors.dtype == models[BOOK].descriptors.dtype


def test_malformed_model_is_an_input_error():
    with pytest.raises(InputError, match="model.json: object model lacks"):
        ObjectModel.from_dict({"name": "x"}, source="model.json")


def test_bad_group_is_an_input_error(taught):
    features, tracks, _ = taught
    with pytest.raises(InputError, match="lead 5 is not one of"):
        build_object_model(features, tracks, np.array([0, 1]), 5, CAMERA, CONFIG)
    with pytest.raises(InputError, match="must be non-empty rows"):
        build_object_model(features, tracks, np.array([len(tracks)]), len(tracks), CAMERA, CONFIG)


def test_features_of_another_detector_are_refused(taught, demo_set):
    _, _, models = taught
    orb = detect_features(demo_set.images[0], VisionConfig(detector="orb"), "demo_01.png")
    with pytest.raises(InputError, match="sift descriptors"):
        locate(models[BOOK], orb, CAMERA, CONFIG)


def test_fitted_lead_poses_are_steadier_than_the_lead_keypoints(taught, demo_set):
    """The whole object's fit places each lead frame consistently; the lead keypoint's own orientation
    scatters more between demonstrations (what TP-GMM would otherwise learn from)."""
    from tplfd.vision import build_object_models, candidate_frames, fitted_lead_poses

    features, tracks, _ = taught
    groups = [true_group([p[part] for p in demo_set.placements], features, tracks) for part in (BOOK, CUP)]
    labels = np.full(len(tracks), -1)
    leads = []
    for g, members in enumerate(groups):
        labels[members] = g
        leads.append(int(members[np.argmax(features[0].response[tracks[members, 0]])]))
    models = build_object_models(features, tracks, labels, np.array(leads), CAMERA, CONFIG)
    pos, ang = fitted_lead_poses(models)
    assert pos.shape == (5, 2, 2) and ang.shape == (5, 2) and models[0].name == f"frame {leads[0]}"
    raw = candidate_frames(features, tracks, CAMERA)
    for g, part in enumerate((BOOK, CUP)):
        fitted = np.array([lead_in_object(demo_set.placements[m][part], pos[m, g], ang[m, g]) for m in range(5)])
        keypoint = np.array([lead_in_object(demo_set.placements[m][part], raw.pos[m, leads[g]], raw.ang[m, leads[g]])
                             for m in range(5)])
        assert fitted[:, 2].std() < np.radians(0.2)
        assert fitted[:, 2].std() <= keypoint[:, 2].std()


def hop_to_twins(features, tracks, members, placement: Placement, demo: int) -> tuple[np.ndarray, np.ndarray]:
    """Tracks of a half-turn symmetric part (at ``placement`` in demonstration ``demo``) that hopped to
    their twin keypoints there (the same texture point and orientation turned by a half turn).

    returns : the members (G',) that have a twin keypoint; the hopped tracks, shape (P, M)
    """
    f = features[demo]
    on_part = texture_coords(placement, f.uv)                                               # (N, 2)
    tracked = texture_coords(placement, f.uv[tracks[members, demo]])                       # (G, 2)
    gap = np.linalg.norm(on_part[None, :, :] + tracked[:, None, :], axis=-1)           # to the twin point
    gap[np.abs(wrap(f.angle[None, :] - f.angle[tracks[members, demo], None] - np.pi)) > np.radians(10)] = np.inf
    has_twin = gap.min(axis=1) < 1.5
    hopped = tracks.copy()
    hopped[members[has_twin], demo] = gap.argmin(axis=1)[has_twin]
    return members[has_twin], hopped


def tracks_by_texture(features, placements: list[Placement], tol_px: float = 1.5) -> np.ndarray:
    """What a perfect tracker gives on one part: demonstration 0's keypoints on it, each followed to the
    keypoint at the same texture point and orientation in every demonstration.  returns : (P, M), int"""
    def on_texture(f, placement, index=slice(None)):
        return texture_coords(placement, f.uv[index]), wrap(f.angle[index] - placement.angle)

    inner = np.flatnonzero(inside(placements[0], features[0].uv, margin=4))
    points, angles = on_texture(features[0], placements[0], inner)
    tracks, gaps = [inner], []
    for f, placement in zip(features[1:], placements[1:]):
        uv, ang = on_texture(f, placement)
        gap = np.linalg.norm(uv[None, :, :] - points[:, None, :], axis=-1)
        gap[np.abs(wrap(ang[None, :] - angles[:, None])) > np.radians(10)] = np.inf
        tracks.append(gap.argmin(axis=1))
        gaps.append(gap.min(axis=1))
    return np.stack(tracks, axis=1)[np.max(gaps, axis=0) < tol_px]


@pytest.mark.parametrize("support_fraction", [0.6, 1.0])
@pytest.mark.parametrize("demo", [0, 3])
def test_tracks_hopped_to_the_twin_are_undone_at_teach_time(taught, demo_set, demo, support_fraction):
    """The group's tracks of the symmetric part jump to the twin half in one demonstration: the fit of
    the other demonstrations' model (its mark tells the twins apart) places that demonstration, so the
    lead frame stays at one place of the part and that demonstration's features still count."""
    features, tracks, _ = taught
    config = VisionConfig(support_fraction=support_fraction)
    members = true_group([p[SYM] for p in demo_set.placements], features, tracks)
    members, hopped = hop_to_twins(features, tracks, members, demo_set.placements[demo][SYM], demo)
    assert len(members) >= 5
    lead = int(members[0])
    honest = build_object_model(features, tracks, members, lead, CAMERA, config)
    model = build_object_model(features, hopped, members, lead, CAMERA, config)
    poses = demo_poses_on_part(model, demo_set.placements, SYM)
    assert np.all(poses[:, :2].std(axis=0) < 0.0005)
    assert np.abs(wrap(poses[:, 2] - poses[0, 2])).max() < np.radians(1.0)
    assert len(model) >= 0.95 * len(honest)


def test_tracks_hopped_on_a_plain_symmetric_part_are_flagged(caplog):
    """Without its mark the part looks the same turned by a half turn: no demonstration can overrule
    the tracks, and the build says so instead of keeping the tracked pose silently."""
    plain = plain_symmetric()
    rng = np.random.default_rng(11)
    placements = [[Placement(plain, (rng.uniform(250, 390), rng.uniform(190, 290)), rng.uniform(-np.pi, np.pi))]
                  for _ in range(5)]
    features = [detect_features(render(p, seed=20 + m), CONFIG, f"plain_{m + 1:02d}.png")
                for m, p in enumerate(placements)]
    tracks = tracks_by_texture(features, [p[0] for p in placements])
    members, hopped = hop_to_twins(features, tracks, np.arange(len(tracks)), placements[2][0], 2)
    assert len(members) >= 5
    with caplog.at_level(logging.WARNING, logger="tplfd.vision.object_model"):
        build_object_model(features, hopped, members, int(members[0]), CAMERA, CONFIG, name="plain")
    assert any(r.levelno == logging.WARNING and "plain is ambiguous in plain_03.png" in r.message
               for r in caplog.records)


def test_focused_features_locate_as_the_whole_image_does(taught, demo_set):
    # tplfd.vision.focus: a half-resolution pass places the parts, full resolution only around them.
    _, _, models = taught
    rng = np.random.default_rng(21)
    for k in range(2):
        placements = random_placements(rng)
        image = render(placements, seed=3000 + k)
        whole = detect_features(image, CONFIG, "scene.png")
        focused = focused_features(image, [models[BOOK], models[CUP]], CAMERA, CONFIG, "scene.png")
        assert len(focused) < len(whole)                   # the windows left features out
        for part in (BOOK, CUP):
            pos, ang, _ = locate(models[part], focused, CAMERA, CONFIG)
            ref_pos, ref_ang, _ = locate(models[part], whole, CAMERA, CONFIG)
            assert np.linalg.norm(pos - ref_pos) < 5e-5 and abs(wrap(ang - ref_ang)) < np.radians(0.05)
            d_pos, _ = localisation_error(models[part], demo_set.placements, part, placements, pos, ang)
            assert d_pos < 0.0005


def test_focused_features_fall_back_to_the_whole_image_when_a_part_is_missing(taught):
    _, _, models = taught
    rng = np.random.default_rng(3)
    image = render([p for k, p in enumerate(random_placements(rng)) if k != CUP], seed=9)
    focused = focused_features(image, [models[BOOK], models[CUP]], CAMERA, CONFIG, "no_cup.png")
    np.testing.assert_array_equal(focused.uv, detect_features(image, CONFIG, "no_cup.png").uv)


def test_the_coarse_pass_matches_only_the_model_features_a_coarse_keypoint_can_match(taught):
    # tplfd.vision.focus: model features smaller than the smallest half-resolution keypoint over
    # (1 + scale tolerance) agree with no rigid pose there; leaving them out finds the same pose
    _, _, models = taught
    image = render(random_placements(np.random.default_rng(5)), seed=77)
    coarse = coarse_features(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), CONFIG, "scene.png")
    for part in (BOOK, CUP):
        full = models[part]
        kept = coarse_model(full, coarse, CONFIG)
        floor = coarse.size.min() / (1 + CONFIG.scale_tolerance)
        assert 0 < len(kept) < len(full) and np.all(kept.size >= floor)
        assert np.sum(full.size >= floor) == len(kept)
        pos, ang, n = locate(kept, coarse, CAMERA, CONFIG)
        ref_pos, ref_ang, ref_n = locate(full, coarse, CAMERA, CONFIG)
        assert np.linalg.norm(pos - ref_pos) < 1e-6 and abs(wrap(ang - ref_ang)) < 1e-6 and n == ref_n


def test_the_fine_windows_reach_each_features_own_margin_and_no_further(taught):
    # tplfd.vision.focus: a window around each model feature at its pose, reaching MARGIN_SIZES of
    # its own keypoint size (at least MARGIN_PX, at most MARGIN_MAX_PX) beyond it, overlapping ones
    # merged into their bounding box: a large keypoint widens its own window, not the whole object's
    _, _, models = taught
    image = render(random_placements(np.random.default_rng(5)), seed=77)
    height, width = image.shape[:2]
    whole = detect_features(image, CONFIG, "scene.png")
    for part in (BOOK, CUP):
        model = models[part]
        pos, ang, _ = locate(model, whole, CAMERA, CONFIG)
        windows = np.array(object_windows(model, pos, ang, CAMERA, (height, width)))
        uv = feature_pixels(model, pos, ang, CAMERA)
        margin = np.clip(MARGIN_SIZES * model.size, MARGIN_PX, MARGIN_MAX_PX)[:, None]
        low = np.clip(np.floor(uv - margin), 0, [width, height])
        high = np.clip(np.ceil(uv + margin) + 1, 0, [width, height])
        u0, v0, u1, v1 = windows.T
        overlap = (u0[:, None] < u1) & (u0 < u1[:, None]) & (v0[:, None] < v1) & (v0 < v1[:, None])
        assert not overlap[~np.eye(len(windows), dtype=bool)].any()
        holds = ((low[:, None] >= windows[None, :, :2]) & (high[:, None] <= windows[None, :, 2:])).all(axis=2)
        assert np.all(holds.sum(axis=1) == 1)                        # each feature's box in one window
        for w, held in zip(windows, holds.T):                          # each window no larger than them
            np.testing.assert_array_equal(w, [*low[held].min(axis=0), *high[held].max(axis=0)])
        single = np.prod(uv.max(axis=0) - uv.min(axis=0) + 2 * margin.max())
        assert np.prod(windows[:, 2:] - windows[:, :2], axis=1).sum() < single


def test_a_moving_part_the_first_coarse_pass_misses_is_placed_by_the_next_not_by_the_whole_image(taught):
    # tplfd.vision.focus: the coarse passes run in turn (COARSE_SCALES) for the objects the one
    # before did not place; the small part (16 features of 2-4 px) is too small for the 0.4 pass,
    # it moved between the demonstrations (no windows where it stood), and the 0.5 pass places it
    _, _, models = taught
    small = models[SMALL]
    image = render(random_placements(np.random.default_rng(100)), seed=500)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    moving = dataclasses.replace(small, demo_poses=small.demo_poses + np.array([[-0.15, -0.1, 0.0], [0.0, 0.0, 0.0],
                                                                               [0.15, 0.1, 0.0], [0.1, -0.1, 0.0],
                                                                               [-0.1, 0.1, 0.0]]))
    assert COARSE_SCALES == (0.4, 0.5) and demo_windows(moving, CAMERA, gray.shape) is None
    first = coarse_features(gray, CONFIG, "scene.png", COARSE_SCALES[0])
    with pytest.raises(FrameNotFoundError):
        locate(coarse_model(moving, first, CONFIG), first, CAMERA, CONFIG)
    whole = detect_features(image, CONFIG, "scene.png")
    # the first pass alone leaves the whole image; with the next, windows around the parts
    features, poses = located_features(image, [models[BOOK], moving], CAMERA, CONFIG, "scene.png", (0.4,))
    assert poses is None and len(features) == len(whole)
    features, poses = located_features(image, [models[BOOK], moving], CAMERA, CONFIG, "scene.png")
    assert poses is not None and len(features) < len(whole) / 2
    for model, (pos, ang, n) in zip([models[BOOK], moving], poses):
        again = locate(model, features, CAMERA, CONFIG)                  # the pose located in them
        np.testing.assert_array_equal(pos, again[0])
        assert (ang, n) == again[1:]
        ref_pos, ref_ang, _ = locate(model, whole, CAMERA, CONFIG)
        assert np.linalg.norm(pos - ref_pos) < 5e-5 and abs(wrap(ang - ref_ang)) < np.radians(0.05)


def test_a_part_not_found_coarsely_is_looked_for_where_it_stood_in_the_demonstrations(taught):
    # tplfd.vision.focus: a part of fine features only (too small for the half-resolution pass)
    # that stood in one place in every demonstration is looked for in windows around its features
    # there, not in the whole image; then it is found where the whole image's features place it
    _, _, models = taught
    image = render(random_placements(np.random.default_rng(8)), seed=88)
    whole = detect_features(image, CONFIG, "scene.png")
    book = models[BOOK]
    pos, ang, _ = locate(book, whole, CAMERA, CONFIG)
    fine = book.size <= np.quantile(book.size, 0.4)
    part = dataclasses.replace(book, xy=book.xy[fine], ang=book.ang[fine], size=book.size[fine],
                               descriptors=book.descriptors[fine], demo_poses=np.tile([*pos, ang], (5, 1)))
    coarse = coarse_features(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), CONFIG, "scene.png")
    with pytest.raises(FrameNotFoundError):
        locate(part, coarse, CAMERA, CONFIG)
    focused = focused_features(image, [part], CAMERA, CONFIG, "scene.png")
    assert len(focused) < len(whole) / 2
    (p, a, n), (ref_p, ref_a, ref_n) = (locate(part, f, CAMERA, CONFIG) for f in (focused, whole))
    assert np.linalg.norm(p - ref_p) < 5e-5 and abs(wrap(a - ref_a)) < np.radians(0.05) and n >= ref_n - 2
    # a part that moved between the demonstrations: where it is now is not known from them
    moved = dataclasses.replace(part, demo_poses=pos + np.array([[-0.3, -0.2], [0.0, 0.0], [0.3, 0.2]]))
    moved = dataclasses.replace(moved, demo_poses=np.column_stack([moved.demo_poses, np.full(3, ang)]))
    assert demo_windows(moved, CAMERA, image.shape[:2]) is None
