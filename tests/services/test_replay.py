"""Replay of a recorded teach session (``taught_session``'s log): it republishes every recorded
message, and replayed into a fresh cell (new vision and learner processes on another router) the
demonstrations train the same model. Also: the committed sample log is a complete teach session."""

import collections
import hashlib
import json

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from tplfd.bus import messages as m
from tplfd.bus.session import Bus, BusConfig, open_session
from tplfd.record.reader import read_samples
from tplfd.record.replay import ReplayConfig, replay
from tplfd.tools.sample_recording import SAMPLE

from service_cells import CELL, N_DEMOS, TASK, BusTap, free_endpoint, launched_cell

KEY = f"tplfd/{CELL}"


def digest(data: bytes | None) -> str | None:
    return None if data is None else hashlib.sha1(data).hexdigest()


def contents(samples) -> collections.Counter:
    """Key, encoding, payload and attachment of each sample (RawSample or RecordedSample)."""
    return collections.Counter((s.key, s.encoding, digest(s.payload), digest(s.attachment)) for s in samples)


def recorded(path, key: str, message_type):
    """The messages of type ``message_type`` recorded on ``key``."""
    return [m.decode(s.payload, message_type) for s in read_samples(path, key)]


def test_replay_republishes_every_recorded_message(taught_session):
    recording = contents(read_samples(taught_session.recording))
    config = BusConfig(endpoint=free_endpoint(), cell=CELL)
    with open_session(BusConfig(endpoint=config.endpoint, mode="router")), \
            Bus(config) as listener, Bus(config) as player:
        tap = BusTap(listener, config.keys.everything())
        player.wait_for_subscribers(config.keys.robot_state())
        published = replay(player, taught_session.recording, ReplayConfig(rate=None))
        arrived = tap.wait_for(lambda samples: len(samples) >= published)
        tap.close()
    assert published == sum(recording.values()) > N_DEMOS
    assert arrived and contents(tap.samples) == recording


@pytest.fixture(scope="module")
def fresh_cell(tmp_path_factory):
    """Recorder, vision and learner, new processes on a new router, never taught anything."""
    with launched_cell(tmp_path_factory.mktemp("fresh"), services=("recorder", "vision", "learner")) as cell:
        yield cell


def test_replayed_demonstrations_train_the_same_model_in_a_fresh_cell(taught_session, fresh_cell):
    source = taught_session.recording
    with Bus(fresh_cell.bus_config) as bus:
        tap = BusTap(bus, fresh_cell.bus_config.keys.everything())
        bus.wait_for_subscribers(bus.keys.camera_image())
        # the teach session's inputs only: vision computes the features anew, the learner collects
        images = replay(bus, source, ReplayConfig(rate=None, keys=f"{KEY}/camera/image"))
        demos = replay(bus, source, ReplayConfig(rate=None, keys=f"{KEY}/demo/**"))
        assert (images, demos) == (N_DEMOS + 1, N_DEMOS)
        assert tap.wait_for(lambda _: len(tap.on(f"{KEY}/vision/features")) == images)
        request, = recorded(source, f"{KEY}/learner/train/request", m.TrainRequest)
        reply = bus.query(bus.keys.train(), request, m.TrainReply, timeout_s=120.0)
        assert tap.wait_for(lambda _: len(tap.on(f"{KEY}/learner/model/{TASK}")) == 1)
        errors = tap.on(f"{KEY}/learner/error") + tap.on(f"{KEY}/vision/error")
        tap.close()
    assert errors == []
    # the fresh vision saw in each replayed image what the first one saw
    before = {f.image_id: f for f in recorded(source, f"{KEY}/vision/features", m.ImageFeatures)}
    for sample in tap.on(f"{KEY}/vision/features"):
        features = m.decode(sample.payload, m.ImageFeatures)
        np.testing.assert_array_equal(features.uv.to_numpy(), before[features.image_id].uv.to_numpy())

    first_reply, = recorded(source, f"{KEY}/learner/train/reply", m.TrainReply)
    assert reply.n_demonstrations == N_DEMOS
    assert reply.summary["relevant"] == first_reply.summary["relevant"]
    first, = recorded(source, f"{KEY}/learner/model/{TASK}", m.Model)
    again = m.decode(tap.on(f"{KEY}/learner/model/{TASK}")[0].payload, m.Model)
    assert [f["name"] for f in again.model["frames"]] == [f["name"] for f in first.model["frames"]]
    tpgmm, tpgmm_before = again.model["tpgmm"], first.model["tpgmm"]
    assert tpgmm["oriented"] == tpgmm_before["oriented"]
    np.testing.assert_allclose(tpgmm["priors"], tpgmm_before["priors"], rtol=1e-7, atol=1e-12)
    for name in ("mu", "sigma"):        # per block (oriented frames, ring frames): (P_b, K, d), (P_b, K, d, d)
        assert len(tpgmm[name]) == len(tpgmm_before[name]) == 2
        for block, block_before in zip(tpgmm[name], tpgmm_before[name]):
            np.testing.assert_allclose(block, block_before, rtol=1e-7, atol=1e-12)
    saved = json.loads((fresh_cell.models / f"{TASK}.model.json").read_text())
    assert saved == again.model


def test_the_committed_sample_log_is_a_complete_teach_session():
    with open(SAMPLE, "rb") as stream:
        reader = make_reader(stream)
        # an image is stored once, as the Foxglove view whose channel metadata names its key
        counts = collections.Counter(channel.metadata.get("zenoh_key", channel.topic)
                                     for _, channel, _ in reader.iter_messages())
    key = "tplfd/cell1"
    assert SAMPLE.stat().st_size < 5e6
    assert {counts[f"{key}/demo/pick_place/{n}"] for n in range(5)} == {1}
    assert counts[f"{key}/camera/image"] == counts[f"{key}/vision/features"] == 5
    for suffix in ("learner/train/request", "learner/train/reply", "learner/model/pick_place"):
        assert counts[f"{key}/{suffix}"] == 1, suffix
    assert counts[f"{key}/learner/error"] == counts[f"{key}/vision/error"] == 0
    for sample in read_samples(SAMPLE, f"{key}/camera/image"):
        meta = m.decode(sample.attachment, m.CameraImage)
        image = cv2.imdecode(np.frombuffer(sample.payload, np.uint8), cv2.IMREAD_COLOR)
        assert meta.encoding == sample.encoding == "image/jpeg" and image.shape == (meta.height, meta.width, 3)
    model, = recorded(SAMPLE, f"{key}/learner/model/pick_place", m.Model)
    reply, = recorded(SAMPLE, f"{key}/learner/train/reply", m.TrainReply)
    assert len(model.model["frames"]) == len(reply.summary["relevant"]) == 2
