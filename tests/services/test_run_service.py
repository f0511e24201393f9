"""Every service's ``__main__`` is one ``run_service()`` (tplfd.bus.service): the bus options include
--connect, and a TplfdError (here: no router) ends the process with status 2 and one line naming the
service, never a traceback."""

import socket
import subprocess
import sys

import pytest

from tplfd.bus.session import Bus, BusConfig, open_session, wait_for_services
from tplfd.launch import load_cell_config

from service_cells import CELL_FILE

SERVICES = [spec.name for spec in load_cell_config(CELL_FILE).services]     # the cell file's one list


def free_endpoint() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{sock.getsockname()[1]}"


@pytest.mark.slow
@pytest.mark.parametrize("service", SERVICES)
def test_no_router_is_one_line_naming_the_service_and_status_2(service, tmp_path):
    options = ["--out", str(tmp_path / "r.mcap")] if service == "recorder" else []
    done = subprocess.run([sys.executable, "-m", f"tplfd_services.{service}", "--endpoint", free_endpoint(), *options],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if not line.startswith("INFO")]
    assert errors[-1].startswith(f"{service}: error: no Zenoh router answers on tcp/127.0.0.1:")
    assert "Traceback" not in done.stderr


def test_connect_overrides_the_endpoint(tmp_path):
    endpoint = free_endpoint()
    with open_session(BusConfig(endpoint=endpoint, mode="router")):
        config = BusConfig(endpoint=endpoint, cell="test")
        recorder = subprocess.Popen([sys.executable, "-m", "tplfd_services.recorder", "--out", str(tmp_path / "r.mcap"),
                                     "--endpoint", free_endpoint(), "--connect", endpoint, "--cell", "test"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            with Bus(config) as bus:
                wait_for_services(bus, ["recorder"], timeout_s=30)
        finally:
            recorder.terminate()
            assert recorder.wait(20) == 0, recorder.stderr.read()
