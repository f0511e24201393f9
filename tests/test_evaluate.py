"""Accuracy against the truth (tplfd.evaluate) and the ``tplfd evaluate`` command."""

import json

import numpy as np
import pytest

from tplfd import cli
from tplfd.errors import InputError
from tplfd.evaluate import TABLE, UNKNOWN, compare_to_truth, expected_positions, frame_parts, summarise


def path_with_grasp(duration=10.0, n=300, grasp=0.3, release=0.7):
    """Down to the table around ``grasp`` and ``release`` (phases), gripper closed between."""
    phase = np.linspace(0.0, 1.0, n)
    z = np.interp(phase, [0, grasp - 0.1, grasp, grasp + 0.1, release - 0.1, release, release + 0.1, 1],
                  [0.3, 0.1, 0.02, 0.1, 0.1, 0.02, 0.1, 0.3])
    g = ((phase >= grasp) & (phase < release)).astype(float)
    x = 0.4 + 0.2 * phase
    y = 0.1 * np.sin(np.pi * phase)
    return np.column_stack([phase * duration, x, y, z, g])


def test_a_path_against_itself_has_no_error():
    path = path_with_grasp()
    errors = compare_to_truth(path, path)
    assert set(errors) == {"d_all", "d_start", "d_end", "parts", "grasp_release"}
    np.testing.assert_allclose(list(errors.values()), 0.0, atol=1e-12)


def test_a_shifted_path_is_off_by_the_shift_everywhere():
    truth = path_with_grasp()
    shifted = truth.copy()
    shifted[:, 1:4] += [0.003, -0.004, 0.0]                       # 5 mm
    errors = compare_to_truth(shifted, truth)
    np.testing.assert_allclose(list(errors.values()), 0.005, atol=1e-9)


def test_a_differently_paced_path_is_aligned_on_its_events():
    truth = path_with_grasp(duration=10.0, n=300)
    # the same points on another clock: slow first, fast later, 7 s in all
    faster = truth.copy()
    faster[:, 0] = 7.0 * np.linspace(0.0, 1.0, len(truth)) ** 1.5
    grasp_phase = 0.3 ** 1.5                                           # own phase of the grasp
    naive = np.interp(grasp_phase, truth[:, 0] / 10.0, truth[:, 1])     # a plain rescaling of time
    assert abs(naive - truth[np.argmax(truth[:, 4] > 0.5), 1]) > 0.02
    errors = compare_to_truth(faster, truth)
    assert errors["grasp_release"] < 1e-3 and errors["parts"] < 2e-3


def test_no_gripper_switch_and_no_work_near_the_table_are_nan():
    path = path_with_grasp()
    path[:, 4] = 0.0
    path[:, 3] = 0.3
    errors = compare_to_truth(path, path)
    assert np.isnan(errors["grasp_release"]) and np.isnan(errors["parts"])
    assert errors["d_all"] == 0.0


def test_summarise_means_and_worsts_ignore_nan():
    rows = [{"d_all": 0.01, "parts": 0.002, "grasp_release": np.nan},
            {"d_all": 0.03, "parts": 0.004, "grasp_release": 0.001}]
    out = summarise(rows)
    assert out["d_all"] == pytest.approx(0.02) and out["parts"] == pytest.approx(0.003)
    assert out["parts_max"] == 0.004 and out["grasp_release_max"] == 0.001
    with pytest.raises(InputError, match="at least one row"):
        summarise([])


