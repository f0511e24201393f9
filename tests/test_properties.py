"""Property-based tests (hypothesis): random and mutated input against every message decoder and
the command line's file readers. Whatever comes in, the answer is a valid value or our InputError,
never another exception. The examples are bounded to keep the suite fast."""

import json
import pathlib
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tplfd import config as config_files
from tplfd.bus import messages as m
from tplfd.bus.examples import example_messages
from tplfd.demos import load_path_csv, write_path_csv
from tplfd.errors import InputError
from tplfd.model import TaskModel
from tplfd.teach_config import TeachConfig
from tplfd.vision.camera import Camera

# how many examples: the profile of tests/conftest.py (60 in a check run, 2000 when exploring)
FEW = settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-10**20, max_value=10**20)
    | st.floats(allow_nan=False) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)


@st.composite
def mutated(draw, document):
    """``document`` (JSON-like) with one value somewhere replaced, one key removed or added."""
    document = json.loads(json.dumps(document))
    node, steps = document, draw(st.integers(0, 4))
    for _ in range(steps):          # walk down a few levels
        children = list(node.items()) if isinstance(node, dict) else list(enumerate(node)) if isinstance(node, list) else []
        containers = [(k, v) for k, v in children if isinstance(v, (dict, list)) and v]
        if not containers:
            break
        node = draw(st.sampled_from(containers))[1]
    keys = list(node) if isinstance(node, dict) else list(range(len(node))) if isinstance(node, list) else []
    action = draw(st.sampled_from(["replace", "remove", "add"]))
    if keys and action == "replace":
        node[draw(st.sampled_from(keys))] = draw(json_values)
    elif keys and action == "remove":
        del node[draw(st.sampled_from(keys))]
    elif isinstance(node, dict):
        node[draw(st.text(max_size=8))] = draw(json_values)
    elif isinstance(node, list):
        node.append(draw(json_values))
    return document


def decodes_or_refuses(data, expected=None):
    """Decode ``data``: a message of the expected type, or InputError; anything else fails."""
    try:
        message = m.decode(data, expected)
    except InputError:
        return None
    assert isinstance(message, expected or m.Message)
    m.decode(m.encode(message), type(message))          # what decodes also round-trips
    return message


EXAMPLES = {type(e).schema_name(): e for e in example_messages()}


@pytest.mark.parametrize("schema", sorted(EXAMPLES))
@FEW
@given(data=st.data())
def test_every_decoder_takes_a_mutated_message_or_refuses_it_with_an_input_error(schema, data):
    example = EXAMPLES[schema]
    document = data.draw(mutated(json.loads(m.encode(example))))
    payload = json.dumps(document).encode()
    decodes_or_refuses(payload, type(example))
    decodes_or_refuses(payload)


@FEW
@given(st.binary(max_size=200) | json_values.map(lambda v: json.dumps(v).encode()))
def test_random_bytes_and_json_are_refused_with_an_input_error(payload):
    for expected in (None, *m.MESSAGE_TYPES):
        decodes_or_refuses(payload, expected)


# -- the command line's file readers ---------------------------------------------------------------
@FEW
@given(st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=5), max_size=7),
                max_size=6), st.sampled_from(["t,x,y,z,g", "t,x,y,z,yaw,g", "t,x,y", ""]))
def test_the_path_reader_takes_a_csv_or_names_the_file(tmp_path_factory, rows, header):
    file = tmp_path_factory.mktemp("csv") / "demo_01.csv"
    file.write_text("\n".join([header, *(",".join(map(str, row)) for row in rows)]) + "\n")
    try:
        path = load_path_csv(file)
    except InputError as error:
        assert str(file) in str(error)
        return
    assert path.ndim == 2 and len(path) >= 2 and np.all(np.isfinite(path))


@FEW
@given(st.binary(max_size=300))
def test_the_path_reader_names_the_file_of_random_bytes(tmp_path_factory, data):
    file = tmp_path_factory.mktemp("csv") / "demo_01.csv"
    file.write_bytes(data)
    with pytest.raises(InputError, match="demo_01.csv"):
        load_path_csv(file)


CAMERA = {"image_to_table": [[0.0, -0.00073, 0.75], [-0.00073, 0.0, 0.35], [0.0, 0.0, 1.0]], "table_z": 0.0}


@FEW
@given(st.data())
def test_the_camera_reader_takes_a_camera_json_or_names_the_file(tmp_path_factory, data):
    file = tmp_path_factory.mktemp("camera") / "camera.json"
    document = data.draw(mutated(CAMERA) | json_values)
    file.write_text(json.dumps(document))
    try:
        camera = Camera.load(file)
    except InputError as error:
        assert "camera.json" in str(error)
        return
    assert np.all(np.isfinite(camera.pixel_to_table(np.array([[10.0, 20.0]]))))


@pytest.fixture(scope="module")
def model_document(tmp_path_factory):
    """A real, small trained model as JSON (3 demonstrations, K fixed)."""
    from tplfd.demos import load_demo_folder
    from tplfd.sim import simulate
    from tplfd.teach_flow import teach

    folder = tmp_path_factory.mktemp("demos")
    simulate("pick_place", folder, n_demos=3, n_scenes=0, seed=0)
    # small and fast: the held-out model check (which refuses such a model) is not what is tested here
    config = TeachConfig.from_tables({"gmm": {"n_components": 6}, "teach": {"hands": "off", "max_held_out_mm": 0}})
    model, _ = teach(load_demo_folder(folder), config, task="pick_place")
    return model.to_dict()


@FEW
@given(st.data())
def test_the_model_reader_takes_a_model_file_or_names_the_file(tmp_path_factory, model_document, data):
    file = tmp_path_factory.mktemp("model") / "m.model.json"
    if data.draw(st.booleans()):
        file.write_text(json.dumps(data.draw(mutated(model_document))))
    else:
        file.write_bytes(data.draw(st.binary(max_size=200)))
    try:
        TaskModel.load(file)
    except InputError as error:
        assert str(file) in str(error)


toml_scalars = st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False, allow_infinity=False) \
    | st.text(max_size=6)


@FEW
@given(st.dictionaries(st.sampled_from(["teach", "vision", "gmm", "grouping", "relevance", "cut_in", "other"]),
                       st.dictionaries(st.text(min_size=1, max_size=12) | st.sampled_from(
                           ["n_relevant", "hands", "detector", "eps", "n_components", "max_lead",
                            "smoothing_accel", "hand_threshold", "seed", "approach_height"]),
                           toml_scalars, max_size=3), max_size=3))
def test_the_config_reader_takes_a_toml_file_or_names_the_field(tmp_path_factory, tables):
    file = tmp_path_factory.mktemp("toml") / "my.toml"
    file.write_text(config_files.to_toml(tables) if _writable(tables) else "[teach\nbroken")
    try:
        TeachConfig.from_tables(config_files.load_toml(file))
    except InputError:
        pass


def _writable(tables) -> bool:
    try:
        tomllib.loads(config_files.to_toml(tables))
        return True
    except Exception:
        return False
