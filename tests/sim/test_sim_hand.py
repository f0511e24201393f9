"""The top-view hand renderer: boxes contain the drawn skin, the box centre is where asked."""

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.sim.hand import SKIN_TONES_RGB, draw_hand, render_hand_sample

GREEN_BGR = (40, 200, 40)


def _skin_pixels(image: np.ndarray) -> np.ndarray:
    """Pixels that are skin rather than the green background (red above green), shape (N, 2) u, v."""
    b, g, r = (image[:, :, k].astype(int) for k in range(3))
    v, u = np.nonzero(r > g)
    return np.column_stack([u, v])


@pytest.mark.parametrize("seed", range(6))
def test_box_holds_all_skin_pixels_and_is_tight(seed):
    rng = np.random.default_rng(seed)
    canvas = np.full((300, 400, 3), GREEN_BGR, np.uint8)
    size = rng.uniform(60, 160)
    box = draw_hand(canvas, (200, 150), size, rng.uniform(-np.pi, np.pi), rng=rng)
    skin = _skin_pixels(canvas)
    assert len(skin) > 0.1 * size ** 2  # a hand, not a speck
    u0, v0, u1, v1 = box
    assert np.all((skin[:, 0] >= u0) & (skin[:, 0] < u1) & (skin[:, 1] >= v0) & (skin[:, 1] < v1))
    # tight: skin reaches each side of the box within two pixels
    assert skin[:, 0].min() - u0 <= 2 and u1 - 1 - skin[:, 0].max() <= 2
    assert skin[:, 1].min() - v0 <= 2 and v1 - 1 - skin[:, 1].max() <= 2
    # the longer side of the box is about the hand's length
    assert 0.6 * size < max(u1 - u0, v1 - v0) < 1.1 * size


def test_box_centre_lands_on_the_requested_pixel():
    canvas = np.full((300, 400, 3), GREEN_BGR, np.uint8)
    box = draw_hand(canvas, (180.0, 140.0), 120, 0.7, rng=np.random.default_rng(3))
    assert abs(0.5 * (box[0] + box[2]) - 180.0) <= 1.0
    assert abs(0.5 * (box[1] + box[3]) - 140.0) <= 1.0


def test_hand_at_the_border_is_clipped_to_the_canvas():
    canvas = np.full((200, 200, 3), GREEN_BGR, np.uint8)
    box = draw_hand(canvas, (5, 100), 120, 0.0)
    assert box[0] == 0 and box[2] <= 200
    assert len(_skin_pixels(canvas)) > 0


def test_skin_colour_is_the_one_given():
    canvas = np.full((200, 200, 3), GREEN_BGR, np.uint8)
    rgb = SKIN_TONES_RGB[4]
    draw_hand(canvas, (100, 100), 120, 0.3, skin_rgb=rgb)
    u, v = _skin_pixels(canvas).T
    mean_bgr = canvas[v, u].mean(axis=0)
    ratio = mean_bgr[::-1] / rgb  # shading scales the tone, it does not change its hue
    assert np.all((ratio > 0.6) & (ratio < 1.15))
    assert np.ptp(ratio) < 0.15


def test_bad_input_is_rejected_with_the_argument_named():
    canvas = np.zeros((100, 100, 3), np.uint8)
    with pytest.raises(InputError, match="canvas"):
        draw_hand(np.zeros((100, 100), np.uint8), (50, 50), 60, 0.0)
    with pytest.raises(InputError, match="size_px"):
        draw_hand(canvas, (50, 50), 2, 0.0)
    with pytest.raises(InputError, match="skin_rgb"):
        draw_hand(canvas, (50, 50), 60, 0.0, skin_rgb=(300, 0, 0))
    with pytest.raises(InputError, match="outside"):
        draw_hand(canvas, (900, 900), 60, 0.0)


def test_training_samples_are_reproducible_and_varied():
    a_image, a_boxes = render_hand_sample(np.random.default_rng(5), size=(120, 160))
    b_image, b_boxes = render_hand_sample(np.random.default_rng(5), size=(120, 160))
    np.testing.assert_array_equal(a_image, b_image)
    np.testing.assert_array_equal(a_boxes, b_boxes)
    rng = np.random.default_rng(6)
    counts = []
    for _ in range(12):
        image, boxes = render_hand_sample(rng, size=(120, 160), size_range=(40, 100))
        assert image.shape == (120, 160, 3) and image.dtype == np.uint8
        assert boxes.shape[1] == 4
        assert np.all((boxes[:, :2] >= 0) & (boxes[:, 2:] <= [160, 120]) & (boxes[:, 2:] > boxes[:, :2]))
        counts.append(len(boxes))
    assert set(counts) == {0, 1, 2}
