"""Foxglove views of bus samples, so a log opens in Foxglove as pictures, 3D paths and poses.

    camera/image                  -> foxglove.CompressedImage   (the PNG/JPEG bytes as they are:
                                                                  the sample's only copy in the log)
    demo/<task>/<n>, planner/path -> foxglove.SceneUpdate       (the path as a LinePrimitive)
    robot/state                   -> foxglove.FrameTransform    (base -> tool)
                                 -> foxglove.FrameTransforms   (every UR5 link: tplfd.record.robot_model)
    vision/localise reply         -> foxglove.PosesInFrame      (frame origins and orientations)

on topic ``/foxglove/<key>``; frame ids ``base`` (robot base, metres) and ``camera``. A sample
that does not decode has no view (it is still recorded as it came). A view that carries the
sample's bytes unchanged (:func:`carries_payload`) replaces the sample in the log, its channel
metadata naming the key and encoding (``KEY_METADATA``, ``ENCODING_METADATA``), and
:func:`payload_of` gives the bytes back. A new view is one more branch in :func:`views`.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from tplfd.bus import messages
from tplfd.bus.session import RawSample
from tplfd.errors import InputError
from tplfd.record import robot_model

BASE_FRAME = "base"
CAMERA_FRAME = "camera"
TOPIC_PREFIX = "/foxglove/"
KEY_METADATA = "zenoh_key"
ENCODING_METADATA = "zenoh_encoding"
_PATH_COLOURS = {messages.Demonstration: Color(r=0.2, g=0.5, b=1.0, a=1.0),
                 messages.Path: Color(r=1.0, g=0.4, b=0.1, a=1.0)}


def carries_payload(sample: RawSample) -> bool:
    """Whether the view of ``sample`` holds its payload unchanged (images), so that the log needs
    no other copy of it."""
    return sample.encoding.split(";")[0] in messages.IMAGE_ENCODINGS


def payload_of(view: bytes) -> bytes:
    """The sample's payload carried by a recorded view (see :func:`carries_payload`)."""
    return CompressedImage.FromString(view).data


class RecordedViews:
    """:func:`views` for a recording: every sample's, but a ``robot/state``'s at most once per
    ``period_s`` of the robot's own time ``t`` (its links' transforms cost ~1-2 ms a state: at
    1 kHz the recorder would fall behind for ever). Every state itself is recorded; the views of
    a robot at 100 Hz or slower are all kept."""

    def __init__(self, period_s: float = 0.01) -> None:
        self.period_s = period_s
        self._last_t: dict[str, float] = {}

    def __call__(self, sample: RawSample) -> Iterator[tuple[str, object]]:
        if sample.encoding == messages.encoding_of(messages.RobotState):
            try:
                t = messages.decode(sample.payload, messages.RobotState).t
            except InputError:
                return iter(())
            last = self._last_t.get(sample.key)
            if last is not None and last <= t < last + self.period_s * (1 - 1e-9):
                return iter(())
            self._last_t[sample.key] = t
        return views(sample)


def views(sample: RawSample) -> Iterator[tuple[str, object]]:
    """The Foxglove messages ``(topic, protobuf message)`` of one sample (none if it has no view)."""
    stamp = Timestamp()
    stamp.FromNanoseconds(sample.publish_time_ns or sample.received_ns)
    topic = TOPIC_PREFIX + sample.key
    mime = sample.encoding.split(";")[0]
    if carries_payload(sample):
        yield topic, CompressedImage(timestamp=stamp, frame_id=CAMERA_FRAME, data=sample.payload,
                                     format=mime.split("/")[1])
        return
    if mime != messages.JSON_ENCODING:
        return
    try:
        message = messages.decode(sample.payload)
    except InputError:
        return
    if isinstance(message, (messages.Demonstration, messages.Path)):
        points = message.path if isinstance(message, messages.Demonstration) else message.points
        yield topic, _line(sample.key, stamp, np.asarray(points)[:, 1:4], _PATH_COLOURS[type(message)])
    elif isinstance(message, messages.PlanReply):
        yield topic, _line(sample.key, stamp, np.asarray(message.path.points)[:, 1:4],
                           _PATH_COLOURS[messages.Path])
    elif isinstance(message, messages.RobotState):
        (x, y, z), (qx, qy, qz, qw) = message.tool_position, message.tool_quaternion
        yield topic, FrameTransform(timestamp=stamp, parent_frame_id=BASE_FRAME, child_frame_id="tool",
                                    translation=Vector3(x=x, y=y, z=z),
                                    rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))
        yield topic + robot_model.LINKS_SUFFIX, robot_model.link_transforms_view(message.q, stamp)
    elif isinstance(message, messages.LocaliseReply):
        yield topic, PosesInFrame(timestamp=stamp, frame_id=BASE_FRAME,
                                  poses=[_planar_pose(f) for f in message.frames])


def _line(entity_id: str, stamp: Timestamp, xyz: np.ndarray, colour: Color) -> SceneUpdate:
    """A SceneUpdate with one line strip through ``xyz`` : array, shape (T, 3)."""
    line = LinePrimitive(type=LinePrimitive.LINE_STRIP, thickness=0.005, color=colour,
                         pose=Pose(orientation=Quaternion(w=1.0)),
                         points=[Point3(x=x, y=y, z=z) for x, y, z in xyz])
    entity = SceneEntity(timestamp=stamp, frame_id=BASE_FRAME, id=entity_id, lines=[line])
    return SceneUpdate(entities=[entity])


def _planar_pose(frame: messages.FramePose) -> Pose:
    """A frame on the table: origin (x, y, 0), rotation ``angle`` about z."""
    half = 0.5 * frame.angle
    return Pose(position=Vector3(x=frame.position[0], y=frame.position[1], z=0.0),
                orientation=Quaternion(x=0.0, y=0.0, z=float(np.sin(half)), w=float(np.cos(half))))
