"""The inspection commands and the router command, run as the CLI runs them, on a real bus."""

import contextlib
import signal
import subprocess
import sys
import threading
import time

from tplfd import cli
from tplfd.bus import messages as m
from tplfd.bus.examples import example_messages, robot_state
from tplfd.bus.service import Service
from tplfd.bus.session import Bus, router_answers
from tplfd.record.reader import read_samples


@contextlib.contextmanager
def publishing(bus_config, period_s=0.01):
    """Publish robot states, an image and an ImageFeatures message until the block ends."""
    stop = threading.Event()
    features = example_messages()[2]
    meta = m.CameraImage(image_id="im", width=8, height=6, encoding="image/jpeg", stamp=0.0)

    def loop():
        with Bus(bus_config) as bus:
            i = 0
            while not stop.is_set():
                bus.publish(bus.keys.robot_state(), robot_state(t=float(i)))
                bus.publish(bus.keys.vision_features(), features)
                bus.publish_image(b"\xff\xd8jpeg", meta)
                i += 1
                stop.wait(period_s)
    thread = threading.Thread(target=loop)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def bus_args(config):
    return ["--endpoint", config.endpoint, "--cell", config.cell]


def test_echo_decodes_messages_and_summarises_images_and_arrays(bus_config, capsys):
    with publishing(bus_config):
        assert cli.main(["echo", "tplfd/test/robot/state", "--count", "2", *bus_args(bus_config)]) == 0
        assert cli.main(["echo", "tplfd/test/vision/features", "--count", "1", *bus_args(bus_config)]) == 0
        assert cli.main(["echo", "tplfd/test/camera/image", "--count", "1", *bus_args(bus_config)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4
    assert lines[0].startswith('tplfd/test/robot/state {"schema": "tplfd.RobotState/1"')
    assert '"descriptors": "<float32 (3, 128)>"' in lines[2]
    assert lines[3] == "tplfd/test/camera/image image/jpeg 6 bytes image_id=im 8x6 stamp=0.0"


def test_echo_with_timeout_and_no_traffic_fails(bus_config):
    assert cli.main(["echo", "tplfd/test/nothing", "--count", "1", "--timeout", "0.1",
                     *bus_args(bus_config)]) == 1


def test_list_shows_live_services_and_published_keys(bus_config, capsys):
    with Service("planner", bus_config), Service("robot", bus_config), publishing(bus_config):
        assert cli.main(["list", "--window", "0.2", *bus_args(bus_config)]) == 0
    out = capsys.readouterr().out
    assert "services in cell test: planner, robot" in out
    assert "tplfd/test/robot/state  application/json;tplfd.RobotState/1" in out
    assert "tplfd/test/camera/image  image/jpeg" in out


def test_list_schemas_prints_every_schema(capsys):
    assert cli.main(["list", "--schemas", "--markdown"]) == 0
    out = capsys.readouterr().out
    assert all(f"## `{cls.schema_name()}`" in out for cls in m.MESSAGE_TYPES)


def test_hz_reports_a_window_of_the_published_rate(bus_config, capsys):
    with publishing(bus_config):
        assert cli.main(["hz", "tplfd/test/robot/state", "--window", "0.3", "--windows", "2",
                         *bus_args(bus_config)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and all(line.startswith("tplfd/test/robot/state: ") for line in lines)
    assert int(lines[1].split(": ")[1].split()[0]) > 0     # messages were counted in the window


def test_bad_key_expression_is_a_clean_error(bus_config, capsys):
    assert cli.main(["replay", "x.mcap", "--keys", "a//b", *bus_args(bus_config)]) == 2
    assert "not a Zenoh key expression" in capsys.readouterr().err


def test_router_command_serves_until_sigint(loopback_endpoint):
    router = subprocess.Popen([sys.executable, "-m", "tplfd.cli", "router", "--listen", loopback_endpoint],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert "listening on " + loopback_endpoint in router.stdout.readline()
        assert router_answers(loopback_endpoint)
        router.send_signal(signal.SIGINT)
        assert router.wait(10) == 0
    finally:
        if router.poll() is None:
            router.kill()
    assert not router_answers(loopback_endpoint, timeout_s=0.2)


def test_record_and_replay_commands_round_trip(bus_config, tmp_path):
    log = tmp_path / "cmd.mcap"
    recorder = subprocess.Popen([sys.executable, "-m", "tplfd.cli", "record", "--out", str(log),
                                 *bus_args(bus_config)], stdout=subprocess.PIPE, text=True)
    try:
        assert recorder.stdout.readline().startswith("recording tplfd/test/**")
        with Bus(bus_config) as bus:
            bus.wait_for_subscribers(bus.keys.robot_state())
            for i in range(5):
                bus.publish(bus.keys.robot_state(), robot_state(t=float(i)))
            time.sleep(0.2)
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(10) == 0
        assert recorder.stdout.read().startswith("5 samples in ")
    finally:
        if recorder.poll() is None:
            recorder.kill()
    got = []
    with Bus(bus_config) as bus:
        bus.subscribe(bus.keys.robot_state(), got.append)
        assert cli.main(["replay", str(log), "--fast", *bus_args(bus_config)]) == 0
        deadline = time.monotonic() + 5
        while len(got) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
    assert [s.payload for s in got] == [s.payload for s in read_samples(log)]