def rotate(v, theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@pytest.fixture
def scene():
    """Three demonstrations: part 'moving' moves and turns, 'fixed' never moves; four frames."""
    rng = np.random.default_rng(3)
    demo_poses = [{"moving": np.array([0.4 + 0.05 * m, -0.1 * m, 0.5 * m]), "fixed": np.array([0.6, 0.2, 0.3])}
                  for m in range(3)]
    on_moving = np.array([0.01, -0.02])
    frames = []
    for pose in demo_poses:
        frames.append([pose["moving"][:2] + rotate(on_moving, pose["moving"][2]),   # rides on 'moving'
                       pose["fixed"][:2] + rotate([0.01, 0.0], 0.3),                  # on 'fixed'
                       [0.2, -0.3],                                                   # still, on nothing
                       rng.uniform(0.2, 0.7, 2)])                                     # wanders
    footprints = {"moving": (0.05, 0.05), "fixed": (0.1, 0.1)}
    return np.array(frames), demo_poses, footprints, on_moving


def test_frames_are_put_on_the_part_they_ride_on(scene):
    frames, demo_poses, footprints, _ = scene
    assert frame_parts(frames, demo_poses, footprints) == ["moving", "fixed", TABLE, UNKNOWN]


def test_expected_positions_move_a_frame_with_its_part(scene):
    frames, demo_poses, footprints, on_moving = scene
    parts = frame_parts(frames, demo_poses, footprints)
    new = {"moving": np.array([0.5, 0.0, -1.0]), "fixed": demo_poses[0]["fixed"]}
    expected = expected_positions(frames, demo_poses, parts, new)
    np.testing.assert_allclose(expected[0], [0.5, 0.0] + rotate(on_moving, -1.0), atol=1e-12)
    np.testing.assert_allclose(expected[1], frames[0, 1], atol=1e-12)
    np.testing.assert_allclose(expected[2], [0.2, -0.3])
    assert np.isnan(expected[3]).all()


def test_frame_parts_refuses_a_wrong_shape(scene):
    frames, demo_poses, footprints, _ = scene
    with pytest.raises(InputError, match="frame_pos must have shape"):
        frame_parts(frames[:2], demo_poses, footprints)


# --------------------------------------------------------------------------- the command
def test_evaluate_command_end_to_end(tmp_path, capsys):
    markdown, numbers = tmp_path / "accuracy.md", tmp_path / "numbers.json"
    assert cli.main(["evaluate", "pick_place", "--seeds", "1", "--demos", "4", "--scenes", "1", "--quiet",
                     "--set", "gmm.n_components=20", "--set", 'teach.hands="off"',
                     "--markdown", str(markdown), "--json", str(numbers)]) == 0
    out = capsys.readouterr().out
    assert "| pick_place | 1 | 1/1 | 1/1 |" in out
    assert markdown.read_text().splitlines()[:3] == out.splitlines()[:3]
    (result,) = json.loads(numbers.read_text())["pick_place"]
    assert sorted(result["relevant_parts"]) == ["box", "cube"] and result["covers_task"]
    (row,) = result["scenes"]
    assert row["localisation"] < 0.001
    assert row["parts"] < 0.01
    assert row["yaw_grasp_release"] < np.radians(2)
    placed = row["placed_position"] <= 0.003 and row["placed_angle"] <= np.radians(3)
    assert row["success"] == float(placed)                # 4 demonstrations, K = 20: not always placed
    assert "not_executed" not in row and row["trajectory_s"] > 1.0     # scored on the executed trajectory
    assert row["path_success"] in (0.0, 1.0)
    assert f"| pick_place | {int(placed)}/1 |" in out                          # the outcome table
    assert set(result["in_sample"]) == {"all", "relevant"}
    assert result["in_sample"]["relevant"]["parts"] < 0.01


def test_evaluate_jobs_in_processes_give_the_numbers_of_one_process(tmp_path, capsys):
    fast = ["battery_contact", "--seeds", "0,1", "--demos", "3", "--scenes", "1", "--quiet",
            "--set", "gmm.n_components=12", "--set", 'teach.hands="off"']
    numbers = []
    for jobs in ("1", "2"):
        path = tmp_path / f"jobs{jobs}.json"
        assert cli.main(["evaluate", *fast, "--jobs", jobs, "--json", str(path)]) == 0
        numbers.append(json.loads(path.read_text()))
    capsys.readouterr()

    def without_timings(seeds):
        return [{k: v for k, v in r.items() if k != "timings"} for r in seeds]

    assert [r["seed"] for r in numbers[1]["battery_contact"]] == [0, 1]
    assert without_timings(numbers[1]["battery_contact"]) == without_timings(numbers[0]["battery_contact"])


@pytest.mark.parametrize("argv, message", [
    (["no_task"], "unknown task(s) ['no_task']"),
    (["glue", "--jobs", "0"], "--jobs must be at least 1"),
    (["glue", "--scenes", "0"], "--scenes must be at least 1"),
    (["glue", "--demos", "1"], "--demos must be at least 2"),
    (["glue", "--set", "vision.nope=1"], "nope"),
])
def test_evaluate_command_refuses_bad_options(argv, message, capsys):
    assert cli.main(["evaluate", *argv]) == 2
    assert message in capsys.readouterr().err


def test_evaluate_command_refuses_bad_seeds(capsys):
    with pytest.raises(SystemExit):
        cli.main(["evaluate", "glue", "--seeds", "a,b"])
    assert "comma-separated whole numbers" in capsys.readouterr().err
