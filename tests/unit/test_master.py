"""The master algorithm: orderings, rollback on Discard, determinism, reset and system state."""

from __future__ import annotations

from cosim.master import step_order
from cosim.scenario import Connection, Endpoint


def test_gauss_seidel_order_follows_the_connections():
    c = Connection(Endpoint("a", "y"), Endpoint("b", "u"))
    assert step_order(["b", "a"], (c,)) == ["a", "b"]
    loop = (c, Connection(Endpoint("b", "y"), Endpoint("a", "u")))
    assert step_order(["b", "a"], loop) == ["b", "a"]      # a cycle is cut at the first declared
