"""The bus carries the tool's yaw in Path and Demonstration (an optional field)."""

import msgspec
import numpy as np
import pytest

from tplfd.bus import messages
from tplfd.errors import InputError
from tplfd_services.convert import path_message


def _path(n=4):
    s = np.linspace(0, 1, n)
    return np.column_stack([s, 0.4 + 0.1 * s, 0.1 * s, np.full(n, 0.2), s > 0.5, 0.8 * s])


def test_path_with_yaw_round_trips_over_the_wire():
    message = path_message("pick_place", _path())
    assert len(message.points[0]) == 5 and message.yaw is not None
    decoded = msgspec.json.decode(msgspec.json.encode(message), type=messages.Path)
    np.testing.assert_allclose(decoded.array(), _path())
    plain = path_message("pick_place", _path()[:, :5])
    assert plain.yaw is None and plain.array().shape == (4, 5)


@pytest.mark.parametrize("yaw, problem", [
    ([0.0, 0.1, 0.2], r"Path.yaw must have shape \(4,\)"),
    ([0.0, 0.1, float("nan"), 0.2], "Path.yaw holds NaN"),
    ([0.0, 3.0, -3.0, -3.0], r"Path.yaw jumps by more than pi between rows 1 and 2"),
])
def test_a_bad_yaw_is_refused_naming_the_field(yaw, problem):
    with pytest.raises(InputError, match=problem):
        messages.Path(task="t", points=_path()[:, :5].tolist(), yaw=yaw)


def test_demonstration_carries_the_yaw():
    demo = messages.Demonstration(task="t", index=0, image_id="i", path=_path()[:, :5].tolist(),
                                  yaw=_path()[:, 5].tolist())
    np.testing.assert_allclose(demo.array(), _path())
