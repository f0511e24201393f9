"""A learner killed with SIGKILL and restarted by the launcher reloads its demonstrations, the
features of their images and the images themselves from ``<models>/demonstrations`` and trains as
before (real processes). The parts are plain (one matte colour, no keypoints): the learner finds
their outline frames in the demonstration images it received on camera/image, as ``tplfd teach``
does in one process (issue 10), and again in the images it stored."""

import os
import signal
import time

from tplfd.bus import messages as m
from tplfd.bus.session import Bus
from tplfd.sim import CellConfig
from tplfd.tools.simulated_cell import SimulatorFeed, teach_over_bus

from service_cells import CELL, SEED, TASK, TEACH_CONFIG, BusTap, launched_cell

KEY = f"tplfd/{CELL}"
N = 4
PLAIN = SimulatorFeed(cell=CellConfig(look="plain"))


def test_a_killed_learner_restores_its_demonstrations_and_trains_without_them_being_sent_again(tmp_path):
    with launched_cell(tmp_path, services=("vision", "learner")) as cell, Bus(cell.bus_config) as bus:
        tap = BusTap(bus, f"{KEY}/learner/**")
        before, _ = teach_over_bus(bus, TASK, N, SEED, TEACH_CONFIG, timeout_s=120.0, feed=PLAIN)
        assert before.summary["outlines"] >= 2 and not before.summary["warnings"]
        assert all(name.startswith("outline") for name in before.summary["relevant"])   # no keypoint frame
        stored = sorted(p.name for p in (cell.models / "demonstrations" / TASK).iterdir())
        assert stored == [f"{i}.json" for i in range(N)]
        assert len(list((cell.models / "demonstrations" / "features").iterdir())) == N
        assert len(list((cell.models / "demonstrations" / "images").glob("*.png"))) == N

        old = cell.launcher.pid("learner")
        os.kill(old, signal.SIGKILL)
        deadline = time.monotonic() + 30.0
        while cell.launcher.pid("learner") in (None, old) or cell.launcher.restarts("learner") != 1:
            assert time.monotonic() < deadline, cell.output_tail()
            time.sleep(0.05)
        assert "learner" in cell.launcher.wait_until_up(timeout_s=30.0, services=["learner"])

        def restored() -> list[str]:
            return [p.message for p in (m.decode(s.payload, m.Progress) for s in tap.on(f"{KEY}/learner/progress"))
                    if p.stage == "restore"]
        assert tap.wait_for(lambda _: len(restored()) == 1)
        assert (f"{N} demonstrations ({TASK} {list(range(N))}), features of {N} of their images, {N} of the "
                "images themselves") in restored()[0]
        after = bus.query(bus.keys.train(), m.TrainRequest(task=TASK, config=TEACH_CONFIG), m.TrainReply,
                          timeout_s=120.0)
        assert after.n_demonstrations == N
        assert after.summary["relevant"] == before.summary["relevant"]
        assert after.summary["outlines"] == before.summary["outlines"]
        tap.close()
