"""Every Zenoh key expression of tplfd, built in one place (docs/architecture.md, "The key space").

    >>> keys = Keys("cell1")
    >>> keys.demo("pick_place", 3)
    'tplfd/cell1/demo/pick_place/3'
    >>> keys.error("planner")
    'tplfd/cell1/planner/error'

No service builds a key string by hand: publishers, subscribers and queryables take their keys
from a :class:`Keys`. Name segments (cell, task, service) are validated so that a name can never
turn a key into a wildcard (``*``), a verbatim chunk (``$``) or an extra level (``/``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from tplfd.errors import InputError

ROOT = "tplfd"
DEFAULT_CELL = "cell1"

_SEGMENT = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def check_segment(value: object, what: str) -> str:
    """Return ``value`` if it is a valid single key segment, else raise InputError naming ``what``.

    A segment is letters, digits, ``_``, ``-`` and ``.`` (not first); never ``/``, ``*``, ``$``,
    ``?``, ``#``, whitespace or empty.
    """
    if not isinstance(value, str) or not _SEGMENT.fullmatch(value):
        raise InputError(
            f"{what} {value!r} is not a valid key segment: use letters, digits, '_', '-' or '.' "
            "(no '/', '*', '$', '?', '#', spaces, not empty)")
    return value


@dataclass(frozen=True)
class Keys:
    """The key space of one work cell: ``tplfd/<cell>/...``."""

    cell: str = DEFAULT_CELL

    def __post_init__(self) -> None:
        check_segment(self.cell, "cell")

    def _key(self, *segments: str) -> str:
        return "/".join((ROOT, self.cell) + segments)

    # -- everything -----------------------------------------------------------------------------
    def everything(self) -> str:
        """``tplfd/<cell>/**``: every key of this cell (what the recorder subscribes to)."""
        return self._key("**")

    # -- publications ---------------------------------------------------------------------------
    def camera_image(self) -> str:
        """Image bytes (PNG/JPEG) with a :class:`~tplfd.bus.messages.CameraImage` attachment."""
        return self._key("camera", "image")

    def demo(self, task: str, index: int) -> str:
        """One demonstration ``index`` (>= 0) of ``task``."""
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise InputError(f"demonstration index {index!r} must be an integer >= 0")
        return self._key("demo", check_segment(task, "task"), str(index))

    def demos(self, task: str | None = None) -> str:
        """Pattern of the demonstrations of ``task`` (all tasks if None)."""
        return self._key("demo", "*" if task is None else check_segment(task, "task"), "*")

    def vision_features(self) -> str:
        """ImageFeatures of every image vision processed (vision -> learner)."""
        return self._key("vision", "features")

    def learner_model(self, task: str) -> str:
        """The Model of ``task`` (learner -> planner)."""
        return self._key("learner", "model", check_segment(task, "task"))

    def learner_models(self) -> str:
        """Pattern of every task's model."""
        return self._key("learner", "model", "*")

    def progress(self, service: str) -> str:
        """Progress of a long job of ``service``, e.g. ``tplfd/cell1/learner/progress``."""
        return self._key(check_segment(service, "service"), "progress")

    def planner_path(self) -> str:
        """The planned Path (planner -> recorder, view)."""
        return self._key("planner", "path")

    def planner_trajectory(self) -> str:
        """The planned Trajectory (planner -> recorder, view)."""
        return self._key("planner", "trajectory")

    def robot_state(self) -> str:
        """The robot's RobotState, streamed (robot -> planner, view, recorder)."""
        return self._key("robot", "state")

    def robot_command(self) -> str:
        """RobotCommands to the robot (planner -> robot)."""
        return self._key("robot", "command")

    def robot_stop(self) -> str:
        """A RobotCommand "stop" and nothing else: the stop an operator may send (the access
        control of deploy/router-network.json5 lets the operator and the planner put here)."""
        return self._key("robot", "stop")

    def error(self, service: str) -> str:
        """Rejected inputs of ``service``, each with a reason a person can read."""
        return self._key(check_segment(service, "service"), "error")

    def status(self, service: str) -> str:
        """Periodic status of ``service``, e.g. ``tplfd/cell1/recorder/status``."""
        return self._key(check_segment(service, "service"), "status")

    def errors(self) -> str:
        """Pattern of every service's error key."""
        return self._key("*", "error")

    # -- queryables (request / reply) -----------------------------------------------------------
    def train(self) -> str:
        """Queryable of the learner: TrainRequest -> TrainReply."""
        return self._key("learner", "train")

    def plan(self) -> str:
        """Queryable of the planner: PlanRequest -> PlanReply."""
        return self._key("planner", "plan")

    def robot_teach(self) -> str:
        """Queryable of the robot: TeachCommand -> TeachReply (teach mode)."""
        return self._key("robot", "teach")

    def camera_capture(self) -> str:
        """Queryable of the camera service: CaptureRequest -> CameraImage (also published)."""
        return self._key("camera", "capture")

    def localise(self) -> str:
        """Queryable of vision: LocaliseRequest -> LocaliseReply."""
        return self._key("vision", "localise")

    def query_log(self, query_key: str, part: str) -> str:
        """Where a service echoes the ``part`` ("request" or "reply") of each query it answered on
        ``query_key``, so that recordings hold the request/reply traffic too."""
        if part not in ("request", "reply"):
            raise InputError(f"query log part {part!r} must be 'request' or 'reply'")
        if not str(query_key).startswith(self._key("")):
            raise InputError(f"{query_key!r} is not a key of cell {self.cell!r}")
        return f"{query_key}/{part}"

    # -- liveliness -----------------------------------------------------------------------------
    def alive(self, service: str) -> str:
        """Liveliness token of a running ``service``."""
        return self._key("alive", check_segment(service, "service"))

    def alive_all(self) -> str:
        """Pattern of every liveliness token of this cell."""
        return self._key("alive", "*")

    def service_of_alive(self, key: str) -> str:
        """The service name of a liveliness key ``tplfd/<cell>/alive/<service>``."""
        prefix = self._key("alive", "")
        name = str(key)[len(prefix):] if str(key).startswith(prefix) else ""
        if not _SEGMENT.fullmatch(name):
            raise InputError(f"{key!r} is not a liveliness key of the form {prefix}<service>")
        return name
