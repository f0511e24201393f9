"""The end-to-end demo over the bus, on the simulated UR5 (the main job).

    tplfd demo                                   # pick_place, recorded under recordings/
    tplfd demo --task glue --record glue.mcap --plot glue.png
    tplfd demo --endpoint tcp/127.0.0.1:7500     # another port (a router is started if none answers)

Uses the Zenoh router that answers on the endpoint or starts one, launches the services of
deploy/cell.toml (recorder, robot, camera, vision, learner, planner; each its own process), then:
1. teaches as on the real cell (section 3.2): for each demonstration the camera service captures
   the scene (``camera/capture`` -> ``camera/image``), and the scripted demonstrator of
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
import contextlib
import dataclasses
import pathlib
import sys
import threading
import time

import numpy as np

from tplfd.bus import messages
from tplfd.bus.session import Bus, wait_for_services
from tplfd.errors import BusError, InputError, TplfdError

SERVICES = ("recorder", "robot", "vision", "learner", "planner")   # what every feed needs
TEACH_PERIOD = 0.1   # s: the scripted demonstrator saves a way point every 0.1 s of its path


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
    services = SERVICES + CellFeed.services
    say(f"starting the cell on {cell.bus.endpoint} (services: {', '.join(services)})")
    with Launcher(cell, services=services) as launcher:
        up = launcher.wait_until_up(timeout_s=60.0)
        missing = sorted(set(services) - set(up))
        if missing:
            raise BusError(f"services {missing} did not come up within 60 s (see their output above)")
        say(f"services up: {', '.join(up)}" + (" (router started)" if launcher.started_router else ""))
        with Bus(cell.bus) as bus:
            result = run_demo(bus, args.task, args.demos, args.seed, teach_config, feed=CellFeed())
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


@dataclasses.dataclass(frozen=True)
class SimulatorFeed:
    """Demonstrations and scenes published by the demo itself, straight from the simulator: each
    demonstration's image on ``camera/image`` and its path on ``demo/<task>/<n>`` (no camera
    service, no teach mode: a teach log without a robot, the service tests)."""

    services: tuple[str, ...] = ()

    def demonstrate(self, bus: Bus, task: str, n_demos: int, seed: int, encoding: str,
                    timeout_s: float) -> tuple[object, list[str]]:
        """Publish the demonstrations; returns (Camera, image ids)."""
        from tplfd.sim import simulate_demos

        camera, images, paths, _ = simulate_demos(task, n_demos, seed)
        bus.wait_for_subscribers(bus.keys.camera_image())
        image_ids = [f"{task}-demo-{seed}-{n}" for n in range(n_demos)]
        for n, (image_id, image, path) in enumerate(zip(image_ids, images, paths)):
            publish_image(bus, image_id, image, camera.to_dict(), encoding)
            bus.publish(bus.keys.demo(task, n), messages.Demonstration(
                task=task, index=n, image_id=image_id, path=path.tolist(), camera=camera.to_dict()))
        return camera, image_ids

    def show_scene(self, bus: Bus, task: str, seed: int, index: int, camera: dict, timeout_s: float) -> str:
        """Publish new scene ``index``; returns its image id."""
        from tplfd.sim import simulate_scene

        image_id = f"{task}-scene-{seed}-{index}"
        publish_image(bus, image_id, simulate_scene(task, seed, index)[0], camera)
        return image_id


@dataclasses.dataclass(frozen=True)
class CellFeed:
    """Demonstrations taught as on the real cell: the camera service captures each scene and the
    scripted demonstrator drives the robot's teach mode through way points of its path (one
    every ``period`` s and the gripper changes); the robot publishes the demonstration. The robot
    goes home after the last one."""

    period: float = TEACH_PERIOD
    services: tuple[str, ...] = ("camera",)

    def demonstrate(self, bus: Bus, task: str, n_demos: int, seed: int, encoding: str,
                    timeout_s: float) -> tuple[object, list[str]]:
        """Capture and teach every demonstration; returns (Camera, image ids)."""
        from tplfd.sim import simulate_demos

        camera, _, paths, _ = simulate_demos(task, n_demos, seed)   # the demonstrator's hand
        image_ids = []
        for n, path in enumerate(paths):
            request = messages.CaptureRequest(task=task, seed=seed, scene="demo", index=n,
                                              n_demos=n_demos, encoding=encoding)
            image = capture(bus, request, timeout_s)
            teach_demonstration(bus, task, n, image, teach_waypoints(path, self.period), timeout_s,
                                self.period)
            image_ids.append(image.image_id)
        go_home(bus, timeout_s)
        return camera, image_ids

    def show_scene(self, bus: Bus, task: str, seed: int, index: int, camera: dict, timeout_s: float) -> str:
        """Capture new scene ``index`` with the camera service; returns its image id."""
        request = messages.CaptureRequest(task=task, seed=seed, scene="new", index=index)
        return capture(bus, request, timeout_s).image_id


def capture(bus: Bus, request: messages.CaptureRequest, timeout_s: float) -> messages.CameraImage:
    """Ask the camera service to capture a scene (it publishes the image on ``camera/image``)."""
    return bus.query(bus.keys.camera_capture(), request, messages.CameraImage, timeout_s=timeout_s)


def go_home(bus: Bus, timeout_s: float) -> None:
    """Send the robot home (``robot/command``) and wait until it is there and idle."""
    watch = RobotWatch(bus)
    try:
        bus.publish(bus.keys.robot_command(), messages.RobotCommand(command="home"))
        watch.wait_for_motion(timeout_s)
    finally:
        watch.close()


def teach_waypoints(path: np.ndarray, period: float = TEACH_PERIOD) -> np.ndarray:
    """The way points a user saves while moving the arm along ``path``: one every ``period`` s,
    the last point, and at each gripper change the point before it (old state) and after it (new
    state; the arm is at rest there). Section 3.2: the user saves way points, the path is
    interpolated between them.

    path : array, shape (T, 5)      t, x, y, z, g; t increasing
    returns : array, shape (K, 4)   x, y, z, g of the way points in order
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 5 or len(path) < 2:
        raise InputError(f"path must have shape (T, 5) with T >= 2, got {path.shape}")
    if not (np.isfinite(period) and period > 0):
        raise InputError(f"period must be a finite number of seconds > 0, got {period!r}")
    t, closed = path[:, 0], path[:, 4] >= 0.5
    changes = np.flatnonzero(np.diff(closed)) + 1
    rows = np.unique(np.r_[np.searchsorted(t, np.arange(t[0], t[-1], period)), changes - 1, changes,
                           len(t) - 1])
    return np.column_stack([path[rows, 1:4], closed[rows].astype(float)])


