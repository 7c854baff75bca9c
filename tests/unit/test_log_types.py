"""The log reader keeps each field in its FMI type, by the schema's `fmiType` annotation (our writer's), and infers
the type of a foreign writer's fields as before."""

from __future__ import annotations

import base64

import numpy as np

from cosim.log_reader import SeriesBuilder


def _series(messages: list[dict], field_types: dict[str, str] | None) -> tuple:
    builder = SeriesBuilder(field_types)
    for i, message in enumerate(messages):
        builder.add(0.01 * i, message)
    return builder.series(), builder.left_out


def test_typed_fields_keep_their_type_exactly():
    big = 2**64 - 1
    messages = [{"u": big - i, "i": -(2**63) + i, "s": f"é{i}", "b": base64.b64encode(bytes([i % 256, 255])).decode(),
                 "e": 1 + i % 3, "f": 0.1 * i, "m": [[i, 2], [3, 4]]} for i in range(300)]     # past FIRST_ROWS
    types = {"u": "UInt64", "i": "Int64", "s": "String", "b": "Binary", "e": "Enumeration", "f": "Float32",
             "m": "Int16"}
    series, left_out = _series(messages, types)
    assert not left_out
    assert series["u"].dtype == np.uint64 and int(series["u"][0]) == big and int(series["u"][299]) == big - 299
    assert series["i"].dtype == np.int64 and int(series["i"][1]) == -(2**63) + 1
    assert list(series["s"][:2]) == ["é0", "é1"] and series["b"][1] == b"\x01\xff"
    assert series["f"].dtype == np.float32 and series["m"].dtype == np.int16 and series["m"].shape == (300, 2, 2)


def test_a_value_its_type_cannot_hold_leaves_the_field_out_not_wrapped():
    messages = [{"x": 200, "y": "a", "z": "AAA="}, {"x": 300, "y": 3, "z": "QUJD!"}]     # QUJD is base64 of ABC
    _, left_out = _series(messages, {"x": "UInt8", "y": "String", "z": "Binary"})
    assert sorted(left_out) == ["x", "y", "z"]


def test_without_types_a_foreign_log_is_read_by_inference():
    series, left_out = _series([{"x": 2**62, "s": "text"}, {"x": 1.5, "s": "more"}], None)
    assert series["x"].dtype == np.float64 and left_out == ["s"]       # an integer field widened; text left out
