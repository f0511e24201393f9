"""Accuracy against the truth (tplfd.evaluate) and the ``tplfd evaluate`` command."""

import json

import numpy as np
import pytest

from tplfd import cli
from tplfd.errors import InputError
from tplfd.calibrated import comparison_lines, scene_differences
from tplfd.evaluate import TABLE, UNKNOWN, SeedResult, compare_to_truth, expected_positions, frame_parts, summarise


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


def test_evaluate_jobs_in_processes_give_the_numbers_of_one_process_calibrated_camera_too(tmp_path, capsys):
    """--camera calibrated: the seed's board scene calibrated, each task-seed run with the true and the
    calibrated camera, paired scene by scene; the same numbers in one process or two."""
    fast = ["battery_contact", "--seeds", "0", "--demos", "3", "--scenes", "1", "--quiet", "--camera", "calibrated",
            "--set", "gmm.n_components=12", "--set", 'teach.hands="off"']
    numbers = []
    for jobs in ("1", "2"):
        path = tmp_path / f"jobs{jobs}.json"
        assert cli.main(["evaluate", *fast, "--jobs", jobs, "--json", str(path),
                         "--calibration-dir", str(tmp_path / jobs)]) == 0
        numbers.append(json.loads(path.read_text()))
    out = capsys.readouterr().out
    assert "The calibrated camera against the true one" in out and "| battery_contact | 1 x 1 | 1 / 1 |" in out

    def leaves(value, path=""):
        """{path: value} of a JSON value's leaves, timings left out."""
        if isinstance(value, dict):
            return {k: v for key, item in value.items() if key != "timings" for k, v in leaves(item, f"{path}/{key}").items()}
        if isinstance(value, list):
            return {k: v for i, item in enumerate(value) for k, v in leaves(item, f"{path}[{i}]").items()}
        return {path: value}

    assert leaves(numbers[1]["true"]) == leaves(numbers[0]["true"])
    # the calibration differs in its last digits between runs (OpenCV's threads), and so what follows
    one, two = leaves(numbers[0]), leaves(numbers[1])
    floats = {k for k, v in one.items() if isinstance(v, float)}
    assert {k: two[k] for k in floats} == pytest.approx({k: one[k] for k in floats}, rel=1e-6, abs=1e-9, nan_ok=True)
    assert {k: v for k, v in two.items() if k not in floats} == {k: v for k, v in one.items() if k not in floats}
    calibration = numbers[0]["calibration"]["0"]
    assert calibration["rms_views_px"] < 0.3 and calibration["table_worst"] < 0.5e-3
    (true,), (calibrated,) = numbers[0]["true"]["battery_contact"], numbers[0]["calibrated"]["battery_contact"]
    ((scene,),) = numbers[0]["differences"]["battery_contact"]
    assert scene["parts_difference"] == pytest.approx(calibrated["scenes"][0]["parts"] - true["scenes"][0]["parts"])
    assert true["scenes"][0]["parts"] != calibrated["scenes"][0]["parts"]     # another camera model was used
    assert (tmp_path / "1" / "seed_0" / "calibrated.json").exists()


def _seed_result(task, seed, parts):
    return SeedResult(task=task, seed=seed, relevant=[], relevant_parts=[], lead_parts=[], covers_task=True,
                      n_components=1, heights={"lid": 0.035, "table": 0.0}, in_sample={},
                      scenes=[{"parts": p, "grasp_release": 2 * p} if p is not None else {"error": "not found"}
                              for p in parts], timings={})


def test_scene_differences_pair_the_scenes_and_the_table_counts_the_goal():
    true, calibrated = _seed_result("glue", 0, [0.0005, 0.0006, 0.0004]), _seed_result("glue", 0, [0.0006, 0.0010, None])
    rows = scene_differences(true, calibrated)
    assert [r["parts_difference"] for r in rows[:2]] == pytest.approx([0.0001, 0.0004])
    assert np.isnan(rows[2]["parts_difference"]) and rows[2]["parts_true"] == 0.0004
    figures = {0: {"rms_views_px": 0.06, "rms_table_px": 0.07, "table_mean": 4e-5, "table_worst": 1.5e-4,
                   "touch_worst": 3e-4, "centre_error": 1e-3}}
    lines = comparison_lines(figures, "touched", {"glue": [(true, calibrated)]})
    row = next(line for line in lines if line.startswith("| glue"))
    assert "| 3 / 2 |" in row and "+0.10, +0.40, -" in row and "| 0.40 | 1/3 |" in row and "lid 35.0/35.0" in row
    with pytest.raises(InputError, match="the runs differ"):
        scene_differences(true, _seed_result("glue", 1, [0.0005, 0.0006, 0.0004]))


@pytest.mark.parametrize("argv, message", [
    (["no_task"], "unknown task(s) ['no_task']"),
    (["glue", "--jobs", "0"], "--jobs must be at least 1"),
    (["glue", "--scenes", "0"], "--scenes must be at least 1"),
    (["glue", "--demos", "1"], "--demos must be at least 2"),
    (["glue", "--set", "vision.nope=1"], "nope"),
    (["glue", "--camera", "calibrated", "--camera-file", "camera.json"], "leave out --camera-file"),
    (["glue", "--camera", "calibrated", "--projection", "top_view"], "needs the pinhole cell"),
])
def test_evaluate_command_refuses_bad_options(argv, message, capsys):
    assert cli.main(["evaluate", *argv]) == 2
    assert message in capsys.readouterr().err


def test_evaluate_command_refuses_bad_seeds(capsys):
    with pytest.raises(SystemExit):
        cli.main(["evaluate", "glue", "--seeds", "a,b"])
    assert "comma-separated whole numbers" in capsys.readouterr().err
