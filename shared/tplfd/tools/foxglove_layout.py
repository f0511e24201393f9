"""The Foxglove layout shipped as ``deploy/foxglove-layout.json``, built with the SDK's layout classes.

    python -m tplfd.tools.foxglove_layout deploy/foxglove-layout.json [--cell cell1]

Three panels side by side: the 3D scene (fixed frame ``base``: the UR5 from
``/foxglove/robot/model`` and, hidden, as a URDF layer from ``/robot_description``; the reproduced
path; the tool and every link), the camera image, and the learner's progress as raw messages. The
topics are those of ``tplfd view`` and of the recordings (tplfd.live_view, tplfd.record.foxglove).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from foxglove import layouts

from tplfd.bus.keys import Keys
from tplfd.record.foxglove import BASE_FRAME, TOPIC_PREFIX
from tplfd.record.robot_model import DESCRIPTION_TOPIC, MODEL_TOPIC


def layout(cell: str = "cell1") -> layouts.Layout:
    """The layout for the keys of ``cell``."""
    keys = Keys(cell)
    scene_topics = {MODEL_TOPIC: layouts.BaseRendererSceneUpdateTopicSettings(visible=True)}
    scene_topics[TOPIC_PREFIX + keys.planner_path()] = layouts.BaseRendererSceneUpdateTopicSettings(visible=True)
    robot = layouts.BaseRendererUrdfLayerSettings(visible=False, layer_id="foxglove.Urdf", label="UR5 (URDF)",
                                                  instance_id="ur5", source_type="topic", topic=DESCRIPTION_TOPIC,
                                                  control_mode="transforms")
    scene = layouts.ThreeDeePanel(title="cell", config=layouts.ThreeDeeConfig(
        fixed_frame=BASE_FRAME, follow_tf=BASE_FRAME, topics=scene_topics, layers={"ur5": robot}))
    camera = layouts.ImagePanel(title="camera", config=layouts.ImageConfig(
        image_mode=layouts.ImageModeConfig(image_topic=TOPIC_PREFIX + keys.camera_image())))
    progress = layouts.RawMessagesPanel(title="teach progress", config=layouts.RawMessagesConfig(
        topic_path=keys.progress("learner")))
    return layouts.Layout(content=layouts.SplitContainer(direction="row", items=[
        layouts.SplitItem(proportion=2, content=scene), layouts.SplitItem(proportion=1, content=camera),
        layouts.SplitItem(proportion=1, content=progress)]))


def layout_json(cell: str = "cell1") -> str:
    """The layout of ``cell`` as the file's text (indented JSON)."""
    return json.dumps(json.loads(layout(cell).to_json()), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", type=pathlib.Path, help="the layout file to write")
    parser.add_argument("--cell", default="cell1", help="the cell whose keys the panels show (default cell1)")
    args = parser.parse_args(argv)
    args.out.write_text(layout_json(args.cell), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
