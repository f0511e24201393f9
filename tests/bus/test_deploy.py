"""The deploy/ Zenoh configs load, and the network router's access control lets only the
planner publish robot commands: checked on a real router with mutual TLS and certificates made by
openssl (the shipped files with their placeholders filled in), and with user/password identities
standing in for the certificates' common names."""

import json
import pathlib
import shutil
import subprocess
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


def assert_only_the_planner_commands(router: zenoh.Config, identity) -> None:
    """On ``router``, the planner's robot command reaches the robot, vision's does not, vision's frames do.

    identity : callable(common name) -> the BusConfig of a client with that identity
    """
    received: list = []
    cond = threading.Condition()

    def collect(sample):
        with cond:
            received.append(m.decode(sample.payload))
            cond.notify_all()

    def wait_for(n):
        with cond:
            assert cond.wait_for(lambda: len(received) >= n, 5), received

    with zenoh.open(router), Bus(identity("tplfd-robot")) as robot, \
            Bus(identity("tplfd-planner")) as planner, Bus(identity("tplfd-vision")) as vision:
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


def test_only_the_planner_may_publish_robot_commands(loopback_endpoint, tmp_path):
    assert_only_the_planner_commands(acl_router(loopback_endpoint, tmp_path),
                                     lambda name: as_user(loopback_endpoint, name, tmp_path))


def test_unknown_user_is_refused(loopback_endpoint, tmp_path):
    with zenoh.open(acl_router(loopback_endpoint, tmp_path)):
        config = as_user(loopback_endpoint, "intruder", tmp_path)
        with pytest.raises(BusError, match="no Zenoh router answers"):
            Bus(BusConfig(endpoint=config.endpoint, connect=config.connect, zenoh_config=config.zenoh_config,
                          connect_timeout_s=0.5))


# --------------------------------------------------------------------------- mutual TLS
SERVER_NAME = "localhost"      # the router's certificate names it; clients verify it


def _openssl(*args: str, cwd: pathlib.Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def make_certificates(folder: pathlib.Path, names: list[str], ca: str = "ca") -> None:
    """A CA ``ca.pem`` and, per name, ``NAME.pem`` / ``NAME-key.pem`` signed by it (EC P-256, PKCS#8)."""
    folder.mkdir(parents=True, exist_ok=True)
    key = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    _openssl("req", "-x509", *key, "-keyout", f"{ca}-key.pem", "-out", f"{ca}.pem", "-days", "2",
             "-subj", f"/CN=tplfd test {ca}", cwd=folder)
    (folder / "ext.cnf").write_text(f"subjectAltName=DNS:{SERVER_NAME},IP:127.0.0.1\nbasicConstraints=CA:FALSE\n"
                                    "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n")
    for name in names:
        _openssl("req", *key, "-keyout", f"{name}-key.pem", "-out", f"{name}.csr", "-subj", f"/CN={name}", cwd=folder)
        _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}-key.pem",
                 "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile", "ext.cnf", cwd=folder)


@pytest.fixture(scope="module")
def certificates(tmp_path_factory) -> pathlib.Path:
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed: no certificates can be made for the TLS tests")
    folder = tmp_path_factory.mktemp("certs")
    make_certificates(folder, [SERVER_NAME, "tplfd-robot", "tplfd-planner", "tplfd-vision"])
    make_certificates(folder / "other", ["tplfd-planner"], ca="other-ca")   # a CA the router does not trust
    return folder


def tls_router(port: int, certs: pathlib.Path) -> zenoh.Config:
    """deploy/router-network.json5 with its placeholders filled in, listening on loopback."""
    text = (DEPLOY / "router-network.json5").read_text()
    for placeholder, value in {"/etc/tplfd/certs/ca.pem": certs / "ca.pem",
                               "/etc/tplfd/certs/router.pem": certs / f"{SERVER_NAME}.pem",
                               "/etc/tplfd/certs/router-key.pem": certs / f"{SERVER_NAME}-key.pem",
                               "tls/0.0.0.0:7447": f"tls/127.0.0.1:{port}"}.items():
        assert placeholder in text
        text = text.replace(placeholder, str(value))
    return zenoh.Config.from_json5(text)


def tls_client(port: int, name: str, certs: pathlib.Path, tmp_path: pathlib.Path, ca: pathlib.Path | None = None,
               timeout_s: float = 2.0) -> BusConfig:
    """deploy/service.json5 with ``name``'s certificate (from ``certs``) and the router on loopback."""
    text = (DEPLOY / "service.json5").read_text()
    for placeholder, value in {"ROUTER_HOST:7447": f"{SERVER_NAME}:{port}",
                               "/etc/tplfd/certs/ca.pem": ca or certs / "ca.pem",
                               "/etc/tplfd/certs/SERVICE.pem": certs / f"{name}.pem",
                               "/etc/tplfd/certs/SERVICE-key.pem": certs / f"{name}-key.pem"}.items():
        assert placeholder in text
        text = text.replace(placeholder, str(value))
    file = tmp_path / f"{name}-{certs.name}.json5"
    file.write_text(text)
    endpoint = f"tls/{SERVER_NAME}:{port}"
    return BusConfig(endpoint=endpoint, connect=(endpoint,), zenoh_config=str(file), connect_timeout_s=timeout_s)


def _port(endpoint: str) -> int:
    return int(endpoint.rsplit(":", 1)[1])


def test_over_mutual_tls_only_the_planner_may_publish_robot_commands(certificates, loopback_endpoint, tmp_path):
    port = _port(loopback_endpoint)
    assert_only_the_planner_commands(tls_router(port, certificates),
                                     lambda name: tls_client(port, name, certificates, tmp_path))


def test_a_certificate_of_another_ca_gets_no_link(certificates, loopback_endpoint, tmp_path):
    port = _port(loopback_endpoint)
    forged = tls_client(port, "tplfd-planner", certificates / "other", tmp_path, ca=certificates / "ca.pem",
                        timeout_s=0.5)
    with zenoh.open(tls_router(port, certificates)):
        with Bus(tls_client(port, "tplfd-robot", certificates, tmp_path)) as robot:
            assert robot.session.info.routers_zid()            # the router itself is fine
        with pytest.raises(BusError, match="no Zenoh router answers"):
            Bus(forged)
