"""The UR5 in Foxglove: its model and the pose of every link, for the live view and the recorder.

    /robot_description                    URDF text (JSON ``{"data": ...}``, schema std_msgs/String):
                                          the 3D panel's URDF layer, source "Topic"
    /foxglove/robot/model                 foxglove.SceneUpdate: one entity per link, locked to the
                                          link's frame, its collision mesh embedded (STL), so the
                                          arm shows in any replay without fetching a file
    /foxglove/<robot/state key>/links     foxglove.FrameTransforms per robot/state: base -> base_link
                                          and every URDF joint (Pinocchio FK, tplfd.motion.links)

The URDF's meshes are ``package://example-robot-data/...`` URIs: the live view serves them to
Foxglove (:func:`tplfd.motion.links.mesh_path`); the recording carries the URDF as an MCAP
attachment (``ur5.urdf``) too.
"""

from __future__ import annotations

import functools
import json
from typing import Iterator

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.ModelPrimitive_pb2 import ModelPrimitive
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from tplfd.motion.links import link_meshes, link_transforms, mesh_path, viewer_urdf

DESCRIPTION_TOPIC = "/robot_description"
DESCRIPTION_SCHEMA = "std_msgs/String"
DESCRIPTION_JSON_SCHEMA = {"type": "object", "properties": {"data": {"type": "string"}}}
MODEL_TOPIC = "/foxglove/robot/model"
LINKS_SUFFIX = "/links"
URDF_ATTACHMENT = ("ur5.urdf", "application/xml")
_ARM_COLOUR = Color(r=0.7, g=0.72, b=0.75, a=1.0)


def description_payload() -> bytes:
    """The ``/robot_description`` message: JSON ``{"data": URDF text}``."""
    return json.dumps({"data": viewer_urdf()}).encode()


def link_transforms_view(q, stamp: Timestamp) -> FrameTransforms:
    """Every link's pose in its parent link at joint positions ``q`` : array, shape (6,), rad."""
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=stamp, parent_frame_id=link.parent, child_frame_id=link.child,
                       translation=Vector3(x=link.translation[0], y=link.translation[1], z=link.translation[2]),
                       rotation=_quaternion(link.quaternion))
        for link in link_transforms(q)])


def model_views(stamp: Timestamp) -> Iterator[tuple[str, SceneUpdate]]:
    """The robot model ``(topic, SceneUpdate)``: one entity per link with its embedded meshes."""
    entities: dict[str, SceneEntity] = {}
    for mesh in link_meshes("collision"):
        entity = entities.setdefault(mesh.link, SceneEntity(timestamp=stamp, frame_id=mesh.link,
                                                            id=f"ur5/{mesh.link}", frame_locked=True))
        position = Vector3(x=mesh.translation[0], y=mesh.translation[1], z=mesh.translation[2])
        entity.models.append(ModelPrimitive(pose=Pose(position=position, orientation=_quaternion(mesh.quaternion)),
                                            scale=Vector3(x=1.0, y=1.0, z=1.0), color=_ARM_COLOUR,
                                            override_color=True, media_type="model/stl",
                                            data=_mesh_bytes(mesh.uri)))
    yield MODEL_TOPIC, SceneUpdate(entities=list(entities.values()))


@functools.cache
def _mesh_bytes(uri: str) -> bytes:
    return mesh_path(uri).read_bytes()


def _quaternion(xyzw: np.ndarray) -> Quaternion:
    x, y, z, w = (float(v) for v in xyzw)
    return Quaternion(x=x, y=y, z=z, w=w)
