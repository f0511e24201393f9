"""Recording and replay over a real router, read back with the mcap package's readers."""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from tplfd.bus import messages as m
from tplfd.bus.examples import example_messages, robot_state
from tplfd.bus.service import Service
from tplfd.bus.session import Bus, wait_for_services
from tplfd.errors import InputError
from tplfd.record.reader import read_samples, topic_counts
from tplfd.record.recover import recover
from tplfd.record.recorder import Recorder
from tplfd.record.replay import ReplayConfig, replay
from tplfd.record.writer import RecordConfig

IMAGE = b"\x89PNG\r\n\x1a\n not really a png"
META = m.CameraImage(image_id="img-1", width=4, height=3, encoding="image/png", stamp=1.0)


def wait_until(condition, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


def publish_session(bus: Bus) -> list[tuple[str, bytes, str, bytes | None]]:
    """Publish one of every message type on its own key, an image, and a malformed JSON sample;
    returns what went out as (key, payload, encoding, attachment)."""
    sent = []
    for message in example_messages():
        key = f"tplfd/{bus.keys.cell}/sample/{type(message).__name__}"
        bus.wait_for_subscribers(key)
        bus.publish(key, message)
        sent.append((key, m.encode(message), m.encoding_of(message), None))
    bus.wait_for_subscribers(bus.keys.camera_image())
    bus.publish_image(IMAGE, META)
    sent.append((bus.keys.camera_image(), IMAGE, "image/png", m.encode(META)))
    bus.publish_bytes(bus.keys.robot_state(), b"{not json", "application/json")
    sent.append((bus.keys.robot_state(), b"{not json", "application/json", None))
    return sent


def as_tuples(samples):
    return [(s.key, s.payload, s.encoding, s.attachment) for s in samples]


def test_recorder_holds_every_published_sample_with_schema_and_foxglove_views(bus_config, tmp_path):
    out = tmp_path / "session.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out))) as recorder, Bus(bus_config) as bus:
        sent = publish_session(bus)
        wait_until(lambda: recorder.writer.message_count == len(sent))
    assert as_tuples(read_samples(out)) == sent

    with open(out, "rb") as stream:   # the mcap package's own seeking reader and decoders
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values() if c.schema_id}
        views = {channel.topic: decoded for _, channel, _, decoded in
                 reader.iter_decoded_messages(topics=[t for t in schemas if t.startswith("/foxglove/")])}
        holding_image = [channel.topic for _, channel, msg in reader.iter_messages() if IMAGE in msg.data]
    assert holding_image == ["/foxglove/tplfd/test/camera/image"]   # the image's bytes are stored once
    assert schemas["tplfd/test/sample/RobotState"] == "tplfd.RobotState/1"
    assert schemas["tplfd/test/camera/image#attachment"] == "tplfd.CameraImage/1"
    image = views["/foxglove/tplfd/test/camera/image"]
    assert image.format == "png" and image.data == IMAGE
    path = views["/foxglove/tplfd/test/sample/Path"].entities[0].lines[0].points
    assert [(p.x, p.y, p.z) for p in path] == [tuple(row[1:4]) for row in next(x for x in example_messages() if isinstance(x, m.Path)).points]
    tool = views["/foxglove/tplfd/test/sample/RobotState"]
    assert (tool.translation.x, tool.rotation.x) == (0.4, 1.0)
    assert summary.statistics.message_count == sum(topic_counts(out).values())


