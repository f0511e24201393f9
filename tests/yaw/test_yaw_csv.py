"""Path files with the tool's yaw: t,x,y,z,yaw,g on disk, (T, 6) arrays with the yaw last."""

import numpy as np
import pytest

from tplfd.demos import YAW, load_path_csv, write_path_csv
from tplfd.errors import InputError

YAW_HEADER = "t,x,y,z,yaw,g\n"


def test_yaw_file_reads_with_the_yaw_last_and_writes_back(tmp_path):
    file = tmp_path / "p.csv"
    file.write_text(YAW_HEADER + "0,0.5,0.1,0.2,0.3,0\n0.5,0.5,0.1,0.1,-0.4,1\n")
    path = load_path_csv(file)
    assert path.shape == (2, 6)
    np.testing.assert_array_equal(path[:, 4], [0, 1])            # column 4 stays the gripper
    np.testing.assert_array_equal(path[:, YAW], [0.3, -0.4])
    out = tmp_path / "out.csv"
    write_path_csv(out, path)
    assert out.read_text().splitlines()[0] == "t,x,y,z,yaw,g"
    np.testing.assert_allclose(load_path_csv(out), path, atol=1e-6)


def test_file_without_yaw_still_gives_five_columns(tmp_path):
    file = tmp_path / "p.csv"
    file.write_text("t,x,y,z,g\n0,0.5,0.1,0.2,0\n0.5,0.5,0.1,0.1,1\n")
    assert load_path_csv(file).shape == (2, 5)


@pytest.mark.parametrize("rows, problem", [
    ("0,0.5,0.1,0.2,0.3,0\n0.1,0.5,0.1,0.2,nan,0\n", r"value yaw of row 2 is nan"),
    ("0,0.5,0.1,0.2,3.0,0\n0.1,0.5,0.1,0.2,-3.0,0\n0.2,0.5,0.1,0.2,-3.0,0\n",
     r"yaw jumps by more than pi between rows 1 and 2"),
    ("0,0.5,0.1,0.2,0.3,0\n0.1,0.5,0.1,0.2,0\n", r"line 3: expected 6 values"),
])
def test_bad_yaw_column_names_the_file_and_row(tmp_path, rows, problem):
    file = tmp_path / "demo_04.csv"
    file.write_text(YAW_HEADER + rows)
    with pytest.raises(InputError, match=problem) as error:
        load_path_csv(file)
    assert "demo_04.csv" in str(error.value)
