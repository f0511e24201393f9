"""tplfd demo prints the yaw error in degrees, the lengths in millimetres (it printed the yaw's
radians x 1000 labelled as mm: 2.7 for 0.15 deg)."""

import numpy as np

from tplfd.commands.demo import metric_text


def test_the_yaw_in_degrees_and_lengths_in_millimetres():
    assert metric_text("yaw_grasp_release", np.radians(0.16)) == "yaw_grasp_release 0.16 deg"
    assert metric_text("parts", 0.0013) == "parts 1.3 mm"
