"""Shared pytest fixtures."""

from __future__ import annotations

import pathlib
import socket

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PBDLIB_DATA = ROOT.parent / "shared" / "data" / "pbdlib-matlab"


@pytest.fixture
def pbdlib_data() -> pathlib.Path:
    """Calinon's TP-GMM data in ../shared (GPL, never copied here); skips where it is absent."""
    if not (PBDLIB_DATA / "Data02.mat").exists():
        pytest.skip(f"PbDlib reference data not found at {PBDLIB_DATA}")
    return PBDLIB_DATA


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture
def loopback_endpoint() -> str:
    """A fresh Zenoh endpoint on loopback, e.g. ``tcp/127.0.0.1:40123``."""
    return f"tcp/127.0.0.1:{free_tcp_port()}"
