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


@pytest.mark.parametrize("address", ["127.0.0.1", "host:port", "host:70000", ":10001", "127.0.0.1:0"])
def test_a_malformed_address_is_named(address):
    with pytest.raises(HexapodError, match="expected HOST:PORT"):
        check_reachable(address)


def test_auto_and_local_are_left_to_ray():
    check_reachable("auto")
    check_reachable("local")


def test_the_probe_connects_to_the_address_with_its_timeout(monkeypatch: pytest.MonkeyPatch):
    from contextlib import nullcontext

    from learning.ray_backend import CONNECT_TIMEOUT_S

    calls: list[tuple] = []
    monkeypatch.setattr(socket, "create_connection",
                        lambda address, timeout=None: calls.append((address, timeout)) or nullcontext())
    check_reachable("[::1]:65535")
    check_reachable("ray://[::1]:10001")
    assert calls == [(("::1", 65535), CONNECT_TIMEOUT_S), (("::1", 10001), CONNECT_TIMEOUT_S)]


def test_an_unknown_host_is_named(monkeypatch: pytest.MonkeyPatch):
    def unknown(*args: object, **kwargs: object) -> None:
        raise socket.gaierror(-2, "Name or service not known")

    monkeypatch.setattr(socket, "create_connection", unknown)
    with pytest.raises(HexapodError, match="no Ray cluster answers there .Name or service not known"):
        check_reachable("nohost.invalid:10001")


def test_require_ray_probes_before_it_connects(monkeypatch: pytest.MonkeyPatch):
    """A stand-in `ray` module whose init must not be reached (the real one cannot start in this tier)."""
    import sys
    import types

    from learning.ray_backend import require_ray

    fake = types.SimpleNamespace(is_initialized=lambda: False, init=lambda **kwargs: pytest.fail("ray.init reached"))
    monkeypatch.setitem(sys.modules, "ray", fake)
    with pytest.raises(HexapodError, match="no Ray cluster answers"):
        require_ray(f"127.0.0.1:{_closed_port()}")
