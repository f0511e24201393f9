"""The numbered scripts of examples/ and the README's Python snippets run, each checked on what it
printed or returned: on a real router where they need one, on a real recording."""

import importlib.util
import pathlib
import re
import threading
import time

import numpy as np
import pytest

from tplfd.bus.examples import robot_state
from tplfd.bus.service import Publication, Service
from tplfd.bus.session import Bus
from tplfd.model import TaskModel
from tplfd.record.recorder import Recorder
from tplfd.record.writer import RecordConfig

ROOT = pathlib.Path(__file__).resolve().parents[2]


def example(name: str):
    """The module of examples/<name>.py."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def readme_snippets() -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), flags=re.S)


@pytest.fixture
def robot_publishing(bus_config):
    """A robot service on the router publishing robot/state at 100 Hz."""
    with Service("robot", bus_config) as robot:
        robot.every(0.01, lambda _: [Publication(robot.keys.robot_state(), robot_state(t=time.monotonic()))])
        yield bus_config


def test_every_example_is_numbered_and_documented():
    scripts = sorted(p.name for p in (ROOT / "examples").glob("*.py"))
    assert scripts and all(re.fullmatch(r"\d\d_[a-z_]+\.py", name) for name in scripts)
    assert all(example(name[:-3]).__doc__ for name in scripts)


def test_learn_from_arrays_reproduces_a_held_out_demonstration(capsys):
    error = example("01_learn_from_arrays").main([])
    assert error < 0.02
    assert "held-out demonstration reproduced" in capsys.readouterr().out


def test_plan_a_path_follows_it_within_the_tolerance():
    trajectory = example("02_plan_a_path").main([])
    assert trajectory.duration > 0 and trajectory.max_deviation < 0.005
    assert np.allclose(trajectory.tool[-1], [0.5, 0.0, 0.15], atol=0.005)


@pytest.mark.slow
def test_teach_a_folder_writes_a_model_that_loads_back(tmp_path, capsys):
    out = tmp_path / "model.json"
    model, report = example("05_teach_a_folder").main([str(tmp_path / "demos"), "--demos", "4", "--out", str(out)])
    assert (tmp_path / "demos" / "demo_04.csv").exists() and not (tmp_path / "demos" / "demo_05.csv").exists()
    loaded = TaskModel.load(out)
    assert [f.name for f in loaded.frames] == [f.name for f in model.frames] == report.relevant
    assert loaded.task == "pick_place" and len(report.relevant) == 2
    assert "relevant frames" in capsys.readouterr().out


def test_a_plain_zenoh_client_reads_the_robot_state(robot_publishing):
    states = example("03_subscribe_plain_zenoh").main(["--connect", robot_publishing.endpoint, "--cell", "test",
                                                       "--count", "3"])
    assert [s["schema"] for s in states] == ["tplfd.RobotState/1"] * 3
    assert states[0]["t"] < states[-1]["t"]


def test_replay_a_log_counts_what_a_recording_holds(robot_publishing, tmp_path, capsys):
    out = tmp_path / "run.mcap"
    with Recorder(robot_publishing, RecordConfig(out=str(out))) as recorder:
        deadline = time.monotonic() + 10
        while recorder.writer.message_count < 20:
            assert time.monotonic() < deadline
            time.sleep(0.02)
    counts = example("04_replay_a_log").main([str(out)])
    assert counts["tplfd/test/robot/state"] >= 20 and counts["/robot_description"] == 1
    assert "robot states:" in capsys.readouterr().out


def test_every_readme_snippet_is_one_the_tests_run():
    """Each Python snippet of the README carries the marker by which one test below picks it."""
    markers = ("import json, zenoh", "TPGMM(n_components=8)", "load_demo_folder")
    assert [sum(marker in snippet for marker in markers) for snippet in readme_snippets()] == [1] * len(markers)


def test_the_readme_s_plain_zenoh_client_runs(robot_publishing, capsys):
    snippet = next(s for s in readme_snippets() if "import json, zenoh" in s)
    snippet = snippet.replace("tcp/127.0.0.1:7447", robot_publishing.endpoint).replace("tplfd/cell1/", "tplfd/test/")
    exec(compile(snippet, "README.md", "exec"), {})
    t, *_ = capsys.readouterr().out.split(" ", 1)
    assert float(t) > 0


def test_the_readme_s_library_example_runs(capsys):
    snippet = next(s for s in readme_snippets() if "TPGMM(n_components=8)" in s)
    exec(compile(snippet, "README.md", "exec"), {})
    converged, error = capsys.readouterr().out.split()
    assert converged == "True" and float(error) < 0.05   # metres, on a demonstration it was fitted to


@pytest.mark.slow
def test_the_readme_s_folder_flow_runs(tmp_path, monkeypatch, capsys):
    snippet = next(s for s in readme_snippets() if "load_demo_folder" in s)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(snippet, "README.md", "exec"), scope)
    assert scope["path"].shape[1] in (5, 6) and len(scope["path"]) > 100   # t, x, y, z, g (+ the tool's yaw)
    assert set(np.unique(scope["path"][:, 4])) <= {0.0, 1.0}
    assert "relevant frames" in capsys.readouterr().out
