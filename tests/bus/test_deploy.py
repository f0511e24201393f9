"""The deploy/ Zenoh configs load, and the network router's access control holds per key: only the
planner publishes robot commands, only the robot its state, errors, teach logs and demonstrations,
every identity only its own keys; only the teacher moves the arm through teach mode and only the
robot answers there. Checked on a real router with mutual TLS and certificates made by openssl (the
shipped files with their placeholders filled in), and with user/password identities standing in for
the certificates' common names."""

import contextlib
import json
import pathlib
import shutil
import subprocess
import threading
import time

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
    names = sorted({name for subject in acl["subjects"] for name in subject["usernames"]})
    users.write_text("".join(f"{name}:secret\n" for name in names))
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
        robot.subscribe(robot.keys.progress("vision"), collect)
        planner.wait_for_subscribers(planner.keys.robot_command())
        planner.publish(planner.keys.robot_command(), m.RobotCommand(command="execute", trajectory=trajectory()))
        wait_for(1)
        vision.publish(vision.keys.robot_command(), m.RobotCommand(command="stop"))
        # samples of one session arrive in order: once this one is in, the command would be too
        vision.publish(vision.keys.progress("vision"), m.Progress(service="vision", task="t", stage="s", step=0, total=1))
        wait_for(2)
    assert [type(r).__name__ for r in received] == ["RobotCommand", "Progress"]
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
IDENTITIES = ["tplfd-robot", "tplfd-planner", "tplfd-vision", "tplfd-learner", "tplfd-camera",
              "tplfd-recorder", "tplfd-operator", "tplfd-teacher"]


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
    make_certificates(folder, [SERVER_NAME, *IDENTITIES])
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


# --------------------------------------------------------------------------- per key, over mutual TLS
# key (under tplfd/<cell>/) -> the identities whose publications on it get through
OWNERS = {
    "robot/command": ("tplfd-planner",),
    "robot/stop": ("tplfd-operator", "tplfd-planner"),   # the stop alone (tplfd stop)
    "robot/state": ("tplfd-robot",),
    "robot/error": ("tplfd-robot",),
    "robot/teach/request": ("tplfd-robot",),
    "robot/teach/reply": ("tplfd-robot",),
    "demo/pick_place/0": ("tplfd-robot",),
    "alive/robot": ("tplfd-robot",),            # its own key (a put there is no token: see below)
    "planner/trajectory": ("tplfd-planner",),
    "planner/plan/reply": ("tplfd-planner",),
    "vision/features": ("tplfd-vision",),
    "vision/localise/reply": ("tplfd-vision",),
    "learner/model/pick_place": ("tplfd-learner",),
    "camera/image": ("tplfd-camera",),
    "recorder/error": ("tplfd-recorder",),
    "launch/error": ("tplfd-operator",),
}


class Collector:
    """A session (camera identity) that keeps every sample of the cell, each payload naming its
    sender, and answers ``camera/capture``: a sender's query there arrives after its puts (one
    link, in order), so once answered, every put of that sender that got through is in."""

    def __init__(self, bus: Bus) -> None:
        self.received: set[tuple[str, str]] = set()
        self.done: set[str] = set()
        self._lock = threading.Lock()
        self._entities = [bus.session.declare_subscriber(f"tplfd/{bus.keys.cell}/**", self._on_sample),
                          bus.session.declare_queryable(bus.keys.camera_capture(), self._on_query)]

    def _on_sample(self, sample) -> None:
        with self._lock:
            self.received.add((str(sample.key_expr).split("/", 2)[2], sample.payload.to_bytes().decode()))

    def _on_query(self, query) -> None:
        with self._lock:
            self.done.add(query.payload.to_bytes().decode())
        query.reply(query.key_expr, b"done")

    def close(self) -> None:
        for entity in self._entities:
            entity.undeclare()


def test_over_mutual_tls_each_key_gets_through_only_from_its_owner(certificates, loopback_endpoint, tmp_path):
    port = _port(loopback_endpoint)
    with zenoh.open(tls_router(port, certificates)), contextlib.ExitStack() as stack:
        collector = Collector(stack.enter_context(Bus(tls_client(port, "tplfd-camera", certificates, tmp_path))))
        senders = {name: stack.enter_context(Bus(tls_client(port, name, certificates, tmp_path)))
                   for name in IDENTITIES}
        for name, bus in senders.items():
            for key in OWNERS:
                bus.session.put(f"tplfd/{bus.keys.cell}/{key}", name.encode())
            replies = list(bus.session.get(bus.keys.camera_capture(), payload=name.encode(), timeout=5.0))
            assert [reply.ok.payload.to_bytes() for reply in replies] == [b"done"], name
        collector.close()
    assert collector.done == set(IDENTITIES)
    expected = {(key, name) for key, names in OWNERS.items() for name in names}
    forged = sorted(collector.received - expected)
    lost = sorted(expected - collector.received)
    assert not forged and not lost, f"got through from others: {forged}; refused from their owner: {lost}"


