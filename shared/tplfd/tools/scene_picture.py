"""A picture of the 3D scene of a recording, drawn from what it recorded (matplotlib): the UR5 at
several moments of its last motion (its links placed by the recorded FrameTransforms), the demonstrated
paths and the reproduced one (the recorded SceneUpdate lines), in the robot base frame.

    python -m tplfd.tools.scene_picture recordings/demo-glue.mcap docs/scene.png [--poses 6]

What Foxglove's 3D panel shows when the log is opened there, seen from one viewpoint.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np
import pinocchio as pin
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader

from tplfd.errors import InputError
from tplfd.motion.links import BASE_FRAME
from tplfd.record.robot_model import LINKS_SUFFIX

ARM = ("base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
       "wrist_3_link", "tool0", "tool")


def frame_origins(transforms: FrameTransforms) -> dict[str, np.ndarray]:
    """The origin (3,) in ``base`` of every frame of one FrameTransforms, by composing the chain."""
    steps = {}
    for t in transforms.transforms:
        pose = np.eye(4)
        pose[:3, :3] = pin.Quaternion(np.array([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])).matrix()
        pose[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
        steps[t.child_frame_id] = (t.parent_frame_id, pose)
    in_base: dict[str, np.ndarray] = {BASE_FRAME: np.eye(4)}

    def resolve(frame: str) -> np.ndarray:
        if frame not in in_base:
            parent, pose = steps[frame]
            in_base[frame] = resolve(parent) @ pose
        return in_base[frame]

    return {frame: resolve(frame)[:3, 3] for frame in steps}


def read_scene(path: pathlib.Path) -> tuple[list[FrameTransforms], dict[str, np.ndarray]]:
    """The links' transforms of every robot state (in log order, the tool's transform added) and the
    lines of every path topic ({topic: (N, 3)}, the last message of each) of the recording ``path``."""
    states, tools, lines = [], [], {}
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if channel.topic.endswith(LINKS_SUFFIX):
                states.append(FrameTransforms.FromString(message.data))
            elif channel.topic.startswith("/foxglove/") and channel.topic.endswith("robot/state"):
                tools.append(FrameTransform.FromString(message.data))
            elif channel.topic.startswith("/foxglove/") and ("/demo/" in channel.topic or channel.topic.endswith("planner/path")):
                for entity in SceneUpdate.FromString(message.data).entities:
                    for line in entity.lines:
                        lines[channel.topic] = np.array([[p.x, p.y, p.z] for p in line.points])
    for links, tool in zip(states, tools):   # each state: its tool transform, then its links'
        links.transforms.append(tool)
    if not states:
        raise InputError(f"{path}: no robot link transforms (topics ending in {LINKS_SUFFIX}): recorded "
                         "before the UR5 model was recorded, or without the Foxglove views")
    return states, lines


def last_motion(arms: list[np.ndarray], pause: int = 20) -> tuple[int, int]:
    """First and last index of the last motion (the reproduction, after the teach moves): the states
    that move, with pauses shorter than ``pause`` states. arms : per state, the points (L, 3)."""
    moving = [i for i in range(1, len(arms)) if np.abs(arms[i] - arms[i - 1]).max() > 1e-4]
    if not moving:
        return len(arms) - 1, len(arms) - 1
    start = len(moving) - 1
    while start > 0 and moving[start] - moving[start - 1] < pause:
        start -= 1
    return moving[start] - 1, moving[-1]


def draw(path: pathlib.Path, out: pathlib.Path, n_poses: int = 6) -> None:
    """Write the picture of the recording ``path`` to ``out`` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    states, lines = read_scene(path)
    arms = [np.array([frame_origins(s)[link] for link in ARM]) for s in states]
    start, end = last_motion(arms)
    chosen = np.unique(np.linspace(start, end, n_poses).round().astype(int))
    figure = plt.figure(figsize=(8, 6))
    axes = figure.add_subplot(projection="3d")
    for k, index in enumerate(chosen):
        arm = arms[index]
        shade = 0.25 + 0.75 * k / max(len(chosen) - 1, 1)
        axes.plot(*arm.T, "-o", color=(0.2, 0.2, 0.25, shade), linewidth=4, markersize=3,
                  label="UR5 (recorded link transforms)" if k == len(chosen) - 1 else None)
    for topic, xyz in sorted(lines.items()):
        reproduced = topic.endswith("planner/path")
        axes.plot(*xyz.T, color="tab:orange" if reproduced else "tab:blue", linewidth=2.5 if reproduced else 0.8,
                  label="reproduced path" if reproduced else None)
    if any("/demo/" in topic for topic in lines):
        axes.plot([], [], color="tab:blue", linewidth=0.8, label="demonstrations")
    axes.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title=f"{path.name}: the scene from the recording")
    axes.set_box_aspect((1, 1, 0.7))
    axes.view_init(elev=25, azim=-60)
    axes.legend(loc="upper left", fontsize=8)
    figure.tight_layout()
    figure.savefig(out, dpi=110)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", type=pathlib.Path, help="an MCAP file written by the recorder")
    parser.add_argument("out", type=pathlib.Path, help="the PNG to write")
    parser.add_argument("--poses", type=int, default=6, help="arm poses drawn along the motion (default 6)")
    args = parser.parse_args(argv)
    try:
        draw(args.recording, args.out, args.poses)
    except InputError as error:
        parser.exit(2, f"scene_picture: error: {error}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
