"""The deploy/ Zenoh configs load, and the network router's access control lets only the
planner publish robot commands (checked on a real router, with user/password identities standing
in for the certificates' common names)."""

import json
import pathlib
import threading

import pytest
import zenoh

from tplfd.bus.examples import trajectory
from tplfd.bus import messages as m
from tplfd.bus.session import Bus, BusConfig
from tplfd.errors import BusError

DEPLOY = pathlib.Path(__file__).resolve().parents[2] / "deploy"


@pytest.mark.parametrize("name, mode", [("router", "router"), ("router-network", "router"),
                                        ("service", "client")])
def test_deploy_configs_load_with_scouting_off(name, mode):
    config = zenoh.Config.from_file(str(DEPLOY / f"{name}.json5"))
    assert json.loads(config.get_json("mode")) == mode
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False


def test_embedded_router_config_serves_clients(loopback_endpoint):
    router = BusConfig(mode="router", listen=(loopback_endpoint,), zenoh_config=str(DEPLOY / "router.json5"))
    with Bus(router), Bus(BusConfig(endpoint=loopback_endpoint)) as client:
        assert client.session.info.routers_zid()


def acl_router(endpoint: str, tmp_path: pathlib.Path) -> zenoh.Config:
    """deploy/router-network.json5's access control on a plain TCP router, identities by username."""
    acl = json.loads(zenoh.Config.from_file(str(DEPLOY / "router-network.json5")).get_json("access_control"))
    for subject in acl["subjects"]:
        subject["usernames"], subject["cert_common_names"] = subject["cert_common_names"], None
    users = tmp_path / "users.txt"
    users.write_text("".join(f"{name}:secret\n" for name in acl["subjects"][0]["usernames"]))
    config = zenoh.Config()
    for key, value in {"mode": "router", "listen/endpoints": [endpoint], "scouting/multicast/enabled": False,
                       "transport/auth/usrpwd/dictionary_file": str(users), "access_control": acl}.items():
        config.insert_json5(key, json.dumps(value))
    return config


def as_user(endpoint: str, user: str, tmp_path: pathlib.Path) -> BusConfig:
    file = tmp_path / f"{user}.json5"
    file.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": user, "password": "secret"}}}}))
    return BusConfig(endpoint=endpoint, connect=(endpoint,), zenoh_config=str(file))


def test_only_the_planner_may_publish_robot_commands(loopback_endpoint, tmp_path):
    received: list = []
    cond = threading.Condition()

    def collect(sample):
        with cond:
            received.append(m.decode(sample.payload))
            cond.notify_all()

    def wait_for(n):
        with cond:
            assert cond.wait_for(lambda: len(received) >= n, 5), received

    with zenoh.open(acl_router(loopback_endpoint, tmp_path)), \
            Bus(as_user(loopback_endpoint, "tplfd-robot", tmp_path)) as robot, \
            Bus(as_user(loopback_endpoint, "tplfd-planner", tmp_path)) as planner, \
            Bus(as_user(loopback_endpoint, "tplfd-vision", tmp_path)) as vision:
        robot.subscribe(robot.keys.robot_command(), collect)
        robot.subscribe(robot.keys.vision_frames(), collect)
        planner.wait_for_subscribers(planner.keys.robot_command())
        planner.publish(planner.keys.robot_command(), m.RobotCommand(command="execute", trajectory=trajectory()))
        wait_for(1)
        vision.publish(vision.keys.robot_command(), m.RobotCommand(command="stop"))
        # samples of one session arrive in order: once this one is in, the command would be too
        vision.publish(vision.keys.vision_frames(), m.Frames(image_id="i", frames=[]))
        wait_for(2)
    assert [type(r).__name__ for r in received] == ["RobotCommand", "Frames"]
    assert received[0].command == "execute"


def test_unknown_user_is_refused(loopback_endpoint, tmp_path):
    with zenoh.open(acl_router(loopback_endpoint, tmp_path)):
        config = as_user(loopback_endpoint, "intruder", tmp_path)
        with pytest.raises(BusError, match="no Zenoh router answers"):
            Bus(BusConfig(endpoint=config.endpoint, connect=config.connect, zenoh_config=config.zenoh_config,
                          connect_timeout_s=0.5))
