"""TRAJ.csv / TRAJ.json round trip and the ``tplfd plan`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tplfd.cli import main
from tplfd.errors import InputError
from tplfd.demos import load_path_csv, write_path_csv as save_path_csv
from tplfd.motion.files import load_trajectory, save_trajectory

TRAJECTORY_HEADER = "t,q1,q2,q3,q4,q5,q6,x,y,z,g"


def test_trajectory_files_round_trip(trajectory, tmp_path):
    csv_path, json_path = save_trajectory(trajectory, tmp_path / "TRAJ.csv")
    assert csv_path.read_text().splitlines()[0] == TRAJECTORY_HEADER
    meta = json.loads(json_path.read_text())
    assert {len(meta["limits"][k]) for k in ("velocity", "acceleration", "jerk")} == {6}
    assert meta["limits"]["tool_speed"] == trajectory.limits.tool_speed == 0.5     # m/s
    assert meta["duration"] == pytest.approx(trajectory.duration)
    loaded = load_trajectory(csv_path)
    np.testing.assert_allclose(loaded.q, trajectory.q, atol=1e-9)
    np.testing.assert_allclose(loaded.tool, trajectory.tool, atol=1e-9)
    np.testing.assert_array_equal(loaded.g, trajectory.g)
    assert loaded.limits == trajectory.limits
    assert loaded.max_deviation == pytest.approx(trajectory.max_deviation)
    # The files hold no derivatives: the loaded velocities are finite differences.
    assert np.abs(loaded.qd - trajectory.qd).max() < 1e-3


def test_path_csv_errors_name_the_file(tmp_path):
    bad = tmp_path / "PATH.csv"
    bad.write_text("t,x,y,z\n0,0.5,0,0.1\n")
    with pytest.raises(InputError, match="PATH.csv: header must be t,x,y,z,g"):
        load_path_csv(bad)
    with pytest.raises(InputError, match="cannot read"):
        load_path_csv(tmp_path / "absent.csv")


def test_plan_writes_the_trajectory_and_plot(path, tmp_path, capsys):
    save_path_csv(tmp_path / "PATH.csv", path)
    out = tmp_path / "out" / "TRAJ.csv"
    code = main(["plan", str(tmp_path / "PATH.csv"), "--out", str(out), "--tool-offset", "0,0,0",
                 "--plot", str(tmp_path / "traj.png")])
    assert code == 0
    assert "max path deviation" in capsys.readouterr().out
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(np.diff(table[:, 0]), 1 / 500, atol=1e-9)
    np.testing.assert_allclose(table[-1, 7:10], path[-1, 1:4], atol=1e-6)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["max_path_deviation"] <= 0.002
    assert meta["duration"] >= meta["lower_bound"] > 0
    assert (tmp_path / "traj.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_refuses_an_unreachable_path_and_writes_nothing(path, tmp_path, capsys):
    bad = path.copy()
    bad[23, 2] = 1.4
    save_path_csv(tmp_path / "PATH.csv", bad)
    out = tmp_path / "TRAJ.csv"
    assert main(["plan", str(tmp_path / "PATH.csv"), "--out", str(out)]) == 2
    assert "path row 23" in capsys.readouterr().err
    assert not out.exists() and not out.with_suffix(".json").exists()
