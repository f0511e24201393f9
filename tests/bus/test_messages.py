"""Every message type round-trips, matches its JSON Schema, and bad bytes are named InputErrors."""

import json
import re

import jsonschema
import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus import examples
from tplfd.bus.examples import example_messages, robot_state
from tplfd.bus.schema_docs import documentation
from tplfd.errors import InputError

EXAMPLES = example_messages()


def test_there_is_one_example_of_every_message_type():
    assert [type(e) for e in EXAMPLES] == list(m.MESSAGE_TYPES)


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda e: type(e).__name__)
def test_message_round_trips_and_validates_against_its_json_schema(message):
    data = m.encode(message)
    assert m.decode(data) == message
    assert m.decode(data, type(message)) == message
    wire = json.loads(data)
    assert wire["schema"] == message.schema_name()
    jsonschema.validate(wire, m.json_schema(type(message)))
    wire["schema"] = "tplfd.Nothing/1"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(wire, m.json_schema(type(message)))


def test_encoding_names_the_schema():
    assert m.encoding_of(m.RobotState) == "application/json;tplfd.RobotState/1"


def test_ndarray_round_trips_dtype_shape_and_values_little_endian():
    rng = np.random.default_rng(1)
    for array in (rng.random((7, 128), dtype=np.float32), rng.integers(0, 255, (4, 32), dtype=np.uint8),
                  np.arange(6, dtype=">i4").reshape(2, 3), np.zeros((0, 128), np.float32)):
        wire = m.NDArray.from_numpy(array)
        assert wire.data == np.asarray(array, dtype=array.dtype.newbyteorder("<")).tobytes()
        back = m.decode(m.encode(m.ImageFeatures(
            image_id="i", detector="orb", uv=m.NDArray.from_numpy(np.zeros((len(array), 2))),
            angle=m.NDArray.from_numpy(np.zeros(len(array))),
            response=m.NDArray.from_numpy(np.zeros(len(array))),
            size=m.NDArray.from_numpy(np.zeros(len(array))), descriptors=wire))).descriptors.to_numpy()
        assert back.shape == array.shape and np.array_equal(back, array)


def test_ndarray_with_wrong_byte_count_is_refused():
    with pytest.raises(InputError, match="needs 24 bytes, got 8"):
        m.NDArray(dtype="float32", shape=[2, 3], data=b"12345678")


def test_small_arrays_accept_numpy_and_check_shape():
    path = m.Path(task="t", points=np.ones((3, 5)))
    assert path.points == [[1.0] * 5] * 3
    with pytest.raises(InputError, match=r"Path.points must have shape \(N, 5\), got \(3, 4\)"):
        m.Path(task="t", points=np.ones((3, 4)))
    with pytest.raises(InputError, match="NaN"):
        m.RobotState(**{**_fields(robot_state()), "q": [np.nan] * 6})
    with pytest.raises(InputError, match="same length"):
        m.Trajectory(t=[0, 1], q=np.zeros((3, 6)), qd=np.zeros((3, 6)), g=[0, 0, 0], duration=1)


def test_robot_command_checks_its_arguments_go_together():
    with pytest.raises(InputError, match="trajectory"):
        m.RobotCommand(command="execute")
    with pytest.raises(InputError, match="gripper"):
        m.RobotCommand(command="set_gripper")
    assert m.RobotCommand(command="set_gripper", gripper=1.0).gripper == 1.0


def _fields(message):
    return {name: getattr(message, name) for name in message.__struct_fields__}


GOOD = m.encode(robot_state())


@pytest.mark.parametrize("data, reason", [
    (b'{"schema": "tplfd.RobotState/1", "t": 1', "malformed JSON"),
    (b"[1, 2]", "must be a JSON object"),
    (b'{"t": 1}', "no 'schema' field"),
    (b'{"schema": "RobotState"}', "not of the form"),
    (b'{"schema": "tplfd.Teleport/1"}', "unknown message type 'tplfd.Teleport'"),
    (GOOD.replace(b"RobotState/1", b"RobotState/2"), "has version 2, this tplfd reads 'tplfd.RobotState/1'"),
    (GOOD.replace(b'"status":"idle"', b'"status":"dancing"'), r"invalid tplfd.RobotState/1 .*status"),
    (GOOD.replace(b'"gripper":0.0,', b""), "missing required field `gripper`"),
    (GOOD.replace(b'"tool_position":[0.4,0.1,0.3]', b'"tool_position":[0.4]'),
     r"tool_position must have shape \(3,\), got \(1,\)"),
])
def test_bad_bytes_raise_an_input_error_naming_the_problem(data, reason):
    with pytest.raises(InputError, match=reason):
        m.decode(data)


@pytest.mark.parametrize("cls", m.MESSAGE_TYPES, ids=lambda cls: cls.__name__)
def test_a_message_without_its_schema_field_is_refused_whatever_type_is_expected(cls):
    bare = b'{"command": "set_gripper", "gripper": 1}'   # a RobotCommand but for its schema
    with pytest.raises(InputError, match="message has no 'schema' field"):
        m.decode(bare, cls)
    with pytest.raises(InputError, match="message has no 'schema' field"):
        m.decode(bare)
    assert m.decode(b'{"schema": "tplfd.RobotCommand/1",' + bare[1:], m.RobotCommand).gripper == 1.0


def test_decoding_the_wrong_type_names_both():
    with pytest.raises(InputError, match="expected a tplfd.PlanRequest/1 message here, got tplfd.RobotState/1"):
        m.decode(GOOD, m.PlanRequest)


def test_schemas_and_documentation_cover_every_type():
    schemas = m.json_schemas()
    assert set(schemas["messages"]) == {cls.schema_name() for cls in m.MESSAGE_TYPES}
    doc = documentation()
    for cls in m.MESSAGE_TYPES:
        assert f"## `{cls.schema_name()}`" in doc


def test_docs_messages_md_is_generated_from_the_code():
    import pathlib
    doc = pathlib.Path(__file__).resolve().parents[2] / "docs" / "messages.md"
    assert doc.read_text() == documentation() + "\n", "regenerate: tplfd list --schemas --markdown > docs/messages.md"


def test_an_execute_command_embedding_an_encoded_trajectory_is_the_command_encoded_whole():
    trajectory = examples.trajectory()
    data = m.execute_command(m.encode(trajectory))
    assert data == m.encode(m.RobotCommand(command="execute", trajectory=trajectory))
    assert m.decode(data, m.RobotCommand).trajectory == trajectory


def test_a_model_digest_names_the_model_whatever_its_key_order():
    model = {"frames": [0, 2], "gmm": {"K": 5, "means": [[0.1, 0.2]]}}
    digest = m.model_digest(model)
    assert digest == m.model_digest({"gmm": {"means": [[0.1, 0.2]], "K": 5}, "frames": [0, 2]})
    assert digest != m.model_digest({**model, "frames": [0, 1]}) and len(digest) == 64


@pytest.mark.parametrize("fields, reason", [
    ({}, "give the model (models), its model_digest, or both"),
    ({"model_digest": "ABC"}, "model_digest must be 64 lower-case hex digits"),
])
def test_a_localise_request_without_a_model_or_with_a_malformed_digest_is_refused(fields, reason):
    with pytest.raises(InputError, match=re.escape(reason)):
        m.decode(json.dumps({"schema": "tplfd.LocaliseRequest/1", "image_id": "i", **fields}).encode(), m.LocaliseRequest)
