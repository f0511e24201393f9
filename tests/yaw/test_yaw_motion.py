"""The UR5 follows the path's yaw: IK on position and yaw, joint path and timing with the wrist's turn."""

import numpy as np
import pytest

from tplfd.errors import UnreachableError
from tplfd.motion import MotionConfig, UR5Kinematics, plan_trajectory


@pytest.fixture(scope="module")
def kinematics():
    return UR5Kinematics()


def _path(yaw_end: float, n: int = 31, move: float = 0.2) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    yaw = yaw_end * (3 * s**2 - 2 * s**3)
    return np.column_stack([3 * s, 0.45 + move * s, -0.1 + move * s, np.full(n, 0.15), s >= 0.5, yaw])


def _yaws(kinematics, Q):
    return np.array([kinematics.yaw_of(kinematics.fk(q)[1]) for q in Q])


def test_ik_puts_the_tool_at_the_point_turned_by_the_yaw(kinematics):
    for yaw in (-2.5, -0.7, 0.0, 1.3, 3.0):
        q = kinematics.ik([0.5, 0.05, 0.1], yaw=yaw)
        position, rotation = kinematics.fk(q)
        np.testing.assert_allclose(position, [0.5, 0.05, 0.1], atol=1e-8)
        assert abs(np.angle(np.exp(1j * (kinematics.yaw_of(rotation) - yaw)))) < 1e-7
        np.testing.assert_allclose(rotation[:, 2], [0, 0, -1], atol=1e-8)      # still pointing down


def test_trajectory_tracks_the_yaw_and_the_wrist_turns_the_shortest_way(kinematics):
    path = _path(1.2)
    trajectory = plan_trajectory(path, kinematics=kinematics)
    yaw = np.unwrap(_yaws(kinematics, trajectory.q))
    assert abs(yaw[0]) < 1e-6 and abs(yaw[-1] - 1.2) < 1e-6
    plain = plan_trajectory(path[:, :5], kinematics=kinematics)
    np.testing.assert_allclose(_yaws(kinematics, plain.q), 0.0, atol=1e-6)
    wrist = (trajectory.q[-1, 5] - trajectory.q[0, 5]) - (plain.q[-1, 5] - plain.q[0, 5])
    assert abs(abs(wrist) - 1.2) < 1e-3                      # the last joint turns by the yaw only


def test_a_turn_on_the_spot_takes_time(kinematics):
    path = _path(2.0, move=0.0)
    trajectory = plan_trajectory(path, kinematics=kinematics)
    assert np.abs(np.diff(trajectory.q[:, 5])).sum() > 1.9
    limits = MotionConfig().limits.arrays()
    assert np.all(np.abs(trajectory.qd) <= limits["velocity"] * (1 + 1e-6))
    assert trajectory.duration > 2.0 / limits["velocity"][5]


def test_a_turn_on_the_spot_of_almost_a_whole_turn_is_turned_not_taken_the_short_way(kinematics):
    """Its knots are the first and last rows (a straight line in the pose space), 6.1 rad apart:
    the IK from the first finds the last's rotation 0.18 rad away the other way round."""
    path = _path(-6.1, n=41, move=0.0)
    path[:, 4] = 0.0                                                         # one piece, no gripper event
    trajectory = plan_trajectory(path, kinematics=kinematics)
    assert abs(trajectory.q[-1, 5] - trajectory.q[0, 5] - 6.1) < 1e-6       # the last joint turns by -yaw
    yaw = np.unwrap(_yaws(kinematics, trajectory.q))
    assert np.all(np.diff(yaw) < 1e-6) and abs(yaw[-1] - yaw[0] + 6.1) < 1e-6


def test_a_yaw_past_the_wrist_limit_is_refused_naming_the_row(kinematics):
    with pytest.raises(UnreachableError, match=r"path row \d+: .*wrist_3_joint would be"):
        plan_trajectory(_path(8.0, n=61), kinematics=kinematics)


def test_plan_command_follows_a_yaw_file_and_refuses_one_past_the_wrist(tmp_path, capsys):
    from tplfd import cli
    from tplfd.demos import write_path_csv

    good, bad = tmp_path / "turn.csv", tmp_path / "spin.csv"
    write_path_csv(good, _path(1.0))
    write_path_csv(bad, _path(8.0, n=61))
    assert cli.main(["plan", str(good), "--out", str(tmp_path / "traj.csv")]) == 0
    assert (tmp_path / "traj.csv").exists()
    assert cli.main(["plan", str(bad), "--out", str(tmp_path / "spin_traj.csv")]) == 2
    assert "wrist_3_joint would be" in capsys.readouterr().err
    assert not (tmp_path / "spin_traj.csv").exists()


def test_a_yaw_the_wrist_cannot_reach_from_where_it_starts_is_refused_and_reachable_from_elsewhere(kinematics):
    """The same tool orientation with the last joint wound near its +2 pi limit, or not: a turn of
    the yaw by -0.6 rad (the last joint by +0.6 rad) is past the limit from the one start and
    planned from the other."""
    from tplfd.motion import HOME_Q

    wound, unwound = HOME_Q.copy(), HOME_Q.copy()
    wound[5], unwound[5] = 2 * np.pi - 0.3, -0.3
    start_point, rotation = kinematics.fk(wound)
    path = _path(-0.6)
    path[:, 1:4] += start_point - path[0, 1:4]
    path[:, 5] += kinematics.yaw_of(rotation)
    with pytest.raises(UnreachableError, match=r"path row \d+: .*wrist_3_joint would be"):
        plan_trajectory(path, q_start=wound, kinematics=kinematics)
    trajectory = plan_trajectory(path, q_start=unwound, kinematics=kinematics)
    end = kinematics.yaw_of(kinematics.fk(trajectory.q[-1])[1])
    assert abs(np.angle(np.exp(1j * (end - path[-1, 5])))) < 1e-4 and trajectory.q[-1, 5] < wound[5]
