"""The simulated cell driven over the bus: demonstrations fed from the simulator, taught over the
bus, a new scene planned and executed on the simulated UR5 (what ``tplfd demo`` runs).

    with Bus(cell.bus) as bus:
        result = run_demo(bus, "glue", n_demos=5, seed=0, teach_config={}, feed=CellFeed())

Two feeds of demonstrations: :class:`CellFeed` as on the real cell (the camera service captures,
the robot's teach mode records), :class:`SimulatorFeed` straight from the simulator (no camera
service, no teach mode).
"""

from __future__ import annotations

import dataclasses
import pathlib
import time

import numpy as np

from tplfd.bus import messages
from tplfd.bus.client import (TEACH_PERIOD, ErrorWatch, FeatureWatch, RobotWatch, capture, go_home,
                              publish_image, say, teach_demonstration, teach_waypoints)
from tplfd.bus.client import plan as plan_over_bus
from tplfd.bus.session import Bus, wait_for_services

SERVICES = ("recorder", "robot", "vision", "learner", "planner")   # what every feed needs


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
    outcome: object = None          # tplfd.sim.outcome.Outcome of the executed trajectory, or None
    after: np.ndarray | None = None  # the scene after the task, rendered (H, W, 3)


@dataclasses.dataclass(frozen=True)
class SimulatorFeed:
    """Demonstrations and scenes published by the demo itself, straight from the simulator: each
    demonstration's image on ``camera/image`` and its path on ``demo/<task>/<n>`` (no camera
    service, no teach mode: a teach log without a robot, the service tests).

    cell : the simulated cell (tplfd.sim.CellConfig; None: the default)
    """

    services: tuple[str, ...] = ()
    cell: object = None

    @property
    def sim_cell(self):
        from tplfd.sim import CellConfig

        return self.cell or CellConfig()

    def demonstrate(self, bus: Bus, task: str, n_demos: int, seed: int, encoding: str,
                    timeout_s: float) -> tuple[object, list[str]]:
        """Publish the demonstrations; returns (Camera, image ids)."""
        from tplfd.sim import simulate_demos

        camera, images, paths, _ = simulate_demos(task, n_demos, seed, self.sim_cell)
        bus.wait_for_subscribers(bus.keys.camera_image())
        image_ids = [f"{task}-demo-{seed}-{n}" for n in range(n_demos)]
        for n, (image_id, image, path) in enumerate(zip(image_ids, images, paths)):
            publish_image(bus, image_id, image, camera.to_dict(), encoding)
            bus.publish(bus.keys.demo(task, n), messages.Demonstration.of_path(
                path, task=task, index=n, image_id=image_id, camera=camera.to_dict()))
        return camera, image_ids

    def show_scene(self, bus: Bus, task: str, seed: int, index: int, camera: dict, timeout_s: float) -> str:
        """Publish new scene ``index``; returns its image id."""
        from tplfd.sim import simulate_scene

        image_id = f"{task}-scene-{seed}-{index}"
        publish_image(bus, image_id, simulate_scene(task, seed, index, self.sim_cell)[0], camera)
        return image_id


@dataclasses.dataclass(frozen=True)
class CellFeed(SimulatorFeed):
    """Demonstrations taught as on the real cell: the camera service captures each scene (its
    simulated camera, ``cell`` the cell it renders: that of the cell file's ``[camera]``) and the
    scripted demonstrator drives the robot's teach mode through way points of its path (one every
    ``period`` s and the gripper changes); the robot publishes the demonstration. The robot goes
    home after the last one."""

    period: float = TEACH_PERIOD
    services: tuple[str, ...] = ("camera",)

    def demonstrate(self, bus: Bus, task: str, n_demos: int, seed: int, encoding: str,
                    timeout_s: float) -> tuple[object, list[str]]:
        """Capture and teach every demonstration; returns (the camera's model, image ids).

        The first capture is asked before the demonstrator's paths are drawn: the simulator draws
        a set's scenes and paths together, so the camera renders the set (at its first capture)
        while this process renders it too for the paths, the two at once instead of one after
        the other (5 s of CPU each for pick_place's 5 pinhole images)."""
        from concurrent.futures import ThreadPoolExecutor

        from tplfd.sim import simulate_demos
        from tplfd.vision.camera import Camera

        def request(n: int) -> messages.CaptureRequest:
            scene = {"task": task, "seed": seed, "scene": "demo", "index": n, "n_demos": n_demos}
            return messages.CaptureRequest(reason=f"demonstration {n} of {task}",
                                           image_id=f"{task}-demo-{seed}-{n}", encoding=encoding, device=scene)

        with ThreadPoolExecutor(1, thread_name_prefix="first-capture") as pool:
            first = pool.submit(capture, bus, request(0), timeout_s)
            _, _, paths, _ = simulate_demos(task, n_demos, seed, self.sim_cell)   # the demonstrator's hand
            images = [first.result()]
        for n, path in enumerate(paths):
            if n:
                images.append(capture(bus, request(n), timeout_s))
            teach_demonstration(bus, task, n, images[n], teach_waypoints(path, self.period), timeout_s,
                                self.period)
        go_home(bus, timeout_s)
        return Camera.from_dict(images[0].camera), [image.image_id for image in images]

    def show_scene(self, bus: Bus, task: str, seed: int, index: int, camera: dict, timeout_s: float) -> str:
        """Capture new scene ``index`` with the camera service; returns its image id."""
        scene = {"task": task, "seed": seed, "scene": "new", "index": index}
        request = messages.CaptureRequest(reason=f"new scene of {task}", image_id=f"{task}-scene-{seed}-{index}",
                                          device=scene)
        return capture(bus, request, timeout_s).image_id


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
    # these demonstrations only: a learner may hold more, restored from its store
    reply = bus.query(bus.keys.train(), messages.TrainRequest(task=task, indices=list(range(n_demos)),
                                                              config=teach_config),
                      messages.TrainReply, timeout_s=timeout_s)
    return reply, camera


