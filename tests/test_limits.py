"""The size limits (tplfd.limits): each input over one is refused before decoding, by name."""

import json

import cv2
import numpy as np
import pytest

from tplfd import limits
from tplfd.bus import messages as m
from tplfd.demos import load_path_csv, read_image
from tplfd.errors import InputError
from tplfd.vision.image import decode_image, encoded_image_size


def test_the_size_of_png_and_jpeg_is_read_from_the_header_as_opencv_decodes_it():
    image = np.random.default_rng(0).integers(0, 255, (37, 53, 3), dtype=np.uint8)
    for suffix in (".png", ".jpg", ".bmp", ".webp"):
        data = cv2.imencode(suffix, image)[1].tobytes()
        assert encoded_image_size(data, suffix) == (53, 37)
        assert decode_image(data, suffix).shape == (37, 53, 3)


def test_a_png_claiming_20000x20000_is_refused_from_its_header_before_decoding(png_claiming):
    data = png_claiming(20000, 20000)
    assert len(data) < 100_000
    with pytest.raises(InputError, match=r"scene\.png: an image of 20000x20000 pixels is over the limit"):
        decode_image(data, "scene.png")


def test_an_image_file_over_the_limits_or_of_an_unknown_format_is_refused_naming_the_file(tmp_path, png_claiming):
    big = tmp_path / "demo_01.png"
    big.write_bytes(png_claiming(12000, 100))
    with pytest.raises(InputError, match="demo_01.png: an image of 12000x100 pixels"):
        read_image(big)
    tiff = tmp_path / "demo_02.tif"
    tiff.write_bytes(b"II*\x00" + bytes(100))
    with pytest.raises(InputError, match="demo_02.tif: not a PNG, JPEG, BMP or WebP image"):
        read_image(tiff)
    missing = tmp_path / "demo_03.png"
    with pytest.raises(InputError, match="demo_03.png: cannot read the image"):
        read_image(missing)


def test_a_message_over_its_byte_limit_is_refused_before_decoding():
    padding = b" " * (limits.MAX_SMALL_MESSAGE_BYTES + 1)
    payload = b'{"schema": "tplfd.TeachCommand/1", "command": "save"' + padding + b"}"
    with pytest.raises(InputError, match=r"a tplfd.TeachCommand/1 message of 1,048,6\d\d bytes is over the limit"):
        m.decode(payload, m.TeachCommand)
    with pytest.raises(InputError, match=r"a tplfd.TeachCommand/1 message of .* over the limit of 1,048,576"):
        m.decode(payload)      # without an expected type: the decoded type's limit
    assert m.decode(payload[:limits.MAX_SMALL_MESSAGE_BYTES - 100] + b"}", m.TeachCommand).command == "save"


def test_a_trajectory_over_the_points_limit_is_refused_naming_the_field():
    n = limits.MAX_TRAJECTORY_POINTS + 1
    row = "[0,0,0,0,0,0]"
    payload = ('{"schema":"tplfd.RobotCommand/1","command":"execute","trajectory":{"t":[' + ",".join(["0"] * n)
               + '],"q":[' + ",".join([row] * n) + '],"qd":[' + ",".join([row] * n) + '],"g":['
               + ",".join(["0"] * n) + '],"duration":1.0}}').encode()
    with pytest.raises(InputError, match=r"Trajectory.t has 150,001 rows, over the limit of 150,000 rows"):
        m.decode(payload, m.RobotCommand)


@pytest.mark.parametrize("field, value, unit", [("rate", 1e6, "Hz"), ("pause", 1e300, "s"),
                                                ("speed", 50.0, "m/s"), ("rate", float("nan"), "Hz"),
                                                ("pause", 0.0, "s")])
def test_teach_end_with_a_rate_pause_or_speed_out_of_range_is_one_clear_error(field, value, unit):
    with pytest.raises(InputError, match=rf"TeachCommand.{field} must be a number in \(0, .*\] {unit}"):
        m.TeachCommand(command="end", **{field: value})
    if np.isfinite(value):     # the same from the wire
        payload = json.dumps({"schema": "tplfd.TeachCommand/1", "command": "end", field: value}).encode()
        with pytest.raises(InputError, match=f"TeachCommand.{field} must be a number in"):
            m.decode(payload, m.TeachCommand)


def test_a_slow_teach_path_is_refused_before_its_samples_are_allocated(tmp_path):
    from tplfd.motion.kinematics import UR5Kinematics
    from tplfd.hw.robots import SimUR5Config, make_robot
    from tplfd.sim.teach import Teacher
    robot = make_robot(SimUR5Config())
    robot.connect()
    teacher = Teacher(robot, robot.kinematics)
    teacher.waypoints = [(np.array([0.4, 0.0, 0.3]), 0.0), (np.array([0.4, 0.3, 0.3]), 0.0)]
    with pytest.raises(InputError, match=r"a path of 3e\+05 s at 500 Hz has 150,000,00\d points, over the limit"):
        teacher.path(speed=1e-6, rate=500.0)
    assert len(teacher.path(speed=0.1, rate=500.0)) == 1501
    assert isinstance(robot.kinematics, UR5Kinematics)


def test_a_path_file_over_the_row_limit_is_refused_naming_the_file(tmp_path):
    file = tmp_path / "demo_01.csv"
    rows = "\n".join(f"{i},0.4,0,0.2,0" for i in range(limits.MAX_PATH_POINTS + 1))
    file.write_text("t,x,y,z,g\n" + rows + "\n")
    with pytest.raises(InputError, match=r"demo_01.csv has 100,001 rows, over the limit of 100,000"):
        load_path_csv(file)


def test_features_and_a_camera_image_over_their_limits_are_refused():
    with pytest.raises(InputError, match=r"CameraImage 'x': an image of 30000x480 pixels is over the limit"):
        m.CameraImage(image_id="x", width=30000, height=480, encoding="image/png", stamp=0.0)
    n = limits.MAX_FEATURES + 1
    arrays = {name: m.NDArray.from_numpy(np.zeros(shape, np.float32))
              for name, shape in (("uv", (n, 2)), ("angle", (n,)), ("response", (n,)), ("size", (n,)),
                                  ("descriptors", (n, 1)))}
    with pytest.raises(InputError, match=r"ImageFeatures has 50,001 features, over the limit"):
        m.ImageFeatures(image_id="x", detector="sift", **arrays)