def test_recorder_filters_by_key_expression(bus_config, tmp_path):
    out = tmp_path / "images.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out)), keys="tplfd/test/camera/**") as recorder, \
            Bus(bus_config) as bus:
        bus.subscribe(bus.keys.everything(), lambda sample: None)   # so every key has a subscriber
        publish_session(bus)
        wait_until(lambda: recorder.writer.message_count == 1)
    assert [s.key for s in read_samples(out)] == ["tplfd/test/camera/image"]
    with pytest.raises(InputError, match="key expression"):
        Recorder(bus_config, RecordConfig(out=str(out)), keys="tplfd//x")


def test_recording_rotates_by_size_and_keeps_every_sample(bus_config, tmp_path):
    config = RecordConfig(out=str(tmp_path / "rot.mcap"), chunk_size=256, rotate_bytes=2000, foxglove=False)
    with Recorder(bus_config, config) as recorder, Bus(bus_config) as bus:
        key = bus.keys.robot_state()
        bus.wait_for_subscribers(key)
        for i in range(60):
            bus.publish(key, robot_state(t=float(i)))
        wait_until(lambda: recorder.writer.message_count == 60)
    files = recorder.writer.files
    assert len(files) > 2 and files[0].name == "rot.mcap" and files[1].name == "rot_1.mcap"
    times = [m.decode(s.payload).t for f in files for s in read_samples(f)]
    assert times == [float(i) for i in range(60)]


def test_query_traffic_is_recorded(bus_config, tmp_path):
    out = tmp_path / "queries.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out))) as recorder, \
            Service("learner", bus_config) as learner, Bus(bus_config) as bus:
        learner.on_query(bus.keys.train(), m.TrainRequest,
                         lambda r, _: m.TrainReply(task=r.task, model_key="k", n_demonstrations=2))
        bus.query(bus.keys.train(), m.TrainRequest(task="pick"), m.TrainReply)
        wait_until(lambda: recorder.writer.message_count == 2)
    request, reply = [m.decode(s.payload) for s in read_samples(out)]
    assert request == m.TrainRequest(task="pick") and reply.n_demonstrations == 2


def test_killed_recorder_leaves_a_readable_file(bus_config, tmp_path):
    out = tmp_path / "killed.mcap"
    recorder = subprocess.Popen([sys.executable, "-m", "tplfd_services.recorder", "--out", str(out),
                                 "--endpoint", bus_config.endpoint, "--cell", bus_config.cell, "--flush-s", "0.1"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        with Bus(bus_config) as bus:
            wait_for_services(bus, ["recorder"], timeout_s=20)
            key = bus.keys.robot_state()
            bus.wait_for_subscribers(key)
            written = []
            bus.subscribe(bus.keys.status("recorder"), lambda s: written.append(m.decode(s.payload).messages))
            for i in range(200):
                bus.publish(key, robot_state(t=float(i)))
            wait_until(lambda: written and written[-1] >= 200, timeout_s=20)
            # on disk: what our reader reads of the file being written (a loaded machine may flush
            # later than the flush period: waiting a fixed 0.3 s was flaky)
            wait_until(lambda: len(list(read_samples(out))) >= 200, timeout_s=20)
            os.kill(recorder.pid, signal.SIGKILL)
            recorder.wait(10)
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == -signal.SIGKILL
    times = [m.decode(s.payload).t for s in read_samples(out)]
    assert times == [float(i) for i in range(200)]
    with open(out, "rb") as stream, pytest.raises(McapError):   # unfinished: the official reader fails
        list(make_reader(stream).iter_messages())

    recovered = subprocess.run([sys.executable, "-m", "tplfd.cli", "record", "--recover", str(out)],
                               capture_output=True, text=True, timeout=60)
    assert recovered.returncode == 0, recovered.stderr
    # each state: the sample, the tool's FrameTransform, the links' FrameTransforms; and the file's
    # start: the UR5's /robot_description and model (tplfd.record.robot_model)
    assert f"{200 * 3 + 2} messages" in recovered.stdout and "ended unfinished" in recovered.stdout
    with open(out, "rb") as stream:
        reader = make_reader(stream)
        states = [m.decode(msg.data).t for _, channel, msg in reader.iter_messages()
                  if channel.topic == "tplfd/test/robot/state"]
        assert reader.get_summary().statistics.message_count == 200 * 3 + 2   # with the Foxglove views
    assert states == [float(i) for i in range(200)]


def test_replay_republishes_every_recorded_sample(bus_config, tmp_path):
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    with Recorder(bus_config, RecordConfig(out=str(first))) as recorder, Bus(bus_config) as bus:
        sent = publish_session(bus)
        wait_until(lambda: recorder.writer.message_count == len(sent))
    with Recorder(bus_config, RecordConfig(out=str(second))) as recorder, Bus(bus_config) as bus:
        bus.wait_for_subscribers(bus.keys.robot_state())
        assert replay(bus, first, ReplayConfig(rate=20.0)) == len(sent)
        wait_until(lambda: recorder.writer.message_count == len(sent))
    replayed = as_tuples(read_samples(second))
    assert replayed == sent
    assert sum(len(p) for _, p, _, _ in replayed) == sum(len(p) for _, p, _, _ in sent)


def test_replay_filters_loops_and_stops(bus_config, tmp_path):
    log = tmp_path / "log.mcap"
    with Recorder(bus_config, RecordConfig(out=str(log))) as recorder, Bus(bus_config) as bus:
        sent = publish_session(bus)
        wait_until(lambda: recorder.writer.message_count == len(sent))
    with Bus(bus_config) as bus:
        stop = threading.Event()
        seen = []

        def count(sample):
            seen.append(sample.key)
            if len(seen) == 3:
                stop.set()
        n = replay(bus, log, ReplayConfig(rate=None, loop=True, keys="tplfd/*/camera/**"), stop, count)
    assert n == 3 and seen == ["tplfd/test/camera/image"] * 3
    with pytest.raises(InputError, match="rate must be > 0"):
        ReplayConfig(rate=0)


def test_missing_recording_is_named(tmp_path):
    with pytest.raises(InputError, match="nothing.mcap' does not exist"):
        list(read_samples(tmp_path / "nothing.mcap"))


def test_sigterm_stops_the_recorder_cleanly_with_a_complete_file(bus_config, tmp_path):
    out = tmp_path / "term.mcap"
    recorder = subprocess.Popen([sys.executable, "-m", "tplfd_services.recorder", "--out", str(out),
                                 "--endpoint", bus_config.endpoint, "--cell", bus_config.cell],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with Bus(bus_config) as bus:
            wait_for_services(bus, ["recorder"], timeout_s=20)
            bus.wait_for_subscribers(bus.keys.robot_state())
            bus.publish(bus.keys.robot_state(), robot_state())
            time.sleep(0.2)   # in flight when the recorder stops would be lost: let it arrive
            recorder.send_signal(signal.SIGTERM)
            assert recorder.wait(10) == 0
            assert bus.alive_services(timeout_s=0.3) == []
    finally:
        if recorder.poll() is None:
            recorder.kill()
    with open(out, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None   # finished: the summary section is written
    assert summary.statistics.message_count == 3 + 2   # the sample, its two Foxglove views, the UR5
    assert [s.key for s in read_samples(out)] == ["tplfd/test/robot/state"]


def test_a_recording_never_overwrites_a_file_it_goes_on_in_the_series(bus_config, tmp_path):
    out = tmp_path / "run.mcap"
    for n in (3, 5, 2):
        with Recorder(bus_config, RecordConfig(out=str(out), foxglove=False)) as recorder, Bus(bus_config) as bus:
            bus.wait_for_subscribers(bus.keys.robot_state())
            for i in range(n):
                bus.publish(bus.keys.robot_state(), robot_state(t=float(i)))
            wait_until(lambda: recorder.writer.message_count == n)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap", "run_1.mcap", "run_2.mcap"]
    assert [len(list(read_samples(tmp_path / name))) for name in ("run.mcap", "run_1.mcap", "run_2.mcap")] == [3, 5, 2]


def test_a_bad_recover_is_named(tmp_path):
    missing = subprocess.run([sys.executable, "-m", "tplfd.cli", "record", "--recover", str(tmp_path / "no.mcap")],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode != 0 and "no.mcap" in missing.stderr and "Traceback" not in missing.stderr
    other = tmp_path / "notes.mcap"
    other.write_bytes(b"not a recording")
    with pytest.raises(InputError, match="notes.mcap' is not an MCAP recording"):
        recover(other)
    assert other.read_bytes() == b"not a recording"


def test_a_file_a_live_recorder_writes_is_neither_overwritten_nor_recovered(bus_config, tmp_path):
    out = tmp_path / "live.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out))) as first:
        with pytest.raises(InputError, match="being written by a running recorder"):
            recover(out)
        with Recorder(bus_config, RecordConfig(out=str(out))) as second, Bus(bus_config) as bus:
            bus.wait_for_subscribers(bus.keys.robot_state())
            bus.publish(bus.keys.robot_state(), robot_state())
            wait_until(lambda: first.writer.message_count == second.writer.message_count == 1)
        assert second.writer.files == [tmp_path / "live_1.mcap"]
    for path in (out, tmp_path / "live_1.mcap"):   # both complete, each with the sample
        with open(path, "rb") as stream:
            assert make_reader(stream).get_summary().statistics.message_count == 3 + 2   # the state, its two views, the UR5


def test_tplfd_record_onto_an_existing_file_goes_on_in_the_next_one(bus_config, tmp_path):
    out = tmp_path / "teach.mcap"
    out.write_bytes(b"an earlier recording")
    command = [sys.executable, "-m", "tplfd.cli", "record", "--out", str(out),
               "--endpoint", bus_config.endpoint, "--cell", bus_config.cell]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first_line = process.stdout.readline()
        process.send_signal(signal.SIGINT)
        rest, errors = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, errors
    assert f"to {tmp_path / 'teach_1.mcap'}" in first_line and "teach_1.mcap" in rest
    assert out.read_bytes() == b"an earlier recording"
    with open(tmp_path / "teach_1.mcap", "rb") as stream:
        assert make_reader(stream).get_summary() is not None


def test_a_file_damaged_before_its_end_is_kept_and_recovered_beside_it(bus_config, tmp_path):
    out = tmp_path / "damaged.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out), chunk_size=256, foxglove=False)) as recorder, \
            Bus(bus_config) as bus:
        bus.wait_for_subscribers(bus.keys.robot_state())
        for i in range(100):
            bus.publish(bus.keys.robot_state(), robot_state(t=float(i)))
        wait_until(lambda: recorder.writer.message_count == 100)
    data = out.read_bytes()
    with open(out, "rb") as stream:   # the end of each record, in file order
        ends = [(type(record), stream.tell()) for record in StreamReader(stream, emit_chunks=True).records]
    cut = [end for (_, end), (following, _) in zip(ends, ends[1:]) if following is Chunk][10]
    damaged = data[:cut] + b"\x06" + (2**40).to_bytes(8, "little") + data[cut:]  # a chunk claiming 1 TB
    out.write_bytes(damaged)
    recovery = recover(out, max_cut_bytes=1000)
    assert recovery.path == tmp_path / "damaged.recovered.mcap" and out.read_bytes() == damaged
    assert 10 < recovery.messages < 100 and recovery.unread_bytes > len(data) - cut
    assert "RecordLengthLimitExceeded" in recovery.ended
    with open(recovery.path, "rb") as stream:
        assert make_reader(stream).get_summary().statistics.message_count == recovery.messages


def test_a_1khz_robot_state_is_recorded_whole_its_views_at_100hz_of_its_time(bus_config, tmp_path):
    out = tmp_path / "fast.mcap"
    with Recorder(bus_config, RecordConfig(out=str(out))) as recorder, Bus(bus_config) as bus:
        bus.wait_for_subscribers(bus.keys.robot_state())
        for i in range(100):
            bus.publish(bus.keys.robot_state(), robot_state(t=i / 1000))
        wait_until(lambda: recorder.writer.message_count == 100, timeout_s=20)
    counts = topic_counts(out)
    assert counts["tplfd/test/robot/state"] == 100
    assert counts["/foxglove/tplfd/test/robot/state"] == counts["/foxglove/tplfd/test/robot/state/links"] == 10


def test_a_flood_faster_than_the_recorder_is_bounded_and_what_it_sheds_is_a_gap(bus_config, tmp_path):
    """A real recorder with a 1 MB backlog under a flood of 64 kB samples on loopback: it keeps at
    most 1 MB waiting; every sample is in the file or in a run of shed samples, each run a
    ``tplfd.gap`` (with its count) between the recorded samples around it, said on recorder/error
    and counted in recorder/status."""
    out, size, bound = tmp_path / "flood.mcap", 64_000, 1_000_000
    recorder = subprocess.Popen([sys.executable, "-m", "tplfd_services.recorder", "--out", str(out),
                                 "--endpoint", bus_config.endpoint, "--cell", bus_config.cell, "--no-foxglove",
                                 "--keys", f"tplfd/{bus_config.cell}/flood", "--backlog-mb", str(bound / 1e6)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    statuses, errors = [], []
    try:
        with Bus(bus_config) as bus:
            wait_for_services(bus, ["recorder"], timeout_s=20)
            bus.subscribe(bus.keys.status("recorder"), lambda s: statuses.append(m.decode(s.payload, m.RecorderStatus)))
            bus.subscribe(bus.keys.error("recorder"), lambda s: errors.append(m.decode(s.payload, m.Error).reason))
            key = f"tplfd/{bus.keys.cell}/flood"
            bus.wait_for_subscribers(key)
            filler, sent = os.urandom(size), 0
            deadline = time.monotonic() + 30
            while not (statuses and statuses[-1].shed) and time.monotonic() < deadline:
                for _ in range(200):                 # a burst, as fast as the router takes it
                    bus.publish_bytes(key, sent.to_bytes(4, "big") + filler, "application/octet-stream")
                    sent += 1
            time.sleep(0.5)                          # the backlog written: the next sample ends the run
            for _ in range(3):
                bus.publish_bytes(key, sent.to_bytes(4, "big") + filler, "application/octet-stream")
                sent += 1
            wait_until(lambda: statuses and statuses[-1].messages + statuses[-1].shed >= sent, timeout_s=30)
            wait_until(lambda: any("backlog was full" in e for e in errors), timeout_s=10)
            recorder.send_signal(signal.SIGTERM)
            assert recorder.wait(30) == 0
    finally:
        if recorder.poll() is None:
            recorder.kill()
    last = statuses[-1]
    assert last.shed > 0, "the flood never filled the backlog"
    assert last.backlog_peak_bytes <= bound
    with open(out, "rb") as stream:                  # the official reader
        reader = make_reader(stream)
        times = {int.from_bytes(msg.data[:4], "big"): msg.publish_time
                 for _, channel, msg in reader.iter_messages() if channel.topic.endswith("/flood")}
        gaps = [record.metadata for record in reader.iter_metadata() if record.name == "tplfd.gap"]
    assert len(times) + last.shed == sent and max(times) == sent - 1
    missing = sorted(set(range(sent)) - set(times))
    runs = [[missing[0]]]
    for n in missing[1:]:
        runs[-1].append(n) if n == runs[-1][-1] + 1 else runs.append([n])
    backlog_gaps = sorted((g for g in gaps if "backlog was full" in g["cause"]), key=lambda g: int(g["start_ns"]))
    assert [f"{len(run)} samples" for run in runs] == [g["cause"].split(": ")[-1].split(" (")[0]
                                                       for g in backlog_gaps]
    for run, gap in zip(runs, backlog_gaps):         # between the samples recorded around it
        assert run[0] == 0 or times[run[0] - 1] < int(gap["start_ns"])
        assert int(gap["end_ns"]) < times[run[-1] + 1]
    assert last.messages == len(times)
