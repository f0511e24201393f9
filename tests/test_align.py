"""Landmark time alignment of demonstrations (tplfd.learn.align)."""

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn.align import align_demonstrations, key_events

WORK = 0.07


def pick_place_path(events, duration=10.0, n=400):
    """A path (n, 5) that goes down to the parts twice: z below WORK between events[0] and [2],
    and between [3] and [5]; the gripper closes at events[1] and opens at events[4] (phases)."""
    e = np.asarray(events, dtype=float)
    phase = np.linspace(0.0, 1.0, n)
    # z: 0.3 up high, 0.02 at the parts; linear ramps that cross WORK exactly at the events
    knots = np.r_[0.0, e[0] - 0.02, e[0] + 0.02, e[2] - 0.02, e[2] + 0.02,
                  e[3] - 0.02, e[3] + 0.02, e[5] - 0.02, e[5] + 0.02, 1.0]
    high, low = 0.12, 0.02
    z = np.interp(phase, knots, [0.3, high, low, low, high, high, low, low, high, 0.3])
    g = ((phase >= e[1]) & (phase < e[4])).astype(float)
    x = np.interp(phase, [0, e[1], e[4], 1], [0.4, 0.35, 0.6, 0.4])
    return np.column_stack([phase * duration, x, np.zeros(n), z, g])


def event_phases(path):
    """All key events of an aligned path, in time order."""
    g, h = key_events(path, 0.0, WORK)
    return np.sort(np.r_[g, h])


def test_key_events_finds_the_switches_and_the_height_crossings():
    events = [0.2, 0.25, 0.3, 0.6, 0.65, 0.7]
    g, h = key_events(pick_place_path(events), 0.0, WORK)
    np.testing.assert_allclose(g, [0.25, 0.65], atol=1 / 399)
    np.testing.assert_allclose(h, [0.2, 0.3, 0.6, 0.7], atol=2e-3)


def test_events_of_differently_paced_demonstrations_land_on_their_mean():
    a = [0.15, 0.2, 0.25, 0.55, 0.6, 0.65]
    b = [0.25, 0.32, 0.38, 0.7, 0.75, 0.8]
    paths = [pick_place_path(a, duration=8.0), pick_place_path(b, duration=12.0, n=700)]
    data, landmarks = align_demonstrations(paths, 500, 0.0, WORK)
    assert data.shape == (2, 500, 5)
    np.testing.assert_allclose(landmarks, np.r_[0.0, (np.array(a) + b) / 2, 1.0], atol=2e-3)
    for m in range(2):
        np.testing.assert_allclose(event_phases(data[m]), landmarks[1:-1], atol=3e-3)
    np.testing.assert_allclose(data[:, -1, 0], 10.0)          # the mean duration
    # the gripper closes at the same sample in both
    assert np.argmax(data[0, :, 4] > 0.5) == np.argmax(data[1, :, 4] > 0.5)


def test_unlike_height_events_fall_back_to_the_gripper_switches():
    a = pick_place_path([0.15, 0.2, 0.25, 0.55, 0.6, 0.65])
    b = pick_place_path([0.25, 0.32, 0.38, 0.7, 0.75, 0.8])
    b[:, 3] = np.maximum(b[:, 3], 0.1)                       # b never goes below the work height
    data, landmarks = align_demonstrations([a, b], 300, 0.0, WORK)
    np.testing.assert_allclose(landmarks, [0.0, 0.26, 0.675, 1.0], atol=3e-3)
    switches = [np.flatnonzero(np.diff(d[:, 4]) != 0) for d in data]
    np.testing.assert_array_equal(switches[0], switches[1])


def test_unlike_gripper_events_fall_back_to_a_plain_rescaling():
    a = pick_place_path([0.15, 0.2, 0.25, 0.55, 0.6, 0.65])
    b = pick_place_path([0.25, 0.32, 0.38, 0.7, 0.75, 0.8], duration=5.0)
    b[:, 4] = 0.0                                             # b never closes the gripper
    b[:, 3] = 0.3
    data, landmarks = align_demonstrations([a, b], 200, 0.0, WORK)
    np.testing.assert_array_equal(landmarks, [0.0, 1.0])
    np.testing.assert_allclose(data[0, :, 1], np.interp(np.linspace(0, 10, 200), a[:, 0], a[:, 1]))


@pytest.mark.parametrize("paths, message", [
    ([pick_place_path([0.2, 0.25, 0.3, 0.6, 0.65, 0.7])], "at least 2 demonstrations"),
    ([np.zeros((5, 4)), np.zeros((5, 4))], "demonstration 1: path must have shape"),
])
def test_too_few_or_malformed_demonstrations_are_refused(paths, message):
    with pytest.raises(InputError, match=message):
        align_demonstrations(paths, 100)


def test_nan_and_time_going_back_name_the_demonstration():
    good = pick_place_path([0.2, 0.25, 0.3, 0.6, 0.65, 0.7])
    nan = good.copy()
    nan[10, 2] = np.nan
    with pytest.raises(InputError, match="demonstration 2: path holds NaN"):
        align_demonstrations([good, nan], 100)
    back = good.copy()
    back[5, 0] = back[4, 0]
    with pytest.raises(InputError, match="demonstration 2: time must increase"):
        align_demonstrations([good, back], 100)


def test_the_path_matters_at_the_parts_and_around_the_gripper_switches():
    from tplfd.learn.align import where_the_path_matters

    t = np.linspace(0.0, 10.0, 101)
    z = np.full_like(t, 0.3)
    z[40:50] = 0.02                                  # at the parts
    g = (t >= 7.0).astype(float)                     # a release in the air at t = 7 (index 70)
    data = np.stack([np.column_stack([t, t, t, z, g])] * 2)
    mask = where_the_path_matters(data, table_z=0.0, work_height=0.07, window=3)
    assert mask.shape == (2, 101)
    assert mask[0, 40:50].all() and mask[0, 67:74].all()
    assert not mask[0, :40].any() and not mask[0, 50:67].any() and not mask[0, 74:].any()
