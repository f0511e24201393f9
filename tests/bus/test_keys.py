"""Key construction and validation."""

import pytest
import zenoh

from tplfd.bus.keys import Keys
from tplfd.errors import InputError


def test_keys_follow_the_design_key_space():
    keys = Keys()
    assert keys.camera_image() == "tplfd/cell1/camera/image"
    assert keys.demo("pick_place", 4) == "tplfd/cell1/demo/pick_place/4"
    assert keys.learner_model("stack") == "tplfd/cell1/learner/model/stack"
    assert keys.progress("learner") == "tplfd/cell1/learner/progress"
    assert keys.error("vision") == "tplfd/cell1/vision/error"
    assert keys.plan() == "tplfd/cell1/planner/plan"
    assert keys.alive("robot") == "tplfd/cell1/alive/robot"
    assert Keys("cell7").robot_command() == "tplfd/cell7/robot/command"


def test_patterns_include_exactly_their_keys():
    keys = Keys()
    demos = zenoh.KeyExpr(keys.demos("pick_place"))
    assert demos.includes(keys.demo("pick_place", 0))
    assert not demos.includes(keys.demo("stack", 0))
    assert zenoh.KeyExpr(keys.demos()).includes(keys.demo("stack", 2))
    assert zenoh.KeyExpr(keys.everything()).includes(keys.robot_state())
    assert not zenoh.KeyExpr(keys.everything()).includes(Keys("other").robot_state())
    assert zenoh.KeyExpr(keys.errors()).includes(keys.error("planner"))


@pytest.mark.parametrize("bad", ["", "a/b", "*", "a*", "$x", "a b", "-lead", None, 3])
def test_bad_segments_are_refused_with_the_name(bad):
    with pytest.raises(InputError, match="task"):
        Keys().demo(bad, 0)
    with pytest.raises(InputError, match="cell"):
        Keys(bad)


@pytest.mark.parametrize("index", [-1, 1.5, True, "2"])
def test_bad_demonstration_index_is_refused(index):
    with pytest.raises(InputError, match="index"):
        Keys().demo("t", index)


def test_service_of_alive_round_trips_and_refuses_other_keys():
    keys = Keys()
    assert keys.service_of_alive(keys.alive("planner")) == "planner"
    with pytest.raises(InputError, match="liveliness"):
        keys.service_of_alive(keys.robot_state())
