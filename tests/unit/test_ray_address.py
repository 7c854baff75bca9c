"""--address is checked before Ray is asked (issue 19 row 10: an unreachable one hung for over 90 s)."""

from __future__ import annotations

import socket

import pytest

from components.errors import HexapodError
from learning.ray_backend import check_reachable


def _closed_port() -> int:
    with socket.socket() as probe:                 # bound then closed: nothing listens there now
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_address_where_nothing_listens_is_named():
    port = _closed_port()
    with pytest.raises(HexapodError, match=f"--address 127.0.0.1:{port}: no Ray cluster answers there"):
        check_reachable(f"127.0.0.1:{port}")


def test_a_listening_address_passes():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        check_reachable(f"127.0.0.1:{server.getsockname()[1]}")
        check_reachable(f"ray://127.0.0.1:{server.getsockname()[1]}")


@pytest.mark.parametrize("address", ["127.0.0.1", "host:port", "host:70000", ":10001"])
def test_a_malformed_address_is_named(address):
    with pytest.raises(HexapodError, match="expected HOST:PORT"):
        check_reachable(address)
