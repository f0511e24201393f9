"""The UR5 as a viewer draws it: its URDF (example-robot-data's, meshes included) and the pose of
every link at joint positions q, by forward kinematics on the same Pinocchio model the planner uses.

    urdf = viewer_urdf()                      # URDF text, links named as in the transforms
    for link in link_transforms(q):           # q : (6,) rad
        print(link.parent, "->", link.child, link.translation, link.quaternion)

Frame names: tplfd's robot base frame is ``base`` (paths, tool poses: :mod:`tplfd.record.foxglove`),
which is the URDF's ``base_link``; the transforms start with ``base -> base_link`` (identity) and
then follow the URDF's joints. Two links of the original URDF are changed so that the tree has one
root and no clash with ``base``: ``world`` (an identity above ``base_link``) is dropped, and the
URDF's own ``base`` (the UR controller's base, rotated by pi about z) is renamed
``controller_base``. Mesh file names stay ``package://example-robot-data/...`` URIs: see
:func:`mesh_path` for the file behind one.
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from tplfd.errors import InputError
from tplfd.motion.ur5_model import ur5_urdf_path

BASE_FRAME = "base"                      # tplfd's robot base frame
ROOT_LINK = "base_link"                  # the URDF link it is
DROPPED_LINK = "world"
RENAMED_LINKS = {"base": "controller_base"}
PACKAGE_PREFIX = "package://example-robot-data/"


@dataclasses.dataclass(frozen=True)
class LinkTransform:
    """The pose of link ``child`` in link ``parent``: translation (3,) metres, quaternion (4,) x, y, z, w."""

    parent: str
    child: str
    translation: np.ndarray
    quaternion: np.ndarray


@dataclasses.dataclass(frozen=True)
class LinkMesh:
    """A mesh drawn in link ``link``: its URI, and the pose of the mesh in the link's frame
    (translation (3,), quaternion (4,) x, y, z, w)."""

    link: str
    uri: str
    translation: np.ndarray
    quaternion: np.ndarray


@functools.cache
def _tree() -> ElementTree.ElementTree:
    tree = ElementTree.parse(ur5_urdf_path())
    robot = tree.getroot()
    for element in list(robot):
        if element.tag == "link" and element.get("name") == DROPPED_LINK:
            robot.remove(element)
        elif element.tag == "joint" and element.find("parent").get("link") == DROPPED_LINK:
            robot.remove(element)
    renamed = [(link, "name") for link in robot.findall("link")]
    renamed += [(end, "link") for joint in robot.findall("joint") for end in (joint.find("parent"), joint.find("child"))]
    for element, attribute in renamed:
        element.set(attribute, RENAMED_LINKS.get(element.get(attribute), element.get(attribute)))
    return tree


def viewer_urdf() -> str:
    """The UR5's URDF text with the link names of :func:`link_transforms` (see the module doc)."""
    return ElementTree.tostring(_tree().getroot(), encoding="unicode")


@functools.cache
def _joints() -> tuple[tuple[str, str], ...]:
    """(parent link, child link) of every joint of the viewer's URDF, in file order."""
    return tuple((joint.find("parent").get("link"), joint.find("child").get("link"))
                 for joint in _tree().getroot().findall("joint"))


@functools.cache
def _model() -> tuple[pin.Model, dict[str, int]]:
    model = pin.buildModelFromUrdf(str(ur5_urdf_path()))
    original = {new: old for old, new in RENAMED_LINKS.items()}
    links = {link for joint in _joints() for link in joint}
    frames = {link: model.getFrameId(original.get(link, link), pin.FrameType.BODY) for link in links}
    return model, frames


def link_names() -> list[str]:
    """Every link of the viewer's URDF, the root first."""
    return [ROOT_LINK] + [child for _, child in _joints()]


def link_transforms(q) -> list[LinkTransform]:
    """The pose of every link in its parent link at joint positions ``q``, by Pinocchio's forward
    kinematics, after ``base -> base_link`` (identity).

    Parameters
    ----------
    q : array, shape (6,)
        joint positions, rad (shoulder pan, shoulder lift, elbow, wrist 1, 2, 3)

    Returns
    -------
    list of LinkTransform
        one per URDF joint, plus the first (``base`` -> ``base_link``)
    """
    q = np.asarray(q, dtype=float)
    model, frames = _model()
    if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
        raise InputError(f"q must be {model.nq} finite joint positions (rad), got {np.asarray(q).tolist()}")
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    transforms = [LinkTransform(BASE_FRAME, ROOT_LINK, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))]
    for parent, child in _joints():
        relative = data.oMf[frames[parent]].actInv(data.oMf[frames[child]])
        transforms.append(LinkTransform(parent, child, relative.translation.copy(),
                                        pin.Quaternion(relative.rotation).coeffs().copy()))
    return transforms


def link_meshes(kind: str = "collision") -> list[LinkMesh]:
    """The meshes of every link: ``kind`` "collision" (STL, ~270 kB for the arm) or "visual" (Collada,
    ~6.5 MB), with their placement in the link (the URDF's ``origin``)."""
    if kind not in ("collision", "visual"):
        raise InputError(f"mesh kind must be 'collision' or 'visual', got {kind!r}")
    meshes = []
    for link in _tree().getroot().findall("link"):
        for shape in link.findall(kind):
            mesh = shape.find("geometry/mesh")
            if mesh is None:
                continue
            origin = shape.find("origin")
            xyz = np.array((origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split(), float)
            rpy = np.array((origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split(), float)
            quaternion = pin.Quaternion(pin.rpy.rpyToMatrix(*rpy)).coeffs().copy()
            meshes.append(LinkMesh(link.get("name"), mesh.get("filename"), xyz, quaternion))
    return meshes


def mesh_path(uri: str) -> pathlib.Path:
    """The file of a ``package://example-robot-data/...`` URI of the URDF; InputError for another
    URI or one that leaves the package (``..``)."""
    if not uri.startswith(PACKAGE_PREFIX):
        raise InputError(f"{uri!r} is not a mesh of example-robot-data ({PACKAGE_PREFIX}...)")
    package = ur5_urdf_path().parents[3]           # .../share/example-robot-data
    path = (package / uri[len(PACKAGE_PREFIX):]).resolve()
    if package.resolve() not in path.parents or not path.is_file():
        raise InputError(f"{uri!r} names no file of example-robot-data")
    return path
