"""``tplfd demo`` as a user runs it: the command launches the cell of deploy/cell.toml itself (on a
free loopback router), the camera service captures every demonstration and the new scene, the
scripted demonstrator teaches through the robot's teach mode (``CellFeed``), the learner trains, the
planner plans and the simulated UR5 executes; the recording is read back with the official reader.

The service tests' ``taught_session`` publishes the demonstrations itself (``SimulatorFeed``); this
is the one test of the path the demo takes through the hardware layer's interfaces (issue 9)."""

import collections
import subprocess
import sys

import pytest
from mcap.reader import make_reader

from service_cells import free_endpoint


@pytest.mark.slow
def test_tplfd_demo_teaches_through_the_camera_service_and_the_robots_teach_mode(tmp_path):
    record = tmp_path / "demo.mcap"
    command = [sys.executable, "-c", "import sys; from tplfd.cli import main; sys.exit(main())", "demo",
               "--task", "pick_place", "--endpoint", free_endpoint(), "--record", str(record), "--no-hands"]
    run = subprocess.run(command, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert run.returncode == 0, (run.stdout[-2000:], run.stderr[-3000:])
    assert "task outcome in the simulated cell: cube placed" in run.stdout, run.stdout[-2000:]
    assert (tmp_path / "demo-after.png").stat().st_size > 0 and (tmp_path / "demo.png").stat().st_size > 0
    with open(record, "rb") as stream:
        counts = collections.Counter("/".join(channel.topic.split("/")[2:])
                                     for _, channel, _ in make_reader(stream).iter_messages()
                                     if channel.topic.startswith("tplfd/"))
    # five demonstrations published by the robot after way points taught through its teach mode, six
    # captures answered by the camera service (five demonstrations and the new scene), one trajectory
    assert sorted(k for k in counts if k.startswith("demo/")) == [f"demo/pick_place/{n}" for n in range(5)]
    assert counts["robot/teach/reply"] > 100 and counts["robot/teach/reply"] == counts["robot/teach/request"]
    assert counts["camera/capture/reply"] == 6 and counts["camera/image#attachment"] == 6
    assert counts["planner/trajectory"] == 1 and counts["robot/command"] >= 1
