"""The launcher: the cell file, then real processes on a loopback router (restart of a killed
service with its liveliness token back and the crash reported, giving up on a crash loop, a
clean stop of everything it started)."""

import dataclasses
import io
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import pytest
from mcap.reader import make_reader

from tplfd.bus import messages as m
from tplfd.bus.session import Bus, BusConfig, open_session, router_answers
from tplfd.bus.service import Service
from tplfd.errors import BusError, InputError
from tplfd.launch import Deployment, Launcher, ServiceSpec, SupervisorConfig, load_cell_config

CELL_FILE = pathlib.Path(__file__).resolve().parents[2] / "deploy" / "cell.toml"


def test_the_deployment_file_lists_every_service():
    cell = load_cell_config(CELL_FILE)
    assert [s.name for s in cell.services] == ["recorder", "robot", "camera", "vision", "learner", "planner"]
    assert all(s.module == f"tplfd_services.{s.name}" for s in cell.services)
    assert cell.bus.endpoint == "tcp/127.0.0.1:7447" and cell.bus.cell == "cell1"
    assert cell.service("robot").subscribes == ("robot/command", "robot/stop")
    assert cell.service("planner").asks == ("vision/localise",)


def test_options_become_command_line_arguments():
    spec = ServiceSpec("recorder", "tplfd_services.recorder",
                       options={"out": "a.mcap", "rotate-mb": 2, "no-foxglove": True, "x": False,
                                "keys": ["k1", "k2"]})
    assert spec.arguments() == ["--out", "a.mcap", "--rotate-mb", "2", "--no-foxglove",
                                "--keys", "k1", "--keys", "k2"]
    command = spec.command(BusConfig(endpoint="tcp/127.0.0.1:9", cell="c2"))
    assert command[1:7] == ["-m", "tplfd_services.recorder", "--endpoint", "tcp/127.0.0.1:9",
                            "--cell", "c2"]


@pytest.mark.parametrize("text, problem", [
    ("[bus]\nendpiont = 'tcp/127.0.0.1:7447'\n", r"\[bus\]: unknown key\(s\) \['endpiont'\]"),
    ("[services.robot]\noptions = {}\n", r"\[services.robot\] has no module"),
    ("[services.robot]\nmodule = 'tplfd services'\n", "not a dotted module name"),
    ("[supervisor]\nmax_restarts_per_minute = -1\n", "max_restarts_per_minute must be an integer >= 0"),
    ("[bus\n", "not valid TOML"),
])
def test_a_bad_cell_file_names_the_file_and_the_problem(tmp_path, text, problem):
    path = tmp_path / "cell.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=problem) as raised:
        load_cell_config(path)
    assert str(path) in str(raised.value)


def test_unknown_or_missing_services_are_refused_before_anything_starts():
    cell = Deployment(services=(ServiceSpec("ghost", "tplfd_services.no_such_service"),))
    with pytest.raises(InputError, match="tplfd_services.no_such_service is not installed"):
        Launcher(cell)
    with pytest.raises(InputError, match="'robot' is not in the cell"):
        Launcher(cell, services=["robot"])


