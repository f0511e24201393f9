"""A recorder process on a disk that fills up or is read-only, for real: its recording folder is
a small tmpfs in a mount namespace of its own (``unshare --user --mount``: no root needed, nothing
changes outside; the files are read through ``/proc/<pid>/root``). One clear error, no flood, the
process stays up and its status says why; when there is room again (or the folder is writable),
it records again in a new file of the series, and every sample it lacks lies in a reported gap."""

from __future__ import annotations

import contextlib
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from mcap.reader import make_reader

from tplfd.bus import messages as m
from tplfd.bus.examples import robot_state
from tplfd.bus.session import Bus, BusConfig, open_session, wait_for_services
from tplfd.record.gaps import GAP_METADATA

from service_cells import BusTap, free_endpoint
from test_recorder_faults import outside_gaps, reasons

IMAGE_KEY = "tplfd/test/camera/image"
STATE_KEY = "tplfd/test/robot/state"


def namespaces_work() -> bool:
    if shutil.which("unshare") is None or shutil.which("nsenter") is None:
        return False
    probe = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "true"], capture_output=True)
    return probe.returncode == 0


pytestmark = pytest.mark.skipif(not namespaces_work(), reason="needs unprivileged user and mount namespaces")


class OwnDisk:
    """The recorder's process id, its folder as seen from here, and the namespace's holder."""

    def __init__(self, holder: subprocess.Popen, folder: pathlib.Path, recorder: int) -> None:
        self.holder, self.folder, self.recorder = holder, folder, recorder
        self.view = pathlib.Path(f"/proc/{holder.pid}/root{folder}")

    def alive(self) -> bool:
        return pathlib.Path(f"/proc/{self.recorder}").exists()

    def make_writable(self) -> None:
        subprocess.run(["nsenter", "-t", str(self.holder.pid), "-U", "-m", "--preserve-credentials",
                        "mount", "-o", "remount,rw", str(self.folder)], check=True)

    def stop_recorder(self) -> None:
        os.kill(self.recorder, signal.SIGTERM)
        deadline = time.monotonic() + 20
        while self.alive():
            assert time.monotonic() < deadline, "the recorder did not stop on SIGTERM"
            time.sleep(0.05)


