"""End to end over a real Zenoh router, every service its own process (``taught_session``):
demonstrations in, a trajectory executed by the simulated UR5 out, and the recorder's MCAP file,
read back with the mcap package's reader, holding every key and every sample the bus carried."""

import collections
import json

import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from mcap.reader import make_reader

from tplfd.bus import messages as m
from tplfd.motion.links import link_names
from tplfd.record.writer import ATTACHMENT_SUFFIX

from service_cells import CELL, N_DEMOS, TASK, fingerprint

KEY = f"tplfd/{CELL}"


def segment_distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each of ``points`` (N, 3) to the polyline (T, 3): (N,)."""
    a, b = polyline[:-1], polyline[1:]                              # (T-1, 3)
    ab = b - a
    s = np.einsum("nti,ti->nt", points[:, None] - a, ab) / np.maximum(np.einsum("ti,ti->t", ab, ab), 1e-18)
    closest = a + np.clip(s, 0.0, 1.0)[..., None] * ab             # (N, T-1, 3)
    return np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)


def read_with_mcap(path):
    """(summary, [(channel, message)]) of a log, with the mcap package's own reader."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        return reader.get_summary(), [(channel, message) for _, channel, message in reader.iter_messages()]


def test_demonstrations_in_a_trajectory_executed_by_the_simulated_robot_out(taught_session):
    result = taught_session.result
    assert result.rejected == []                              # no service refused anything
    assert result.train_summary["n_components"] == 12         # the fixed K of the test config
    assert len(result.train_summary["relevant"]) == 2         # nbRelev of Algorithm 2
    assert result.errors["parts"] < 0.02                      # loose: K fixed small (see conftest)
    path = result.path[:, 1:4]
    # the robot ran the trajectory to its end and ended on the path's end point
    assert result.end_error < 1e-3
    assert np.linalg.norm(result.executed[-1] - path[-1]) < 1e-3
    # it moved along the planned path, not just to its end
    assert np.linalg.norm(np.diff(result.executed, axis=0), axis=1).sum() > 0.5 * np.linalg.norm(
        np.diff(path, axis=0), axis=1).sum()
    assert segment_distances(result.executed, path).max() < 0.005


def test_the_demo_prints_the_heights_the_learner_inferred_for_the_parts(taught_session, capsys):
    from tplfd.commands.demo import print_result

    heights = taught_session.result.train_summary["heights"]       # the learner's reply, over the bus
    inferred = {name: h["height"] for name, h in heights.items() if h["reason"] == "rigid with the tool"}
    assert inferred and all(0.02 < h < 0.1 for h in inferred.values()), heights   # box 80 mm, cube 45 mm
    print_result(taught_session.result)
    [line] = [line for line in capsys.readouterr().out.splitlines() if line.startswith("heights")]
    assert all(f"{name} {h * 1e3:.1f} (rigid with the tool, spread" in line for name, h in inferred.items()), line


def test_the_path_cuts_in_from_the_robots_tool_point_and_the_robot_ran_what_was_planned(taught_session):
    seen = taught_session.seen
    command_index = next(i for i, s in enumerate(seen) if s.key == f"{KEY}/robot/command")
    before = [m.decode(s.payload, m.RobotState) for s in seen[:command_index] if s.key == f"{KEY}/robot/state"]
    path = m.decode(next(s.payload for s in seen if s.key == f"{KEY}/planner/path"), m.Path)
    # section 3.8: the reproduced path starts at the tool point of the robot, at rest before the plan
    assert before[-1].status == "idle"
    np.testing.assert_allclose(path.points[0][1:4], before[-1].tool_position, atol=1e-3)
    trajectory = m.decode(next(s.payload for s in seen if s.key == f"{KEY}/planner/trajectory"), m.Trajectory)
    command = m.decode(seen[command_index].payload, m.RobotCommand)
    assert command.command == "execute" and command.trajectory == trajectory
    # the reply names the trajectory, published once on planner/trajectory, and does not hold it
    reply = m.decode(next(s.payload for s in seen if s.key == f"{KEY}/planner/plan/reply"), m.PlanReply)
    assert reply.trajectory is None and reply.plan_id == trajectory.plan_id != "" and reply.duration == trajectory.duration
    assert sum(s.key == f"{KEY}/planner/trajectory" for s in seen) == 1
    np.testing.assert_allclose(trajectory.q[0], before[-1].q, atol=1e-6)   # planned from the robot's joints


