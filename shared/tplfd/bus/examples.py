"""One small, valid example of every message type: for the documentation, the tests and the
benchmark (so that none of them writes its own)."""

from __future__ import annotations

import numpy as np

from tplfd.bus import messages as m

HOME_Q = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
CAMERA = {"image_to_table": [[0.001, 0.0, 0.2], [0.0, -0.001, 0.4], [0.0, 0.0, 1.0]], "table_z": 0.0}


def path_points(n: int = 4) -> np.ndarray:
    """A straight path, shape (n, 5): columns t, x, y, z, g."""
    s = np.linspace(0.0, 1.0, n)
    return np.column_stack([2.0 * s, 0.3 + 0.1 * s, 0.1 * s, 0.2 - 0.1 * s, (s > 0.5).astype(float)])


def trajectory(n: int = 4) -> m.Trajectory:
    s = np.linspace(0.0, 1.0, n)
    q = np.asarray(HOME_Q) + 0.1 * s[:, None]
    return m.Trajectory(t=2.0 * s, q=q, qd=np.full((n, 6), 0.05), g=(s > 0.5).astype(float),
                        duration=2.0, limits={"max_velocity": [3.14] * 6}, plan_id="3f2a9c")


def robot_state(t: float = 0.0) -> m.RobotState:
    return m.RobotState(t=t, q=HOME_Q, qd=[0.0] * 6, tool_position=[0.4, 0.1, 0.3],
                        tool_quaternion=[1.0, 0.0, 0.0, 0.0], gripper=0.0, status="idle")


def example_messages() -> list[m.Message]:
    """One instance of every type of :data:`tplfd.bus.messages.MESSAGE_TYPES`, in that order."""
    rng = np.random.default_rng(0)
    n = 3
    frame = m.FramePose(frame=0, position=[0.35, 0.05], angle=0.3, confidence=0.9, oriented=True)
    path = m.Path(task="pick_place", points=path_points())
    return [
        m.CameraImage(image_id="img-0001", width=640, height=480, encoding="image/png", stamp=1.5,
                      camera=CAMERA, keep=True, reason="demonstration 0 of pick_place"),
        m.Demonstration(task="pick_place", index=0, image_id="img-0001", path=path_points(),
                        camera=CAMERA),
        m.ImageFeatures(image_id="img-0001", detector="sift",
                        uv=m.NDArray.from_numpy(rng.uniform(0, 480, (n, 2))),
                        angle=m.NDArray.from_numpy(rng.uniform(-np.pi, np.pi, n)),
                        response=m.NDArray.from_numpy(rng.uniform(0, 1, n)),
                        size=m.NDArray.from_numpy(rng.uniform(2, 9, n)),
                        descriptors=m.NDArray.from_numpy(rng.random((n, 128), dtype=np.float32))),
        frame,
        m.TrainRequest(task="pick_place", indices=[0, 1, 2], config={"max_lead": 25}),
        m.TrainReply(task="pick_place", model_key="tplfd/cell1/learner/model/pick_place",
                     n_demonstrations=3, summary={"relevant_frames": [0, 2]}),
        m.Model(task="pick_place", model={"frames": [0, 2], "gmm": {"K": 5}}, stamp=2.0),
        m.Progress(service="learner", task="pick_place", stage="relevance", step=3, total=40),
        m.LocaliseRequest(image_id="img-0002", model_digest=m.model_digest({"0": {"descriptor": [0.1, 0.2]}})),
        m.LocaliseReply(image_id="img-0002", frames=[frame]),
        path,
        trajectory(),
        m.PlanRequest(task="pick_place", image_id="img-0002", start=[0.4, 0.1, 0.3]),
        m.PlanReply(task="pick_place", image_id="img-0002", path=path, plan_id="3f2a9c", duration=2.0,
                    frames=[frame], executed=True),
        robot_state(),
        m.RobotCommand(command="execute", trajectory=trajectory()),
        m.TeachCommand(command="begin", task="pick_place", index=0, image_id="img-0001", camera=CAMERA),
        m.TeachReply(command="save", task="pick_place", index=0, waypoints=3,
                     tool_position=[0.4, 0.1, 0.3], gripper=1.0),
        m.CaptureRequest(reason="demonstration 0 of pick_place", image_id="img-0001",
                         device={"scene": "demo", "index": 0, "n_demos": 5, "task": "pick_place", "seed": 0}),
        m.Error(service="planner", key="tplfd/cell1/planner/plan", reason="unknown task 'x'",
                input_summary='{"schema":"tplfd.PlanRequest/1","task":"x",...}', stamp=3.0),
        m.RecorderStatus(recording=True, file="recordings/cell1_2.mcap", messages=120345,
                         not_recorded=0, gaps=1, stamp=4.0),
    ]