class Output(io.StringIO):
    """The launcher's output, readable while it runs."""

    def wait_for(self, text: str, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while text not in self.getvalue():
            assert time.monotonic() < deadline, self.getvalue()[-2000:]
            time.sleep(0.05)


def test_a_killed_service_is_restarted_and_reported_and_stop_ends_everything(loopback_endpoint, tmp_path):
    recording = tmp_path / "cell.mcap"
    cell = dataclasses.replace(load_cell_config(CELL_FILE),
                               bus=BusConfig(endpoint=loopback_endpoint, cell="test"))
    recorder = dataclasses.replace(cell.service("recorder"), options={"out": str(recording)})
    cell = dataclasses.replace(cell, services=(recorder, cell.service("robot")))
    output = Output()
    errors: list[m.Error] = []
    arrived = threading.Event()

    with Launcher(cell, output=output) as launcher:
        assert launcher.started_router  # nothing answered on the fresh endpoint
        assert launcher.wait_until_up(timeout_s=30.0) == ["recorder", "robot"]
        with Bus(cell.bus) as bus:
            bus.subscribe(bus.keys.error("launch"),
                          lambda sample: (errors.append(m.decode(sample.payload)), arrived.set()))
            first = launcher.pid("robot")
            os.kill(first, signal.SIGKILL)
            assert arrived.wait(10.0)
            assert launcher.wait_until_up(timeout_s=30.0) == ["recorder", "robot"]
            assert launcher.pid("robot") not in (None, first)
            assert launcher.restarts("robot") == 1
        assert errors[0].service == "launch" and errors[0].key == "robot"
        assert "killed by SIGKILL" in errors[0].reason
        output.wait_for("[robot] INFO")
        pids = [launcher.pid(name) for name in ("router", "recorder", "robot")]

    assert "[launch] robot was killed by SIGKILL; restarting" in output.getvalue()
    assert "[router] tplfd router" in output.getvalue()
    assert "did not stop within" not in output.getvalue()  # SIGTERM was enough for everyone
    assert [launcher.pid(name) for name in ("router", "recorder", "robot")] == [None] * 3
    assert all(pid is not None for pid in pids)
    assert not router_answers(loopback_endpoint)
    # the recorder was stopped cleanly: its file is complete and holds the robot's state
    with open(recording, "rb") as stream:
        topics = {channel.topic for channel in make_reader(stream).get_summary().channels.values()}
    assert "tplfd/test/robot/state" in topics and "tplfd/test/launch/error" in topics


def test_a_killed_router_is_restarted_and_the_services_and_the_recording_go_on(loopback_endpoint, tmp_path):
    recording = tmp_path / "cell.mcap"
    cell = dataclasses.replace(load_cell_config(CELL_FILE), bus=BusConfig(endpoint=loopback_endpoint, cell="test"))
    recorder = dataclasses.replace(cell.service("recorder"), options={"out": str(recording)})
    cell = dataclasses.replace(cell, services=(recorder, cell.service("robot")))
    output = Output()
    states = threading.Semaphore(0)

    with Launcher(cell, output=output) as launcher:
        assert launcher.wait_until_up(timeout_s=30.0) == ["recorder", "robot"]
        first = launcher.pid("router")
        os.kill(first, signal.SIGKILL)
        output.wait_for("[launch] router was killed by SIGKILL; restarting")
        deadline = time.monotonic() + 20.0
        while not router_answers(loopback_endpoint, timeout_s=0.2):
            assert time.monotonic() < deadline, output.getvalue()[-2000:]
        back_at = time.time()
        assert launcher.pid("router") not in (None, first)
        with Bus(cell.bus) as bus:                  # the services found the new router by themselves
            bus.subscribe(bus.keys.robot_state(), lambda sample: states.release())
            assert all(states.acquire(timeout=10.0) for _ in range(20))
            assert sorted(bus.alive_services(timeout_s=2.0)) == ["recorder", "robot"]
        assert launcher.restarts("router") == 1 and launcher.restarts("robot") == 0

    with open(recording, "rb") as stream:
        after = [message.log_time for _, channel, message in make_reader(stream).iter_messages()
                 if channel.topic == "tplfd/test/robot/state" and message.log_time > back_at * 1e9]
    assert len(after) >= 10                         # recorded through the new router


def test_a_service_already_running_in_the_cell_is_not_started_twice(loopback_endpoint):
    bus = BusConfig(endpoint=loopback_endpoint, cell="test")
    cell = Deployment(bus=bus, services=(ServiceSpec("robot", "tplfd_services.robot"),))
    with open_session(BusConfig(endpoint=loopback_endpoint, mode="router")), Service("robot", bus):
        with pytest.raises(BusError, match=r"services \['robot'\] already run in cell 'test'"):
            with Launcher(cell, output=Output()):
                pass


def test_a_crash_loop_is_given_up_after_the_restart_limit(loopback_endpoint):
    # json.tool rejects the bus options at once (exit 2): a child that crashes on every start
    crasher = ServiceSpec("crasher", "json.tool")
    cell = Deployment(bus=BusConfig(endpoint=loopback_endpoint, cell="test"), services=(crasher,),
                      supervisor=SupervisorConfig(restart_backoff_s=0.01, max_restarts_per_minute=2))
    output = Output()
    with open_session(BusConfig(endpoint=loopback_endpoint, mode="router")):
        with Launcher(cell, output=output) as launcher:
            assert not launcher.started_router  # the router that answers is used
            output.wait_for("left down", timeout_s=20.0)
            assert launcher.failed() == ["crasher"] and launcher.restarts("crasher") == 2
            assert launcher.up() == []
    assert output.getvalue().count("crasher exited with code 2") == 3


LAUNCH_AND_WAIT = """
import dataclasses, sys, time
from tplfd.bus.session import BusConfig
from tplfd.launch import Launcher, load_cell_config
cell = load_cell_config(sys.argv[1])
recorder = dataclasses.replace(cell.service("recorder"), options={"out": sys.argv[3]})
cell = dataclasses.replace(cell, bus=BusConfig(endpoint=sys.argv[2], cell="test"), services=(recorder,))
with Launcher(cell, output=sys.stderr) as launcher:
    assert launcher.wait_until_up(timeout_s=60.0) == ["recorder"]
    print(launcher.pid("router"), launcher.pid("recorder"), flush=True)
    time.sleep(600)
"""


def test_the_children_of_a_killed_launcher_stop_themselves(loopback_endpoint, tmp_path):
    """The launcher killed with SIGKILL (no stop: an interrupted test, a killed terminal): its
    router and recorder notice it is gone and stop; the recorder closes a complete file."""
    launcher = subprocess.Popen([sys.executable, "-c", LAUNCH_AND_WAIT, str(CELL_FILE), loopback_endpoint,
                                 str(tmp_path / "cell.mcap")], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                text=True)
    children: list[int] = []
    try:
        children += [int(pid) for pid in launcher.stdout.readline().split()]
        assert len(children) == 2, "the launcher did not start its router and recorder"
        os.kill(launcher.pid, signal.SIGKILL)
        launcher.wait(10)
        deadline = time.monotonic() + 30.0
        while any(_running(pid) for pid in children):
            assert time.monotonic() < deadline, f"still running after their launcher died: {children}"
            time.sleep(0.1)
    finally:
        for pid in children:
            if _running(pid):
                os.kill(pid, signal.SIGKILL)
    with open(tmp_path / "cell.mcap", "rb") as stream:
        assert make_reader(stream).get_summary() is not None      # closed cleanly: summary written


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie is not: it has exited)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
