"""The end-to-end demo over the bus, on the simulated UR5 (the main job).

    tplfd demo                                   # pick_place, recorded under recordings/
    tplfd demo --task glue --record glue.mcap --plot glue.png
    tplfd demo --endpoint tcp/127.0.0.1:7500     # another port (a router is started if none answers)
    tplfd demo --view                            # and watch it live in Foxglove (ws://127.0.0.1:8765)
    tplfd demo --projection top_view             # the ideal top-view camera instead of the cell's
    tplfd demo --look plain                      # parts of one matte colour: taught by their outlines

Uses the Zenoh router that answers on the endpoint or starts one, launches the services of
deploy/cell.toml (recorder, robot, camera, vision, learner, planner; each its own process), then:
1. teaches as on the real cell (section 3.2): for each demonstration the camera service captures
   the scene (``camera/capture`` -> ``camera/image``; its simulated camera, the cell file's
   ``[camera]``, renders the demonstration's scene named in the request's device options), and the scripted demonstrator of
   :mod:`tplfd.sim` drives the robot's teach mode (``robot/teach``) through way points of its
   path (one every 0.1 s, and the gripper changes); at the end the robot publishes
   ``demo/<task>/<n>``. The robot goes home, and the learner is asked to train
   (``learner/train``);
2. reproduces: the camera captures a new scene and the planner is asked (``planner/plan``),
   which localises the frames (vision), runs TP-GMR and the cut-in from the robot's tool point,
   plans the trajectory and sends it to the robot;
3. waits for the simulated UR5 to finish, prints the metrics (against the scene's true path), saves
   a plot, checks the recording, and stops what it started.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import time

import numpy as np

from tplfd.bus.client import say
from tplfd.bus.session import Bus
from tplfd.tools.simulated_cell import SERVICES, CellFeed, DemoResult, run_demo
from tplfd.errors import BusError, InputError
from tplfd.live_view import add_view_arguments, view_if_asked


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="pick_place", help="simulated task (default pick_place)")
    parser.add_argument("--demos", type=int, default=5, help="demonstrations (default 5, the paper's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated demonstrations and scene")
    parser.add_argument("--record", metavar="FILE.mcap", help="recording (default recordings/demo-TASK-TIME.mcap)")
    parser.add_argument("--plot", metavar="PNG", help="plot of the new scene (default beside the recording)")
    parser.add_argument("--config", metavar="CELL.toml", help="the cell's services (default deploy/cell.toml)")
    parser.add_argument("--endpoint", help="Zenoh router endpoint (default: the cell file's)")
    parser.add_argument("--projection", choices=("pinhole", "top_view"),
                        help="the simulated camera (default: the cell file's [camera.cell], else the "
                             "simulator's default, tplfd.sim.CellConfig)")
    parser.add_argument("--look", choices=("textured", "plain", "mixed"),
                        help="the simulated parts' look (default: the cell file's [camera.cell], else "
                             "textured); plain parts have no keypoints and are taught by their outline "
                             "frames (docs/outline.md)")
    parser.add_argument("--no-hands", action="store_true",
                        help="no hand detector (vision) and no hand frame (teach)")
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.FIELD=VALUE",
                        help="teach config override sent with the train request, e.g. relevance.seed=1")
    add_view_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd import config as config_files
    from tplfd.launch import Launcher, default_cell_file, load_cell_config, with_options

    cell_file = args.config or default_cell_file()
    cell = load_cell_config(cell_file)
    camera_set = camera_overrides(args)
    feed = CellFeed(cell=simulated_camera_cell(cell_file, camera_set))
    if args.endpoint:
        cell = dataclasses.replace(cell, bus=dataclasses.replace(cell.bus, endpoint=args.endpoint))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    record = pathlib.Path(args.record or f"recordings/demo-{args.task}-{stamp}.mcap")
    record.parent.mkdir(parents=True, exist_ok=True)
    models = record.parent / f"demo-{args.task}-{stamp}-models"
    cell = with_options(cell, {"recorder": {"out": str(record), "rotate-mb": False, "rotate-s": False}, "learner": {"models": str(models)},
                               "planner": {"models": str(models)}, "vision": {"no-hands": args.no_hands, "store": str(models / "vision")},
                               "camera": {"set": camera_set}})
    teach_config = config_files.apply_overrides({}, (['teach.hands="off"'] if args.no_hands else []) + args.set)
    services = SERVICES + feed.services
    say(f"starting the cell on {cell.bus.endpoint} (services: {', '.join(services)})")
    with Launcher(cell, services=services) as launcher:
        up = launcher.wait_until_up(timeout_s=60.0)
        missing = sorted(set(services) - set(up))
        if missing:
            raise BusError(f"services {missing} did not come up within 60 s (see their output above)")
        say(f"services up: {', '.join(up)}" + (" (router started)" if launcher.started_router else ""))
        with view_if_asked(args, cell.bus), Bus(cell.bus) as bus:
            result = run_demo(bus, args.task, args.demos, args.seed, teach_config, feed=feed)
    result.recording = record
    print_result(result)
    plot = pathlib.Path(args.plot) if args.plot else record.with_suffix(".png")
    save_plot(plot, result)
    say(f"plot written to {plot}")
    import cv2

    after = plot.with_name(plot.stem + "-after.png")
    cv2.imwrite(str(after), result.after)
    say(f"the scene after the task written to {after}")
    check_recording(record)
    return 0


def camera_overrides(args: argparse.Namespace) -> list[str]:
    """The camera service's ``--set`` overrides of the simulated cell from ``--projection`` and
    ``--look`` (none: the cell file's)."""
    return [f'cell.{name}="{value}"' for name, value in (("projection", args.projection), ("look", args.look))
            if value]


def simulated_camera_cell(cell_file, overrides: list[str]):
    """The simulated cell that the camera service of ``cell_file`` renders (its ``[camera]``, with
    the service's ``--set`` ``overrides``), which the demonstrator and the truth must share;
    InputError if that camera is not the simulator's."""
    from tplfd.hw.cameras import SimCameraConfig
    from tplfd.hw.cell import SERVICE_CAMERA, load_camera_config
    from tplfd.sim.camera_device import sim_cell

    camera = load_camera_config(cell_file, SERVICE_CAMERA, overrides)
    if not isinstance(camera, SimCameraConfig):
        raise InputError(f"tplfd demo runs the simulated cell: the [camera] of {cell_file} must be "
                         f"type = \"sim\", not a {type(camera).__name__}")
    return sim_cell(camera)


def print_result(result: DemoResult) -> None:
    from tplfd.vision.heights import heights_text

    e = result.errors
    print(f"task {result.task}: relevant frames {result.train_summary.get('relevant')}, "
          f"{result.train_summary.get('n_components')} Gaussians")
    print("heights of the relevant frames above the table (mm, inferred from the demonstrations): "
          + heights_text(result.train_summary.get("heights", {})))
    print("reproduced path vs the scene's true path: " + ", ".join(metric_text(k, v) for k, v in e.items()))
    print(f"executed by the simulated UR5: trajectory {result.duration:.2f} s, final tool point "
          f"{result.end_error * 1e3:.2f} mm from the path's end")
    if result.outcome is not None:
        o = result.outcome
        print(f"task outcome in the simulated cell: {o.part} {'placed' if o.gripped else 'not gripped'}, "
              f"{o.position_error * 1e3:.1f} mm and {np.degrees(o.angle_error):.1f} deg from its target: "
              f"{'success' if o.success else 'failure'} (3 mm, 3 deg)")
    print("timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items()))


def metric_text(key: str, value: float) -> str:
    """One metric of tplfd.evaluate.compare_to_truth: metres shown in mm, the yaw (rad) in deg."""
    if key.startswith("yaw"):
        return f"{key} {np.degrees(value):.2f} deg"
    return f"{key} {value * 1e3:.1f} mm"


def save_plot(png: pathlib.Path, result: DemoResult) -> None:
    """The new scene, its localised frames, the reproduced, true and executed paths."""
    from tplfd.plot import plot_reproduction

    executed = np.column_stack([np.zeros(len(result.executed)), result.executed, np.zeros(len(result.executed))])
    plot_reproduction(png, result.scene, result.camera, result.frames_xy,
                      [f"frame {q}" for q in range(len(result.frames_xy))], result.path, result.truth,
                      executed=executed)


def check_recording(record: pathlib.Path) -> None:
    """Read the recording back with the mcap reader and print what it holds."""
    from mcap.reader import make_reader

    from tplfd.record.foxglove import KEY_METADATA

    counts: dict[str, int] = {}
    with open(record, "rb") as stream:
        for _, channel, _ in make_reader(stream).iter_messages():
            topic = channel.metadata.get(KEY_METADATA, channel.topic)   # an image: its Foxglove view
            counts[topic] = counts.get(topic, 0) + 1
    total = sum(counts.values())
    print(f"recording {record}: {total} messages on {len(counts)} channels")
    for topic in sorted(counts):
        if not topic.startswith("/foxglove"):
            print(f"  {topic}: {counts[topic]}")