def task_after(task_name: str, seed: int, poses: dict, trajectory: messages.Trajectory, cell):
    """Where the executed trajectory left the parts (tplfd.sim.outcome: the part carried from the
    gripper's closing to its opening, the tool by forward kinematics of every sample) and the
    scene then, rendered in ``cell`` (a tplfd.sim.CellConfig); (Outcome or None, image (H, W, 3))."""
    from tplfd.motion import UR5Kinematics
    from tplfd.sim import make_task
    from tplfd.sim.outcome import carry, executed_path, task_outcome
    from tplfd.sim.scene import render_scene

    task = make_task(task_name)
    executed = executed_path(trajectory.t, trajectory.q, trajectory.g, UR5Kinematics())
    placed, _ = carry(task, poses, executed)
    after = render_scene(task, {**poses, **placed}, np.random.default_rng([seed, 2]), cell)
    return task_outcome(task, poses, executed), after


def run_demo(bus: Bus, task: str, n_demos: int, seed: int, teach_config: dict,
             timeout_s: float = 600.0, feed: "SimulatorFeed | CellFeed" = SimulatorFeed()) -> DemoResult:
    """Teach ``task`` over the bus from ``feed``, plan a new scene, execute it; the services
    (``SERVICES`` and the feed's) must be up."""
    from tplfd.evaluate import compare_to_truth
    from tplfd.sim import make_task, simulate_scene
    from tplfd.sim.outcome import held_yaw_period

    timings: dict[str, float] = {}
    wait_for_services(bus, SERVICES + feed.services, timeout_s=30.0)
    errors = ErrorWatch(bus)

    clock = time.perf_counter()
    reply, camera = teach_over_bus(bus, task, n_demos, seed, teach_config, timeout_s, errors=errors, feed=feed)
    timings["teach"] = time.perf_counter() - clock
    robot = RobotWatch(bus)   # from here: the teach moves are not the reproduction
    say(f"model trained ({timings['teach']:.1f} s): relevant frames {reply.summary.get('relevant')}")

    clock = time.perf_counter()
    scene, truth, scene_poses = simulate_scene(task, seed, 0, feed.sim_cell)
    features = FeatureWatch(bus, errors)
    image_id = feed.show_scene(bus, task, seed, 0, camera.to_dict(), timeout_s)
    features.wait_for([image_id], timeout_s)   # vision has the scene before the planner asks for it
    robot.wait_for_state(timeout_s=10.0)
    plan, trajectory = plan_over_bus(bus, messages.PlanRequest(task=task, image_id=image_id), timeout_s)
    timings["plan"] = time.perf_counter() - clock
    say(f"planned ({timings['plan']:.1f} s): {len(plan.path.points)} path points, "
        f"trajectory {trajectory.duration:.1f} s; executing on the simulated UR5 ...")
    clock = time.perf_counter()
    executed = robot.wait_for_motion(timeout_s=trajectory.duration + 30.0)
    timings["execute"] = time.perf_counter() - clock
    path = plan.path.array()
    end_error = float(np.linalg.norm(executed[-1] - path[-1, 1:4])) if len(executed) else float("nan")
    outcome, after = task_after(task, seed, scene_poses, trajectory, feed.sim_cell)
    return DemoResult(task=task, train_summary=reply.summary, path=path, truth=truth, outcome=outcome, after=after,
                      errors=compare_to_truth(path, truth, camera.table_z,
                                              yaw_period=held_yaw_period(make_task(task))), executed=executed,
                      end_error=end_error, duration=float(trajectory.duration), timings=timings,
                      scene=scene, camera=camera,
                      frames_xy=np.array([f.position for f in plan.frames], float).reshape(-1, 2),
                      rejected=list(errors.errors))