@contextlib.contextmanager
def recorder_on_own_disk(tmp_path, endpoint: str, size: int, filler: int = 0, read_only: bool = False):
    """A recorder writing ``folder/cell.mcap`` on a tmpfs of ``size`` bytes, ``filler`` of them
    taken by a file ``filler``; the namespace lives on after the recorder stops (to read the files)."""
    folder = tmp_path / "disk"
    folder.mkdir()
    pid_file = tmp_path / "recorder.pid"
    options = f"size={size}" + (",ro" if read_only else "")
    script = (f'mount -t tmpfs -o {options} tmpfs "$1" || exit 3; '
              + (f'head -c {filler} /dev/zero > "$1/filler"; ' if filler else "")
              + '"$2" -m tplfd_services.recorder --out "$1/cell.mcap" --endpoint "$3" --cell test '
                '--flush-s 0.1 & echo $! > "$4"; wait $!; sleep 600')
    holder = subprocess.Popen(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script, "sh",
                               str(folder), sys.executable, endpoint, str(pid_file)],
                              stdout=open(tmp_path / "recorder.log", "w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 20
        while not (pid_file.exists() and pid_file.read_text().strip()):
            assert holder.poll() is None and time.monotonic() < deadline, "the namespace did not start"
            time.sleep(0.02)
        disk = OwnDisk(holder, folder, int(pid_file.read_text()))
        yield disk
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(int(pid_file.read_text()), signal.SIGKILL)
        holder.kill()
        holder.wait()


def statuses(samples):
    return [m.decode(s.payload, m.RecorderStatus) for s in samples]


def wait_for_status(tap, recording: bool, timeout_s: float = 20.0) -> m.RecorderStatus:
    """The first status from now on that says ``recording``."""
    start = len(tap.samples)
    assert tap.wait_for(lambda s: any(x.recording == recording for x in statuses(s[start:])), timeout_s)
    return next(x for x in statuses(tap.samples[start:]) if x.recording == recording)


def wait_until_recording(bus, status) -> None:
    """Until the recorder has recorded a probe sample (its subscription is up: the test's own taps
    would satisfy ``wait_for_subscribers``)."""
    deadline = time.monotonic() + 20
    while not any(x.messages > 0 for x in statuses(status.samples)):
        assert time.monotonic() < deadline, "the recorder recorded nothing"
        bus.publish_bytes("tplfd/test/probe", b"probe", "text/plain")
        time.sleep(0.2)


def official(view: pathlib.Path, name: str):
    """(publish time -> payload of the images, publish times of the states, gaps) of one file."""
    with open(view / name, "rb") as stream:
        reader = make_reader(stream)
        images, states = {}, []
        for _, channel, message in reader.iter_messages():
            if channel.metadata.get("zenoh_key") == IMAGE_KEY:
                images[message.publish_time] = CompressedImage.FromString(message.data).data
            elif channel.topic == STATE_KEY:
                states.append(message.publish_time)
        gaps = [dict(r.metadata) for r in reader.iter_metadata() if r.name == GAP_METADATA]
    return images, states, gaps


@pytest.fixture
def bus_with_taps():
    endpoint = free_endpoint()
    config = BusConfig(endpoint=endpoint, cell="test")
    with open_session(BusConfig(endpoint=endpoint, mode="router")), Bus(config) as bus:
        yield bus, BusTap(bus, config.keys.error("recorder")), BusTap(bus, config.keys.status("recorder"))


def test_a_full_disk_gives_one_error_and_the_recorder_goes_on_when_there_is_room(tmp_path, bus_with_taps):
    bus, errors, status = bus_with_taps
    rng = np.random.default_rng(0)
    published: dict[int, bytes] = {}
    tap = BusTap(bus, IMAGE_KEY)

    def publish_images(n: int) -> None:
        for _ in range(n):
            # incompressible; under Zenoh's shared-memory threshold (3 kB), which a process in
            # another user namespace cannot map
            image = rng.bytes(2500)
            bus.publish_image(image, m.CameraImage(image_id="x", width=1, height=1, encoding="image/png", stamp=0.0))
            time.sleep(0.02)

    with recorder_on_own_disk(tmp_path, bus.config.endpoint, size=400_000, filler=300_000) as disk:
        wait_for_services(bus, ["recorder"], timeout_s=30)
        wait_until_recording(bus, status)
        publish_images(80)                                   # 200 kB: more than the 100 kB left
        stopped = wait_for_status(status, recording=False)
        publish_images(60)                                   # 1.2 s more on a full disk
        time.sleep(0.5)
        assert len(errors.samples) == 1 and disk.alive()
        assert "recording stopped" in reasons(errors.samples)[0] and "No space left" in reasons(errors.samples)[0]
        assert "No space left" in stopped.problem and stopped.file == ""
        (disk.view / "filler").unlink()                      # room again
        again = wait_for_status(status, recording=True)
        publish_images(20)
        time.sleep(0.5)
        disk.stop_recorder()
        assert len(errors.samples) == 2 and "recording again" in reasons(errors.samples)[1]
        assert again.file.endswith("cell_1.mcap") and again.not_recorded >= 60
        published = {s.publish_time_ns: s.payload for s in tap.samples}
        first, _, _ = official(disk.view, "cell.mcap")       # recovered after the failure
        second, _, gaps = official(disk.view, "cell_1.mcap")
    recorded = {**first, **second}
    assert len(recorded) == len(first) + len(second) and all(published[t] == recorded[t] for t in recorded)
    missing = sorted(set(published) - set(recorded))
    assert len(first) >= 5 and len(second) >= 20 and len(missing) >= again.not_recorded
    assert outside_gaps(missing, gaps) == []
    print(f"full disk: published {len(published)} images, recorded {len(first)} + {len(second)}, "
          f"not recorded {again.not_recorded} while failing, {len(missing) - again.not_recorded} lost "
          f"with the unflushed end; errors: {len(errors.samples)}")


def test_a_read_only_folder_gives_one_error_and_the_recorder_stays_up_until_it_can_write(tmp_path, bus_with_taps):
    bus, errors, status = bus_with_taps
    tap = BusTap(bus, STATE_KEY)
    with recorder_on_own_disk(tmp_path, bus.config.endpoint, size=1_000_000, read_only=True) as disk:
        wait_for_services(bus, ["recorder"], timeout_s=30)
        stopped = wait_for_status(status, recording=False)
        bus.wait_for_subscribers(STATE_KEY)
        for i in range(200):
            bus.publish(STATE_KEY, robot_state(t=float(i)))
            time.sleep(0.01)
        time.sleep(3.5)                                      # retries after 1 s and 2 s: no new error
        assert len(errors.samples) == 1 and disk.alive()
        assert "Read-only file system" in reasons(errors.samples)[0] and "Read-only" in stopped.problem
        assert list(disk.view.iterdir()) == []               # no file was left behind
        disk.make_writable()
        again = wait_for_status(status, recording=True)
        writable_at = time.time_ns()
        for i in range(100):
            bus.publish(STATE_KEY, robot_state(t=float(i)))
            time.sleep(0.01)
        time.sleep(0.5)
        disk.stop_recorder()
        published = [s.publish_time_ns for s in tap.samples]
        _, states, gaps = official(disk.view, "cell.mcap")
    about_writing = [r for r in reasons(errors.samples) if "gap in the recording" not in r]
    assert again.not_recorded >= 200 and len(about_writing) == 2 and "recording again" in about_writing[1]
    assert [t for t in published if t > writable_at] == states[-100:] and len(states) == 100
    assert gaps and "Read-only file system" in gaps[0]["cause"]
