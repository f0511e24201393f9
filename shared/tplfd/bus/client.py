"""A client of the cell's services over the bus: capture an image, teach a demonstration in the
robot's teach mode, send the robot home, publish an image, plan (the reply and its trajectory), and watch what the services publish
(errors, features, robot state).

    with Bus(BusConfig()) as bus:
        image = capture(bus, messages.CaptureRequest(reason="new scene"), timeout_s=30.0)
        robot = RobotWatch(bus)
        print(robot.wait_for_state(timeout_s=5.0).tool_position)

The benchmarks, the sample recordings, the demo (:mod:`tplfd.tools.simulated_cell`) and the tests use
it; every function takes an open :class:`~tplfd.bus.session.Bus`.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

import numpy as np

from tplfd.bus import messages
from tplfd.bus.images import encode_image
from tplfd.bus.session import Bus
from tplfd.errors import BusError, InputError, TplfdError

TEACH_PERIOD = 0.1   # s: the scripted demonstrator saves a way point every 0.1 s of its path


def say(line: str) -> None:
    """A progress line of the demo on stderr.

    Parameters
    ----------
    line : str
        Printed after ``[demo]``.
    """
    print(f"[demo] {line}", file=sys.stderr, flush=True)


def capture(bus: Bus, request: messages.CaptureRequest, timeout_s: float) -> messages.CameraImage:
    """Ask the camera service to capture an image now; it publishes it on ``camera/image``.

    Parameters
    ----------
    bus : Bus
        An open session.
    request : messages.CaptureRequest
        Why (and optionally which scene) to capture.
    timeout_s : float
        s to wait for the answer.

    Returns
    -------
    messages.CameraImage
        The image's id, size, encoding and camera model.

    Raises
    ------
    BusError
        If no camera answers in time or it answers with an error.
    """
    return bus.query(bus.keys.camera_capture(), request, messages.CameraImage, timeout_s=timeout_s)


def go_home(bus: Bus, timeout_s: float) -> None:
    """Send the robot home (``robot/command``) and wait until it is there and idle.

    Parameters
    ----------
    bus : Bus
        An open session.
    timeout_s : float
        s the motion may take.

    Raises
    ------
    BusError
        If the robot does not start moving within 10 s or does not end idle in time.
    """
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

    Parameters
    ----------
    path : ndarray, shape (T, 5) or (T, 6)
        t (s, increasing), x, y, z (m), g; the tool's yaw (rad) last if 6 columns.
    period : float
        s between saved way points, > 0.

    Returns
    -------
    ndarray, shape (K, 4) or (K, 5)
        x, y, z, g of the way points in order, with the yaw last if the path has one.

    Raises
    ------
    InputError
        If the path or the period is malformed.
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] not in (5, 6) or len(path) < 2:
        raise InputError(f"path must have shape (T, 5) or (T, 6) with T >= 2, got {path.shape}")
    if not (np.isfinite(period) and period > 0):
        raise InputError(f"period must be a finite number of seconds > 0, got {period!r}")
    t, closed = path[:, 0], path[:, 4] >= 0.5
    changes = np.flatnonzero(np.diff(closed)) + 1
    rows = np.unique(np.r_[np.searchsorted(t, np.arange(t[0], t[-1], period)), changes - 1, changes,
                           len(t) - 1])
    return np.column_stack([path[rows, 1:4], closed[rows].astype(float), path[rows, 5:]])


def pace_speed(waypoints: np.ndarray, period: float) -> float:
    """A tool speed so fast that ``Teacher.path`` spaces the way points by its pause alone.

    The taught path then keeps the demonstration's pace.

    Parameters
    ----------
    waypoints : ndarray, shape (K, 4) or (K, 5)
        x, y, z (m), g[, yaw].
    period : float
        s, the pause between way points.

    Returns
    -------
    float
        m/s: twice the longest gap between way points over ``period``.
    """
    gaps = np.linalg.norm(np.diff(waypoints[:, :3], axis=0), axis=1)
    return 2.0 * max(float(gaps.max(initial=0.0)), 1e-3) / period


def teach_demonstration(bus: Bus, task: str, index: int, image: messages.CameraImage,
                        waypoints: np.ndarray, timeout_s: float, period: float = TEACH_PERIOD
                        ) -> messages.TeachReply:
    """Teach demonstration ``index`` of ``task`` in the scene of ``image`` in the robot's teach mode.

    Moves to each way point, sets the gripper where it changes, saves; then ends (the path
    ``period`` s from one way point to the next, see :func:`pace_speed`).

    Parameters
    ----------
    bus : Bus
        An open session.
    task : str
        The task taught.
    index : int
        The demonstration's number.
    image : messages.CameraImage
        The scene's image (its id and camera model go into the Demonstration).
    waypoints : ndarray, shape (K, 4) or (K, 5)
        x, y, z (m), g, and the tool's yaw (rad) if 5 columns.
    timeout_s : float
        s to wait for each reply of the robot.
    period : float
        s between way points in the taught path.

    Returns
    -------
    messages.TeachReply
        The robot's reply to "end" (the key of the Demonstration it published).

    Raises
    ------
    BusError
        With the robot's reason, after cancelling the demonstration, if a step is rejected or
        not answered.
    """
    def send(command: str, **fields) -> messages.TeachReply:
        return bus.query(bus.keys.robot_teach(), messages.TeachCommand(command=command, **fields),
                         messages.TeachReply, timeout_s=timeout_s)

    send("begin", task=task, index=index, image_id=image.image_id, camera=image.camera)
    try:
        gripper = None
        for waypoint in waypoints:
            point, g = waypoint[:3], waypoint[3]
            yaw = {"yaw": float(waypoint[4])} if len(waypoint) == 5 else {}
            send("move_to", point=point.tolist(), **yaw)
            if g != gripper:
                send("set_gripper", gripper=float(g))
                gripper = g
            send("save")
        return send("end", speed=pace_speed(waypoints, period), pause=period)
    except TplfdError:
        with contextlib.suppress(TplfdError):
            send("cancel")
        raise


def publish_image(bus: Bus, image_id: str, image: np.ndarray, camera: dict,
                  encoding: str = "image/png", keep: bool = True) -> None:
    """Publish an image on ``camera/image``, encoded as PNG or JPEG, with its CameraImage.

    Parameters
    ----------
    bus : Bus
        An open session.
    image_id : str
        The image's id (demonstrations and localise requests name it).
    image : ndarray, shape (H, W, 3), uint8
        The image.
    camera : dict
        The camera model's ``to_dict()``.
    encoding : {"image/png", "image/jpeg"}
        How it is encoded on the bus.
    keep : bool
        Vision must process it even if newer images come (False: a stream's image, latest wins).
    """
    data = encode_image(image, encoding)
    meta = messages.CameraImage(image_id=image_id, width=image.shape[1], height=image.shape[0],
                                encoding=encoding, stamp=time.time(), camera=camera, keep=keep)
    bus.publish_image(data, meta)


class ErrorWatch:
    """Prints every Error a service publishes while the demo runs, and keeps them in ``errors``.

    Parameters
    ----------
    bus : Bus
        An open session; the watch subscribes to every service's ``error`` key.
    """

    def __init__(self, bus: Bus) -> None:
        self.errors: list[messages.Error] = []
        self._subscriber = bus.subscribe(bus.keys.errors(), self._on_sample)

    def _on_sample(self, sample) -> None:
        error = messages.decode(sample.payload, messages.Error)
        self.errors.append(error)
        say(f"error from {error.service} on {error.key}: {error.reason}")


class FeatureWatch:
    """Which image ids the vision service has published features for.

    Parameters
    ----------
    bus : Bus
        An open session; the watch subscribes to ``vision/features``.
    errors : ErrorWatch
        Consulted so that a wait ends early when vision reports an error.
    """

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
        """Wait until vision has published features for every one of ``image_ids``.

        Parameters
        ----------
        image_ids : list of str
            The images waited for.
        timeout_s : float
            s.

        Raises
        ------
        BusError
            Naming the images without features, if vision reports an error or the time is up.
        """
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
    """The robot's streamed state: the last one (``last``), and the tool positions during a motion.

    Parameters
    ----------
    bus : Bus
        An open session; the watch subscribes to ``robot/state`` until :meth:`close`.
    """

    def __init__(self, bus: Bus) -> None:
        self.last: messages.RobotState | None = None
        self._trace: list[list[float]] = []
        self._states: list[str] = []
        self._changed = threading.Condition()
        self._subscriber = bus.subscribe(bus.keys.robot_state(), self._on_sample)

    def close(self) -> None:
        """Stop watching (undeclare the subscriber)."""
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
        """The last robot state, once there is one.

        Parameters
        ----------
        timeout_s : float
            s to wait for the first state.

        Returns
        -------
        messages.RobotState

        Raises
        ------
        BusError
            If no state comes in time.
        """
        with self._changed:
            if not self._changed.wait_for(lambda: self.last is not None, timeout_s):
                raise BusError(f"no robot state on robot/state within {timeout_s} s")
            return self.last

    def wait_for_motion(self, timeout_s: float) -> np.ndarray:
        """Wait until the robot has moved and is idle again.

        Parameters
        ----------
        timeout_s : float
            s the motion may take once started (it must start within 10 s).

        Returns
        -------
        ndarray, shape (N, 3)
            The tool positions (m) streamed while it moved, and where it stopped.

        Raises
        ------
        BusError
            If it does not start, or ends stopped or in fault, or not in time.
        """
        with self._changed:
            started = self._changed.wait_for(lambda: "moving" in self._states, 10.0)
            if not started:
                raise BusError("the robot did not start moving within 10 s of the plan")
            done = self._changed.wait_for(lambda: self.last.status in ("idle", "stopped", "fault"), timeout_s)
            if not done or self.last.status != "idle":
                raise BusError(f"the robot did not finish the trajectory (status {self.last.status!r})")
            return np.array(self._trace + [list(self.last.tool_position)], float).reshape(-1, 3)




def plan(bus: Bus, request: messages.PlanRequest,
         timeout_s: float) -> tuple[messages.PlanReply, messages.Trajectory]:
    """Ask the planner for a plan, and get its trajectory: the reply names it (``plan_id``), the
    trajectory itself is published once, on ``planner/trajectory``.

    Parameters
    ----------
    bus : Bus
        An open session.
    request : messages.PlanRequest
        The task and image to plan for.
    timeout_s : float
        s to wait for the reply, and then for its trajectory.

    Returns
    -------
    (messages.PlanReply, messages.Trajectory)
        The reply and the trajectory whose ``plan_id`` is the reply's.

    Raises
    ------
    BusError
        If the planner answers with an error, or nothing or no trajectory comes in time.
    """
    payloads: list[bytes] = []         # decoded here, not on Zenoh's thread (~1 MB each)
    changed = threading.Condition()

    def on_sample(sample) -> None:
        with changed:
            payloads.append(sample.payload)
            changed.notify_all()

    def mine() -> messages.Trajectory | None:
        while payloads:
            trajectory = messages.decode(payloads.pop(0), messages.Trajectory)
            if trajectory.plan_id == reply.plan_id:
                return trajectory
        return None

    # subscribed before the query: the router knows it before the planner publishes
    subscriber = bus.subscribe(bus.keys.planner_trajectory(), on_sample)
    try:
        reply = bus.query(bus.keys.plan(), request, messages.PlanReply, timeout_s=timeout_s)
        if reply.trajectory is not None:        # a planner of an earlier round: inline
            return reply, reply.trajectory
        deadline = time.monotonic() + timeout_s
        with changed:
            while (trajectory := mine()) is None:
                if not changed.wait(max(0.0, deadline - time.monotonic())):
                    raise BusError(f"plan {reply.plan_id} answered, but its trajectory did not come on "
                                   f"{bus.keys.planner_trajectory()} within {timeout_s} s")
            return reply, trajectory
    finally:
        subscriber.undeclare()