def as_bus_samples(records):
    """(key, publish time, bytes) of every recorded sample: an image is stored once, as the
    Foxglove CompressedImage whose channel metadata names its key (decoded here with protobuf)."""
    for channel, message in records:
        if "zenoh_key" in channel.metadata:
            yield channel.metadata["zenoh_key"], message.publish_time, CompressedImage.FromString(message.data).data
        elif not channel.topic.startswith("/"):
            yield channel.topic, message.publish_time, message.data


def test_the_recording_holds_every_key_and_every_sample_the_bus_carried(taught_session):
    summary, records = read_with_mcap(taught_session.recording)
    assert summary is not None and summary.statistics.message_count == len(records)  # a complete file
    in_file = collections.Counter(fingerprint(*sample) for sample in as_bus_samples(records))
    status = f"{KEY}/recorder/status"                          # the recorder does not record its own status
    seen = [s for s in taught_session.seen if s.key != status]
    carried = collections.Counter(fingerprint(s.key, s.publish_time_ns, s.payload) for s in seen)
    carried.update(fingerprint(s.key + ATTACHMENT_SUFFIX, s.publish_time_ns, s.attachment)
                   for s in seen if s.attachment is not None)
    assert carried - in_file == collections.Counter()         # nothing the bus carried is missing

    bus_topics = collections.Counter(key for key, _, _ in as_bus_samples(records)
                                     if not key.endswith(ATTACHMENT_SUFFIX))
    seen_keys = collections.Counter(s.key for s in seen)
    assert set(bus_topics) == set(seen_keys)                  # every key that was published
    state = f"{KEY}/robot/state"
    assert bus_topics[state] >= seen_keys[state]              # the robot streamed before the test listened
    assert {k: n for k, n in bus_topics.items() if k != state} == {k: n for k, n in seen_keys.items() if k != state}

    flow = {f"{KEY}/demo/{TASK}/{n}" for n in range(N_DEMOS)} | {
        f"{KEY}/{suffix}" for suffix in (
            "camera/image", "vision/features", "learner/train/request", "learner/train/reply",
            "learner/progress", f"learner/model/{TASK}", "planner/plan/request", "vision/localise/request",
            "vision/localise/reply", "planner/path", "planner/trajectory", "robot/command",
            "planner/plan/reply", "robot/state")}
    assert flow <= set(bus_topics)
    assert bus_topics[f"{KEY}/camera/image"] == N_DEMOS + 1 == bus_topics[f"{KEY}/vision/features"]
    topics = {c.topic for c, _ in records}
    assert f"/foxglove/{KEY}/camera/image" in topics and f"{KEY}/camera/image" not in topics   # stored once
    image_bytes = sum(len(msg.data) for c, msg in records if c.topic.endswith("camera/image"))
    assert image_bytes < 1.01 * sum(len(s.payload) for s in seen if s.key == f"{KEY}/camera/image")


def test_every_json_sample_in_the_recording_decodes_from_its_embedded_schema(taught_session):
    with open(taught_session.recording, "rb") as stream:
        reader = make_reader(stream)
        decoded = collections.Counter()
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "json" or not channel.topic.startswith(f"{KEY}/"):
                continue        # Foxglove's own channels (/robot_description, ...) are not tplfd messages
            assert schema.encoding == "jsonschema"
            decoded[type(m.decode(message.data)).schema_name() == schema.name] += 1
    assert decoded[False] == 0 and decoded[True] > 100


def test_the_cell_s_recording_holds_the_ur5_and_every_link_s_transforms(taught_session):
    """The log of the whole cell replays in Foxglove as a moving arm (issue 14): the URDF, and per
    recorded robot state a FrameTransforms of every UR5 link."""
    _, records = read_with_mcap(taught_session.recording)
    descriptions = [json.loads(msg.data)["data"] for c, msg in records if c.topic == "/robot_description"]
    links = [FrameTransforms.FromString(msg.data) for c, msg in records
             if c.topic == f"/foxglove/{KEY}/robot/state/links"]
    assert len(descriptions) >= 1 and all("<robot" in urdf for urdf in descriptions)
    assert len(links) > 100
    assert all(sorted(t.child_frame_id for t in f.transforms) == sorted(link_names()) for f in links)


def test_the_model_in_the_recording_is_the_one_the_learner_saved(taught_session):
    _, records = read_with_mcap(taught_session.recording)
    published = [m.decode(msg.data, m.Model) for c, msg in records if c.topic == f"{KEY}/learner/model/{TASK}"]
    saved = json.loads((taught_session.models / f"{TASK}.model.json").read_text())
    assert len(published) == 1 and published[0].model == saved