def test_over_mutual_tls_only_the_teacher_moves_the_arm_in_teach_mode_and_only_the_robot_answers(
        certificates, loopback_endpoint, tmp_path):
    port = _port(loopback_endpoint)
    asked: list[tuple[str, str]] = []

    def answer_as(name):
        def on_query(query):
            asked.append((name, query.payload.to_bytes().decode()))
            query.reply(query.key_expr, name.encode())
        return on_query

    with zenoh.open(tls_router(port, certificates)), contextlib.ExitStack() as stack:
        clients = {name: stack.enter_context(Bus(tls_client(port, name, certificates, tmp_path)))
                   for name in IDENTITIES}
        teach_key = clients["tplfd-robot"].keys.robot_teach()
        # the robot, and a forged teach-mode answerer (its own session: a session's own queries
        # reach its own queryables without the router)
        forger = stack.enter_context(Bus(tls_client(port, "tplfd-vision", certificates, tmp_path)))
        for name, bus in (("tplfd-robot", clients["tplfd-robot"]), ("forged tplfd-vision", forger)):
            stack.callback(bus.session.declare_queryable(teach_key, answer_as(name)).undeclare)
        answers = {name: sorted(reply.ok.payload.to_bytes().decode()
                                for reply in bus.session.get(teach_key, payload=name.encode(), timeout=1.0)
                                if reply.ok is not None)
                   for name, bus in clients.items() if name != "tplfd-robot"}
    assert answers == {name: ["tplfd-robot"] if name == "tplfd-teacher" else [] for name in answers}
    assert asked == [("tplfd-robot", "tplfd-teacher")]


def test_over_mutual_tls_a_forged_answer_to_the_planner_s_localise_query_is_refused(
        certificates, loopback_endpoint, tmp_path):
    """The planner moves the arm to where vision says the parts are: nobody else may answer."""
    port = _port(loopback_endpoint)
    with zenoh.open(tls_router(port, certificates)), contextlib.ExitStack() as stack:
        clients = {name: stack.enter_context(Bus(tls_client(port, name, certificates, tmp_path)))
                   for name in ("tplfd-planner", "tplfd-vision", "tplfd-camera", "tplfd-operator")}
        key = clients["tplfd-planner"].keys.localise()
        for name in ("tplfd-vision", "tplfd-camera", "tplfd-operator"):
            queryable = clients[name].session.declare_queryable(
                key, lambda query, name=name: query.reply(query.key_expr, name.encode()))
            stack.callback(queryable.undeclare)
        # the queryables' declarations reach the router asynchronously: ask until vision's answer
        # comes (a loaded machine took over 2 s), keeping every answer of every try
        answers: list[bytes] = []
        deadline = time.monotonic() + 20.0
        while b"tplfd-vision" not in answers and time.monotonic() < deadline:
            answers += [reply.ok.payload.to_bytes()
                        for reply in clients["tplfd-planner"].session.get(key, timeout=2.0) if reply.ok is not None]
    assert set(answers) == {b"tplfd-vision"}, answers


def test_over_mutual_tls_only_a_service_itself_holds_its_liveliness_token(certificates, loopback_endpoint, tmp_path):
    port = _port(loopback_endpoint)
    with zenoh.open(tls_router(port, certificates)), contextlib.ExitStack() as stack:
        clients = {name: stack.enter_context(Bus(tls_client(port, name, certificates, tmp_path)))
                   for name in ("tplfd-robot", "tplfd-vision", "tplfd-operator")}
        keys = clients["tplfd-operator"].keys
        for name, alive in (("tplfd-vision", keys.alive("robot")), ("tplfd-vision", keys.alive("vision")),
                            ("tplfd-robot", keys.alive("planner"))):   # the last two: not theirs
            stack.callback(clients[name].session.liveliness().declare_token(alive).undeclare)
        alive, deadline = [], time.monotonic() + 10.0      # a token reaches the router a moment after it is declared
        while alive != ["vision"] and time.monotonic() < deadline:
            alive = clients["tplfd-operator"].alive_services(timeout_s=1.0)
        assert alive == ["vision"]
