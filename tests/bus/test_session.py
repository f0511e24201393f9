"""Sessions over a real router on loopback: typed publish/subscribe, queries, liveliness."""

import threading

import pytest

from tplfd.bus import messages as m
from tplfd.bus.examples import robot_state
from tplfd.bus.session import Bus, BusConfig, RawSample, image_sample, router_answers
from tplfd.errors import BusError, InputError


def test_no_router_is_a_clear_bus_error(loopback_endpoint):
    with pytest.raises(BusError, match=f"no Zenoh router answers on {loopback_endpoint}.*tplfd router"):
        Bus(BusConfig(endpoint=loopback_endpoint, connect_timeout_s=0.2))
    assert not router_answers(loopback_endpoint, timeout_s=0.2)


def test_second_router_on_the_same_endpoint_is_refused(bus_config):
    with pytest.raises(BusError, match="cannot start a Zenoh router"):
        Bus(BusConfig(endpoint=bus_config.endpoint, mode="router"))


def test_bad_config_values_are_named():
    with pytest.raises(InputError, match="mode 'server'"):
        BusConfig(mode="server")
    with pytest.raises(InputError, match="endpoint '7447'"):
        BusConfig(endpoint="7447")


def test_message_published_by_one_client_reaches_another_with_schema_and_timestamp(bus_config):
    got: list[RawSample] = []
    arrived = threading.Event()
    with Bus(bus_config) as sender, Bus(bus_config) as receiver:
        key = receiver.keys.robot_state()
        receiver.subscribe(key, lambda s: (got.append(s), arrived.set()))
        state = robot_state(t=1.25)
        sender.wait_for_subscribers(key)
        sender.publish(key, state)
        assert arrived.wait(5)
    assert got[0].key == key
    assert got[0].encoding == "application/json;tplfd.RobotState/1"
    assert m.decode(got[0].payload, m.RobotState) == state
    assert got[0].publish_time_ns is not None and got[0].publish_time_ns > 1.6e18


def test_image_bytes_travel_with_their_encoding_and_metadata(bus_config):
    got: list[RawSample] = []
    arrived = threading.Event()
    meta = m.CameraImage(image_id="i7", width=2, height=1, encoding="image/png", stamp=0.5)
    with Bus(bus_config) as sender, Bus(bus_config) as receiver:
        receiver.subscribe(receiver.keys.camera_image(), lambda s: (got.append(s), arrived.set()))
        sender.wait_for_subscribers(sender.keys.camera_image())
        sender.publish_image(b"\x89PNG fake bytes", meta)
        assert arrived.wait(5)
    assert image_sample(got[0]) == (meta, b"\x89PNG fake bytes")
    wrong = RawSample(got[0].key, got[0].payload, "image/jpeg", got[0].attachment, None)
    with pytest.raises(InputError, match="encoding 'image/jpeg' but its metadata says 'image/png'"):
        image_sample(wrong)


def test_query_without_queryable_is_a_bus_error(bus_config):
    with Bus(bus_config) as bus:
        with pytest.raises(BusError, match="no answer on .*planner/plan"):
            bus.query(bus.keys.plan(), m.PlanRequest(task="t", image_id="i"), m.PlanReply, timeout_s=0.3)


def test_waiting_for_subscribers_that_never_come_is_a_bus_error(bus_config):
    with Bus(bus_config) as bus:
        with pytest.raises(BusError, match="nothing subscribes to .*robot/state"):
            bus.wait_for_subscribers(bus.keys.robot_state(), timeout_s=0.05)


def test_a_service_started_with_a_zenoh_config_file_says_it_is_on_the_files_endpoint(bus_config, tmp_path, caplog):
    import logging
    import threading

    from tplfd.bus.service import Service

    file = tmp_path / "service.json5"
    file.write_text('{ mode: "client", connect: { endpoints: ["%s"] } }' % bus_config.endpoint)
    config = BusConfig(zenoh_config=str(file), cell="test")      # endpoint left at the default 7447
    assert config.endpoint != bus_config.endpoint
    stop = threading.Event()
    stop.set()
    with caplog.at_level(logging.INFO, logger="tplfd.bus.service"):
        Service("vision", config).run_forever(stop)
    said = [r.getMessage() for r in caplog.records if "service up" in r.getMessage()]
    assert said == [f"vision service up: client connecting to {bus_config.endpoint} ({file})"]
    assert BusConfig(endpoint=bus_config.endpoint).where() == f"client connecting to {bus_config.endpoint}"