def pace_speed(waypoints: np.ndarray, period: float) -> float:
    """A tool speed (m/s) so fast that ``Teacher.path`` spaces the way points (K, 4) by its pause
    (``period``) alone: the taught path then keeps the demonstration's pace."""
    gaps = np.linalg.norm(np.diff(waypoints[:, :3], axis=0), axis=1)
    return 2.0 * max(float(gaps.max(initial=0.0)), 1e-3) / period


def teach_demonstration(bus: Bus, task: str, index: int, image: messages.CameraImage,
                        waypoints: np.ndarray, timeout_s: float, period: float = TEACH_PERIOD
                        ) -> messages.TeachReply:
    """Teach demonstration ``index`` of ``task`` in the scene of ``image`` on the robot: move to
    each way point (K, 4: x, y, z, g), set the gripper where it changes, save; end (the path
    ``period`` s from one way point to the next, see :func:`pace_speed`).

    returns : the robot's reply to "end" (the key of the Demonstration it published). On a
    rejected step the demonstration is cancelled and the BusError (with the robot's reason) raised.
    """
    def send(command: str, **fields) -> messages.TeachReply:
        return bus.query(bus.keys.robot_teach(), messages.TeachCommand(command=command, **fields),
                         messages.TeachReply, timeout_s=timeout_s)

    send("begin", task=task, index=index, image_id=image.image_id, camera=image.camera)
    try:
        gripper = None
        for *point, g in waypoints:
            send("move_to", point=point)
            if g != gripper:
                send("set_gripper", gripper=float(g))
                gripper = g
            send("save")
        return send("end", speed=pace_speed(waypoints, period), pause=period)
    except TplfdError:
        with contextlib.suppress(TplfdError):
            send("cancel")
        raise


def teach_over_bus(bus: Bus, task: str, n_demos: int, seed: int, teach_config: dict,
                   timeout_s: float = 600.0, encoding: str = "image/png",
                   errors: "ErrorWatch | None" = None, feed: "SimulatorFeed | CellFeed" = SimulatorFeed()):
    """Demonstrate ``task`` over the bus from ``feed`` and ask the learner to train on them.

    Images go as PNG or JPEG (``encoding``); once vision has published features for every
    demonstration image, a TrainRequest with ``teach_config`` goes to ``learner/train``. Vision,
    the learner and the feed's services must be up.
    errors : the watch that collects what the services reject (a new one if None)

    returns : (TrainReply, Camera) the learner's answer and the simulated camera
    """
    features = FeatureWatch(bus, errors or ErrorWatch(bus))
    camera, image_ids = feed.demonstrate(bus, task, n_demos, seed, encoding, timeout_s)
    features.wait_for(image_ids, timeout_s)
    say(f"{n_demos} demonstrations published and seen by vision; training ...")
    reply = bus.query(bus.keys.train(), messages.TrainRequest(task=task, config=teach_config),
                      messages.TrainReply, timeout_s=timeout_s)
    return reply, camera


def run_demo(bus: Bus, task: str, n_demos: int, seed: int, teach_config: dict,
             timeout_s: float = 600.0, feed: "SimulatorFeed | CellFeed" = SimulatorFeed()) -> DemoResult:
    """Teach ``task`` over the bus from ``feed``, plan a new scene, execute it; the services
    (``SERVICES`` and the feed's) must be up."""
    from tplfd.evaluate import compare_to_truth
    from tplfd.sim import simulate_scene

    keys = bus.keys
    timings: dict[str, float] = {}
    wait_for_services(bus, SERVICES + feed.services, timeout_s=30.0)
    errors = ErrorWatch(bus)

    clock = time.perf_counter()
    reply, camera = teach_over_bus(bus, task, n_demos, seed, teach_config, timeout_s, errors=errors, feed=feed)
    timings["teach"] = time.perf_counter() - clock
    robot = RobotWatch(bus)   # from here: the teach moves are not the reproduction
    say(f"model trained ({timings['teach']:.1f} s): relevant frames {reply.summary.get('relevant')}")

    clock = time.perf_counter()
    scene, truth, _ = simulate_scene(task, seed, index=0)
    features = FeatureWatch(bus, errors)
    image_id = feed.show_scene(bus, task, seed, 0, camera.to_dict(), timeout_s)
    features.wait_for([image_id], timeout_s)   # vision has the scene before the planner asks for it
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
    from tplfd_services.camera import encode_image

    data = encode_image(image, encoding)
    meta = messages.CameraImage(image_id=image_id, width=image.shape[1], height=image.shape[0],
                                encoding=encoding, stamp=time.time(), camera=camera)
    bus.publish_image(data, meta)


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

    def close(self) -> None:
        self._subscriber.undeclare()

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
