"""Bus fixtures: a real Zenoh router on a free loopback port, multicast scouting off."""

from __future__ import annotations

import pytest

from tplfd.bus.session import BusConfig, open_session


@pytest.fixture
def bus_config(loopback_endpoint) -> BusConfig:
    """A client configuration connected to a fresh in-process router on ``loopback_endpoint``."""
    with open_session(BusConfig(endpoint=loopback_endpoint, mode="router")):
        yield BusConfig(endpoint=loopback_endpoint, cell="test")
