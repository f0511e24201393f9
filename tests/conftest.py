"""Shared pytest fixtures."""

from __future__ import annotations

import os
import pathlib
import socket
import struct
import zlib

import pytest
from hypothesis import settings

# The suite's property tests draw the same examples on every run (a test run is a check, not a search);
# `HYPOTHESIS_PROFILE=explore ./deploy/test tests/test_properties.py` draws new, many more ones.
settings.register_profile("check", derandomize=True, max_examples=60)
settings.register_profile("explore", max_examples=2000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "check"))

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


@pytest.fixture
def png_claiming():
    """``png_claiming(width, height)``: the bytes of a PNG whose header claims that size (8-bit
    RGB), with a single compressed row: tiny, but a decoder would allocate the whole image."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    def png(width: int, height: int) -> bytes:
        ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
        return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
                + chunk(b"IDAT", zlib.compress(b"\x00" * (3 * width + 1))) + chunk(b"IEND", b""))
    return png
