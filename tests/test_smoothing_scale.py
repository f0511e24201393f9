"""The smoothing within the Gaussians is relative to the demonstrations' own pace: the same task
demonstrated 0.3x to 3x as fast is reproduced as accurately at the parts (glue, where an absolute
budget lost it: 0.8 mm at 4.6 s demonstrations, 16 mm at 1 s)."""

import functools

import numpy as np
import pytest

from tplfd.demos import DemoSet
from tplfd.evaluate import compare_to_truth
from tplfd.learn import GMMConfig
from tplfd.learn.smoothing import relative_accel_scale
from tplfd.reproduce_flow import reproduce
from tplfd.sim import simulate_demos, simulate_scene
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import teach

TASK, SEED = "glue", 0
CONFIG = TeachConfig(gmm=GMMConfig(n_components=24), hands="off")


def test_the_budget_scales_with_the_square_of_the_pace():
    t = np.linspace(0.0, 10.0, 50)
    points = np.column_stack([np.linspace(0.0, 1.0, 50), np.zeros(50), np.zeros(50)])
    slow, fast = relative_accel_scale(t, points, 0.5), relative_accel_scale(t / 3, points, 0.5)
    assert fast == pytest.approx(9 * slow)
    assert slow == pytest.approx(0.5 * 0.01 / (0.5 / 60))        # L/D^2 = 0.01 m/s^2


@functools.cache
def demonstrations():
    """The task's five demonstrations, rendered once for every pace."""
    return simulate_demos(TASK, 5, SEED)


def parts_error(speedup: float, scenes=(0, 1)) -> float:
    camera, images, paths, _ = demonstrations()
    scaled = [np.column_stack([p[:, 0] / speedup, p[:, 1:]]) for p in paths]
    model, _ = teach(DemoSet(camera, images, scaled, [f"demo_{m + 1:02d}" for m in range(5)], [], []),
                     CONFIG, task=TASK)
    errors = []
    for index in scenes:
        image, truth, _ = simulate_scene(TASK, SEED, index)
        path, _ = reproduce(model, image)
        truth = np.column_stack([truth[:, 0] / speedup, truth[:, 1:]])
        errors.append(compare_to_truth(path, truth, model.camera.table_z)["parts"])
    return float(np.mean(errors))


@pytest.mark.slow
def test_demonstrations_from_a_third_to_three_times_as_fast_are_reproduced_as_accurately():
    errors = {speedup: parts_error(speedup) for speedup in (1 / 3, 1.0, 3.0)}
    print({k: round(v * 1e3, 3) for k, v in errors.items()}, "mm at the parts")
    assert all(error < errors[1.0] + 0.5e-3 for error in errors.values()), errors
