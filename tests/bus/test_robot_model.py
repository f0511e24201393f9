"""The UR5 in the recording (tplfd.record.robot_model, tplfd.motion.links): a short run recorded by the
real recorder on a real router holds the URDF and, per robot/state, FrameTransforms for every link that
put the flange where Pinocchio's FK of the state's q puts it. Read back with the official mcap reader."""

import json
import time
import xml.etree.ElementTree as ElementTree

import cv2
import numpy as np
import pinocchio as pin
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader

from tplfd.bus import messages as m
from tplfd.bus.session import Bus
from tplfd.errors import InputError
from tplfd.motion.links import link_names, mesh_path
from tplfd.motion.ur5_model import build_ur5_model
from tplfd.record.recorder import Recorder
from tplfd.record.writer import RecordConfig

POSES = np.array([[0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
                  [0.4, -1.2, 1.1, -0.9, -1.4, 0.7],
                  [-0.8, -1.9, 2.0, -1.2, -1.0, -1.3]])


def flange_in_base(transforms: FrameTransforms) -> np.ndarray:
    """Compose the transforms from ``base`` to ``tool0``: a 4x4 matrix."""
    by_child = {t.child_frame_id: t for t in transforms.transforms}
    pose, frame = np.eye(4), "tool0"
    while frame != "base":
        t = by_child[frame]
        step = np.eye(4)
        step[:3, :3] = pin.Quaternion(np.array([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])).matrix()
        step[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
        pose, frame = step @ pose, t.parent_frame_id
    return pose


@pytest.fixture
def recording(bus_config, tmp_path):
    out = tmp_path / "run.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out))) as recorder, Bus(bus_config) as bus:
        bus.wait_for_subscribers(bus.keys.robot_state())
        for i, q in enumerate(POSES):
            bus.publish(bus.keys.robot_state(), m.RobotState(t=float(i), q=q.tolist(), qd=[0.0] * 6,
                                                             tool_position=[0.4, 0.1, 0.3],
                                                             tool_quaternion=[0.0, 0.0, 0.0, 1.0],
                                                             gripper=0.0, status="idle"))
        deadline = time.monotonic() + 10.0
        while recorder.writer.message_count < len(POSES):
            assert time.monotonic() < deadline, "the recorder did not write every state"
            time.sleep(0.01)
    return out


def test_the_recording_holds_the_urdf_of_every_link(recording):
    with open(recording, "rb") as stream:
        reader = make_reader(stream)
        attachments = {a.name: a for a in reader.iter_attachments()}
        urdf = attachments["ur5.urdf"].data.decode()
        descriptions = [json.loads(msg.data)["data"] for _, channel, msg in reader.iter_messages(topics=["/robot_description"])]
    links = [link.get("name") for link in ElementTree.fromstring(urdf).findall("link")]
    assert sorted(links) == sorted(link_names())
    assert descriptions == [urdf]


def test_the_recording_holds_the_arm_s_meshes_locked_to_its_links(recording):
    with open(recording, "rb") as stream:
        updates = [SceneUpdate.FromString(msg.data) for _, _, msg in
                   make_reader(stream).iter_messages(topics=["/foxglove/robot/model"])]
    assert len(updates) == 1
    entities = {e.frame_id: e for e in updates[0].entities}
    assert set(entities) == {"base_link", "shoulder_link", "upper_arm_link", "forearm_link",
                             "wrist_1_link", "wrist_2_link", "wrist_3_link"}
    for entity in entities.values():
        assert entity.frame_locked and entity.models[0].media_type == "model/stl"
        assert len(entity.models[0].data) > 1000


def test_every_state_has_transforms_for_every_link_matching_pinocchio(recording):
    with open(recording, "rb") as stream:
        found = [FrameTransforms.FromString(msg.data) for _, channel, msg in make_reader(stream).iter_messages()
                 if channel.topic.endswith("robot/state/links")]
    assert len(found) == len(POSES)
    model, _ = build_ur5_model()
    data = model.createData()
    for q, transforms in zip(POSES, found):
        assert sorted(t.child_frame_id for t in transforms.transforms) == sorted(link_names())
        pin.framesForwardKinematics(model, data, q)
        expected = data.oMf[model.getFrameId("tool0")].homogeneous
        assert np.abs(flange_in_base(transforms) - expected).max() < 1e-9


def test_a_mesh_outside_the_package_is_refused():
    with pytest.raises(InputError, match="names no file"):
        mesh_path("package://example-robot-data/../../../../etc/passwd")
    with pytest.raises(InputError, match="not a mesh of example-robot-data"):
        mesh_path("file:///etc/passwd")


def test_the_scene_picture_places_the_flange_as_pinocchio_and_draws_it(recording, tmp_path):
    from tplfd.tools.scene_picture import draw, frame_origins, read_scene

    states, _ = read_scene(recording)
    model, _ = build_ur5_model()
    data = model.createData()
    for q, transforms in zip(POSES, states):
        pin.framesForwardKinematics(model, data, q)
        assert np.allclose(frame_origins(transforms)["tool0"], data.oMf[model.getFrameId("tool0")].translation,
                           atol=1e-9)
    out = tmp_path / "scene.png"
    draw(recording, out, n_poses=3)
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 300 and image.std() > 5
