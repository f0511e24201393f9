"""The end-to-end demo over the bus, on the simulated UR5 (the main job).

    tplfd demo                                   # pick_place, recorded under recordings/
    tplfd demo --task glue --record glue.mcap --plot glue.png
    tplfd demo --endpoint tcp/127.0.0.1:7500     # another port (a router is started if none answers)

Uses the Zenoh router that answers on the endpoint or starts one, launches the services of
deploy/cell.toml (recorder, robot, vision, learner, planner; each its own process), then:
1. teaches: publishes the simulated camera image and path of each demonstration
   (``camera/image``, ``demo/<task>/<n>``) and asks the learner to train (``learner/train``);
2. reproduces: publishes a new scene (``camera/image``) and asks the planner (``planner/plan``),
   which localises the frames (vision), runs TP-GMR and the cut-in from the robot's tool point,
   plans the trajectory and sends it to the robot;
3. waits for the simulated UR5 to finish, prints the metrics (against the scene's true path), saves
   a plot, checks the recording, and stops what it started.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import threading
import time

import cv2
import numpy as np

from tplfd.bus import messages
from tplfd.bus.session import Bus, BusConfig, wait_for_services
from tplfd.errors import BusError, InputError

SERVICES = ("recorder", "robot", "vision", "learner", "planner")
IMAGE_SUFFIXES = {"image/png": ".png", "image/jpeg": ".jpg"}


def default_cell_file() -> pathlib.Path:
    """deploy/cell.toml of the checkout tplfd runs from."""
    return pathlib.Path(__file__).resolve().parents[3] / "deploy" / "cell.toml"


@dataclasses.dataclass
class DemoResult:
    """What one demo run produced and measured (lengths in metres, times in seconds)."""

    task: str
    train_summary: dict
    path: np.ndarray
    truth: np.ndarray
    errors: dict
    executed: np.ndarray            # (N, 3) tool positions streamed by the robot while it moved
    end_error: float                # final tool point vs the path's end
    duration: float                 # trajectory duration
    timings: dict
    scene: np.ndarray               # the new scene's image (H, W, 3)
    camera: object                  # its Camera
    frames_xy: np.ndarray           # (Q, 2) the relevant frames localised in it
    rejected: list = dataclasses.field(default_factory=list)   # Errors the services published
    recording: pathlib.Path | None = None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="pick_place", help="simulated task (default pick_place)")
    parser.add_argument("--demos", type=int, default=5, help="demonstrations (default 5, the paper's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated demonstrations and scene")
    parser.add_argument("--record", metavar="FILE.mcap", help="recording (default recordings/demo-TASK-TIME.mcap)")
    parser.add_argument("--plot", metavar="PNG", help="plot of the new scene (default beside the recording)")
    parser.add_argument("--config", metavar="CELL.toml", help="the cell's services (default deploy/cell.toml)")
    parser.add_argument("--endpoint", help="Zenoh router endpoint (default: the cell file's)")
    parser.add_argument("--no-hands", action="store_true",
                        help="no hand detector (vision) and no hand frame (teach)")
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.FIELD=VALUE",
                        help="teach config override sent with the train request, e.g. relevance.seed=1")


def run(args: argparse.Namespace) -> int:
    from tplfd import config as config_files
    from tplfd.launch import Launcher, load_cell_config

    cell = load_cell_config(args.config or default_cell_file())
    if args.endpoint:
        cell = dataclasses.replace(cell, bus=dataclasses.replace(cell.bus, endpoint=args.endpoint))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    record = pathlib.Path(args.record or f"recordings/demo-{args.task}-{stamp}.mcap")
    record.parent.mkdir(parents=True, exist_ok=True)
    models = record.parent / f"demo-{args.task}-{stamp}-models"
    cell = with_options(cell, {"recorder": {"out": str(record), "rotate-mb": False, "rotate-s": False}, "learner": {"models": str(models)},
                               "planner": {"models": str(models)}, "vision": {"no-hands": args.no_hands}})
    teach_config = config_files.apply_overrides({}, (['teach.hands="off"'] if args.no_hands else []) + args.set)
    say(f"starting the cell on {cell.bus.endpoint} (services: {', '.join(SERVICES)})")
    with Launcher(cell, services=SERVICES) as launcher:
        up = launcher.wait_until_up(timeout_s=60.0)
        missing = sorted(set(SERVICES) - set(up))
        if missing:
            raise BusError(f"services {missing} did not come up within 60 s (see their output above)")
        say(f"services up: {', '.join(up)}" + (" (router started)" if launcher.started_router else ""))
        with Bus(cell.bus) as bus:
            result = run_demo(bus, args.task, args.demos, args.seed, teach_config)
    result.recording = record
    print_result(result)
    plot = pathlib.Path(args.plot) if args.plot else record.with_suffix(".png")
    save_plot(plot, result)
    say(f"plot written to {plot}")
    check_recording(record)
    return 0


def with_options(cell, extra: dict[str, dict]):
    """The cell with ``extra`` options merged into the named services."""
    services = tuple(dataclasses.replace(s, options={**s.options, **extra.get(s.name, {})}) for s in cell.services)
    return dataclasses.replace(cell, services=services)


def say(line: str) -> None:
    print(f"[demo] {line}", file=sys.stderr, flush=True)


def teach_over_bus(bus: Bus, task: str, n_demos: int, seed: int, teach_config: dict,
                   timeout_s: float = 600.0, encoding: str = "image/png",
                   errors: "ErrorWatch | None" = None):
    """Publish the simulated demonstrations of ``task`` and ask the learner to train on them.

    Each demonstration is its image on ``camera/image`` (PNG or JPEG, ``encoding``) and its path
    on ``demo/<task>/<n>``; once vision has published features for every image, a TrainRequest
    with ``teach_config`` goes to ``learner/train``. Vision and the learner must be up.
    errors : the watch that collects what the services reject (a new one if None)

    returns : (TrainReply, Camera) the learner's answer and the simulated camera
    """
    from tplfd.sim import simulate_demos

    keys = bus.keys
    features = FeatureWatch(bus, errors or ErrorWatch(bus))
    camera, images, paths, _ = simulate_demos(task, n_demos, seed)
    bus.wait_for_subscribers(keys.camera_image())
    for n, (image, path) in enumerate(zip(images, paths)):
        image_id = f"{task}-demo-{seed}-{n}"
        publish_image(bus, image_id, image, camera.to_dict(), encoding)
        bus.publish(keys.demo(task, n), messages.Demonstration(task=task, index=n, image_id=image_id,
                                                               path=path.tolist(), camera=camera.to_dict()))
    features.wait_for([f"{task}-demo-{seed}-{n}" for n in range(n_demos)], timeout_s)
    say(f"{n_demos} demonstrations published and seen by vision; training ...")
    reply = bus.query(keys.train(), messages.TrainRequest(task=task, config=teach_config),
                      messages.TrainReply, timeout_s=timeout_s)
    return reply, camera


def run_demo(bus: Bus, task: str, n_demos: int, seed: int, teach_config: dict,
             timeout_s: float = 600.0) -> DemoResult:
    """Teach ``task`` over the bus, plan a new scene, execute it; the services must be up."""
    from tplfd.evaluate import compare_to_truth
    from tplfd.sim import simulate_scene

    keys = bus.keys
    timings: dict[str, float] = {}
    wait_for_services(bus, SERVICES, timeout_s=30.0)
    errors = ErrorWatch(bus)
    robot = RobotWatch(bus)

    clock = time.perf_counter()
    reply, camera = teach_over_bus(bus, task, n_demos, seed, teach_config, timeout_s, errors=errors)
    timings["teach"] = time.perf_counter() - clock
    say(f"model trained ({timings['teach']:.1f} s): relevant frames {reply.summary.get('relevant')}")

    clock = time.perf_counter()
    scene, truth, _ = simulate_scene(task, seed, index=0)
    image_id = f"{task}-scene-{seed}-0"
    publish_image(bus, image_id, scene, camera.to_dict())
    robot.wait_for_state(timeout_s=10.0)
    plan = bus.query(keys.plan(), messages.PlanRequest(task=task, image_id=image_id),
                     messages.PlanReply, timeout_s=timeout_s)
    timings["plan"] = time.perf_counter() - clock
    say(f"planned ({timings['plan']:.1f} s): {len(plan.path.points)} path points, "
        f"trajectory {plan.trajectory.duration:.1f} s; executing on the simulated UR5 ...")
    clock = time.perf_counter()
    executed = robot.wait_for_motion(timeout_s=plan.trajectory.duration + 30.0)
    timings["execute"] = time.perf_counter() - clock
    path = np.asarray(plan.path.points, float)
    end_error = float(np.linalg.norm(executed[-1] - path[-1, 1:4])) if len(executed) else float("nan")
    return DemoResult(task=task, train_summary=reply.summary, path=path, truth=truth,
                      errors=compare_to_truth(path, truth, camera.table_z), executed=executed,
                      end_error=end_error, duration=float(plan.trajectory.duration), timings=timings,
                      scene=scene, camera=camera,
                      frames_xy=np.array([f.position for f in plan.frames], float).reshape(-1, 2),
                      rejected=list(errors.errors))


def publish_image(bus: Bus, image_id: str, image: np.ndarray, camera: dict,
                  encoding: str = "image/png") -> None:
    """Publish ``image`` (H, W, 3) uint8 on ``camera/image``, encoded as PNG or JPEG."""
    if encoding not in IMAGE_SUFFIXES:
        raise InputError(f"image encoding {encoding!r} is not one of {', '.join(IMAGE_SUFFIXES)}")
    ok, data = cv2.imencode(IMAGE_SUFFIXES[encoding], image)
    if not ok:
        raise InputError(f"image {image_id} could not be encoded as {encoding}")
    meta = messages.CameraImage(image_id=image_id, width=image.shape[1], height=image.shape[0],
                                encoding=encoding, stamp=time.time(), camera=camera)
    bus.publish_image(data.tobytes(), meta)


class ErrorWatch:
    """Prints every Error a service publishes while the demo runs, and keeps them."""

    def __init__(self, bus: Bus) -> None:
        self.errors: list[messages.Error] = []
        self._subscriber = bus.subscribe(bus.keys.errors(), self._on_sample)

    def _on_sample(self, sample) -> None:
        error = messages.decode(sample.payload, messages.Error)
        self.errors.append(error)
        say(f"error from {error.service} on {error.key}: {error.reason}")


class FeatureWatch:
    """Which image ids the vision service has published features for."""

    def __init__(self, bus: Bus, errors: ErrorWatch) -> None:
        self._seen: set[str] = set()
        self._errors = errors
        self._changed = threading.Condition()
        self._subscriber = bus.subscribe(bus.keys.vision_features(), self._on_sample)

    def _on_sample(self, sample) -> None:
        message = messages.decode(sample.payload, messages.ImageFeatures)
        with self._changed:
            self._seen.add(message.image_id)
            self._changed.notify_all()

    def wait_for(self, image_ids: list[str], timeout_s: float) -> None:
        def vision_failed() -> bool:
            return any(e.service == "vision" for e in self._errors.errors)

        deadline = time.monotonic() + timeout_s
        with self._changed:
            while not (set(image_ids) <= self._seen or vision_failed()) and time.monotonic() < deadline:
                self._changed.wait(0.2)
            if not set(image_ids) <= self._seen:
                raise BusError(f"vision published no features for {sorted(set(image_ids) - self._seen)}"
                               + (" (it reported errors, see above)" if vision_failed() else f" within {timeout_s} s"))


class RobotWatch:
    """The robot's streamed state: the last one, and the tool positions during a motion."""

    def __init__(self, bus: Bus) -> None:
        self.last: messages.RobotState | None = None
        self._trace: list[list[float]] = []
        self._states: list[str] = []
        self._changed = threading.Condition()
        self._subscriber = bus.subscribe(bus.keys.robot_state(), self._on_sample)

    def _on_sample(self, sample) -> None:
        state = messages.decode(sample.payload, messages.RobotState)
        with self._changed:
            self.last = state
            self._states.append(state.status)
            if state.status == "moving":
                self._trace.append(list(state.tool_position))
            self._changed.notify_all()

    def wait_for_state(self, timeout_s: float) -> messages.RobotState:
        with self._changed:
            if not self._changed.wait_for(lambda: self.last is not None, timeout_s):
                raise BusError(f"no robot state on robot/state within {timeout_s} s")
            return self.last

    def wait_for_motion(self, timeout_s: float) -> np.ndarray:
        """Wait until the robot has moved and is idle again; the tool trace (N, 3)."""
        with self._changed:
            started = self._changed.wait_for(lambda: "moving" in self._states, 10.0)
            if not started:
                raise BusError("the robot did not start moving within 10 s of the plan")
            done = self._changed.wait_for(lambda: self.last.status in ("idle", "stopped", "fault"), timeout_s)
            if not done or self.last.status != "idle":
                raise BusError(f"the robot did not finish the trajectory (status {self.last.status!r})")
            return np.array(self._trace + [list(self.last.tool_position)], float).reshape(-1, 3)


def print_result(result: DemoResult) -> None:
    e = result.errors
    print(f"task {result.task}: relevant frames {result.train_summary.get('relevant')}, "
          f"{result.train_summary.get('n_components')} Gaussians")
    print("reproduced path vs the scene's true path (mm): " + ", ".join(f"{k} {v * 1e3:.1f}" for k, v in e.items()))
    print(f"executed by the simulated UR5: trajectory {result.duration:.2f} s, final tool point "
          f"{result.end_error * 1e3:.2f} mm from the path's end")
    print("timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items()))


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

    counts: dict[str, int] = {}
    with open(record, "rb") as stream:
        for _, channel, _ in make_reader(stream).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    total = sum(counts.values())
    print(f"recording {record}: {total} messages on {len(counts)} channels")
    for topic in sorted(counts):
        if not topic.startswith("/foxglove"):
            print(f"  {topic}: {counts[topic]}")
