"""Damaged MCAP files: every changed byte is detected, a damaged chunk is skipped and the rest read,
a cut-off end is reported, and nothing is ever reported that was not written (cosim/mcap_scan.py).

The files are written here by mcap's Writer with the settings of our logs (small chunks, chunk and
data-section CRCs); tests/fmu/test_log_damage.py does the same on a real run's log."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.records import Message
from mcap.writer import CompressionType, Writer

from components.errors import LogError
from cosim.mcap_scan import MAGIC, McapScan

MESSAGES = 120


def write_log(path: Path, compression: CompressionType = CompressionType.LZ4, data_crcs: bool = True) -> Path:
    """A log of MESSAGES messages {"i": i} in chunks of about 10 messages, with metadata and an attachment."""
    with path.open("wb") as file:
        writer = Writer(file, chunk_size=256, compression=compression, enable_data_crcs=data_crcs)
        writer.start()
        writer.add_metadata("scenario", {"name": "damage", "text": "x = 1"})
        writer.add_attachment(0, 0, "robot.urdf", "text/xml", b"<robot/>" * 20)
        channel = writer.register_channel("/robot/base", "json",
                                          writer.register_schema("hexapod.base", "jsonschema", b"{}"))
        for i in range(MESSAGES):
            writer.add_message(channel, i * 10**7, json.dumps({"i": i}).encode(), i * 10**7, i)
        writer.finish()
    return path


def scan(data: bytes, tmp_path: Path) -> tuple[McapScan, list[tuple[int, int]]]:
    """(the scan, the (log_time, i) of every message it yielded) of `data` written to a file."""
    path = tmp_path / "damaged.mcap"
    path.write_bytes(data)
    result = McapScan(path)
    found = [(r.log_time, json.loads(r.data)["i"]) for r in result.records() if isinstance(r, Message)]
    return result, found


WRITTEN = {(i * 10**7, i) for i in range(MESSAGES)}


@pytest.fixture(scope="module")
def sound(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    return write_log(tmp_path_factory.mktemp("logs") / "sound.mcap").read_bytes()


def test_a_sound_log_reads_whole_and_complete(sound, tmp_path):
    result, found = scan(sound, tmp_path)
    assert result.complete and not result.damage and result.cut_off_at is None
    assert sorted(found) == sorted(WRITTEN)


def without_summary(data: bytes) -> bytearray:
    """`data` with one byte of its summary changed: its CRC fails, so the scan frames the records from the start
    (as for a file that was cut off) instead of reading them by the summary's indexes."""
    footer = len(data) - len(MAGIC) - 29
    damaged = bytearray(data)
    damaged[struct.unpack_from("<Q", data, footer + 9)[0] + 12] ^= 0x01
    return damaged


def _chunk_offsets(data: bytes) -> list[int]:
    """Byte offsets of the chunk records (opcode 0x06) by framing the file."""
    offsets, position = [], len(MAGIC)
    while position + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, position)
        if opcode == 0x06:
            offsets.append(position)
        if opcode == 0x02:
            break
        position += 9 + length
    return offsets


@pytest.mark.parametrize("compression", [CompressionType.LZ4, CompressionType.NONE])
def test_a_changed_byte_in_a_chunk_skips_that_chunk_only(tmp_path, compression):
    data = bytearray(write_log(tmp_path / "log.mcap", compression).read_bytes())
    chunks = _chunk_offsets(bytes(data))
    assert len(chunks) >= 5
    data[chunks[2] + 80] ^= 0x04                # inside the third chunk's records
    result, found = scan(bytes(data), tmp_path)
    assert len(result.damage) == 1 and str(result.damage[0]).startswith(f"bytes {chunks[2]}-")   # a sentence
    assert "a chunk fails its CRC" in str(result.damage[0]) and "Damage(" not in str(result.damage[0])
    assert result.damage[0].start == chunks[2] and result.damage[0].end < chunks[3]    # its message indexes follow
    lost = WRITTEN - set(found)
    assert set(found) < WRITTEN and 0 < len(lost) <= 15      # one chunk's messages, no more
    assert max(i for _, i in found) == MESSAGES - 1          # the chunks after it are read
    assert result.complete                                   # the end is sound: not "truncated"


def test_a_damaged_record_length_costs_nothing_with_a_sound_summary(tmp_path, sound):
    """The summary's indexes give every record's offset and length: a chunk's damaged length is not used."""
    data = bytearray(sound)
    data[_chunk_offsets(sound)[1] + 8] = 0x7F          # the top byte of the second chunk's record length
    result, found = scan(bytes(data), tmp_path)
    assert sorted(found) == sorted(WRITTEN) and result.complete
    assert [d.what.split(" (")[0] for d in result.damage] == ["the records up to the summary do not frame to its "
                                                              "start"]


def test_without_a_summary_a_damaged_record_length_resumes_at_the_next_sound_chunk(tmp_path, sound):
    data = without_summary(sound)
    chunks = _chunk_offsets(sound)
    data[chunks[1] + 8] = 0x7F
    result, found = scan(bytes(data), tmp_path)
    assert result.damage and "runs past the end" in str(result.damage[0])
    assert result.damage[0].start == chunks[1] and result.damage[0].end == chunks[2]
    assert set(found) < WRITTEN and max(i for _, i in found) == MESSAGES - 1
    assert not result.complete                                        # its summary fails its CRC


def test_a_header_length_that_lands_inside_the_file_loses_nothing(tmp_path, sound):
    """Review: with framing alone, the header's length 25 -> 8217 skipped every chunk, reported as 366 bytes."""
    data = bytearray(sound)
    struct.pack_into("<Q", data, len(MAGIC) + 1, 8217)
    result, found = scan(bytes(data), tmp_path)
    assert sorted(found) == sorted(WRITTEN) and result.damage


def test_damage_outside_the_chunks_is_reported(tmp_path, sound):
    at = sound.index(b"x = 1")                  # the metadata record: only the data section's CRC covers it
    damaged = sound[:at] + b"x = 9" + sound[at + 5:]
    result, found = scan(damaged, tmp_path)
    assert sorted(found) == sorted(WRITTEN)
    assert [d.what for d in result.damage] == [
        "the data section fails its CRC (every chunk is sound: the damage is outside the chunks, in metadata, "
        "attachments, the header or indexes)"]


def test_without_data_crcs_damage_outside_the_chunks_goes_unseen(tmp_path):
    """The branch the check above relies on: with no data-section CRC stored there is nothing to compare."""
    sound = write_log(tmp_path / "nocrc.mcap", data_crcs=False).read_bytes()
    at = sound.index(b"x = 1")
    result, _ = scan(sound[:at] + b"x = 9" + sound[at + 5:], tmp_path)
    assert not result.damage and result.complete


def test_a_log_missing_its_last_byte_is_not_complete(tmp_path, sound):
    result, found = scan(sound[:-1], tmp_path)
    assert not result.complete and sorted(found) == sorted(WRITTEN)


def test_a_damaged_summary_makes_the_log_incomplete(tmp_path, sound):
    footer = len(sound) - len(MAGIC) - 29
    summary_start = struct.unpack_from("<Q", sound, footer + 9)[0]
    data = bytearray(sound)
    data[summary_start + 12] ^= 0x01
    result, found = scan(bytes(data), tmp_path)
    assert not result.complete and "summary section fails its CRC" in str(result.damage[-1])
    assert sorted(found) == sorted(WRITTEN)


def test_a_file_cut_inside_a_chunk_keeps_the_chunks_before(tmp_path, sound):
    chunks = _chunk_offsets(sound)
    result, found = scan(sound[:chunks[4] + 30], tmp_path)
    assert not result.complete and result.cut_off_at == chunks[4] and not result.damage
    assert sorted(found) == sorted(i for i in WRITTEN if i[1] <= max(i for _, i in found))
    assert 20 <= len(found) < MESSAGES


@pytest.mark.parametrize("data, message", [(b"", "an empty file"), (b"PK\x03\x04 zip", "not an MCAP file")])
def test_not_an_mcap_file_is_a_log_error(tmp_path, data, message):
    with pytest.raises(LogError, match=message):
        scan(data, tmp_path)


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position=st.floats(0.0, 1.0, exclude_max=True), mask=st.integers(1, 255),
       cut=st.one_of(st.none(), st.floats(0.0, 1.0)))
def test_any_changed_byte_or_cut_is_detected_and_nothing_is_invented(sound, tmp_path, position, mask, cut):
    """Whatever byte changes (or wherever the file ends): a LogError, or a subset of what was written
    together with a report (damage or an incomplete end), and a lost message always inside the time span of a
    chunk reported as skipped. (An exhaustive sweep of all 8637 bytes x 3 masks: no exception.)"""
    data = bytearray(sound)
    data[int(position * len(data))] ^= mask
    if cut is not None:
        data = data[:int(cut * len(data))]
    try:
        result, found = scan(bytes(data), tmp_path)
    except LogError:
        return
    assert set(found) <= WRITTEN and len(found) == len(set(found))
    assert result.damage or not result.complete
    if cut is None:                  # every message lost is in the time span of a chunk reported as skipped
        spans = [(d.first_ns, d.last_ns) for d in result.damage if d.first_ns is not None]
        assert all(any(a <= t <= b for a, b in spans) for t, _ in WRITTEN - set(found))


def test_a_foreign_logs_odd_messages_and_metadata_are_left_out_and_named(tmp_path):
    """Issue 19 row 8: non-JSON metadata, messages that are strings, lists or broken JSON, and fields of mixed
    shapes or types were internal errors in analyze."""
    from cosim.log_reader import read_log

    path = tmp_path / "foreign.mcap"
    messages = [b'"hello"', b"[1, 2]", b"{", b'{"x": 1.5, "flag": true, "name": "a", "p": [1, 2]}',
                b'{"x": NaN, "flag": false, "name": "b", "p": [1, 2, 3]}']
    with path.open("wb") as file:
        writer = Writer(file)
        writer.start()
        writer.add_metadata("components", {"robot": "not json", "cpg": "[1, 2]"})
        channel = writer.register_channel("/robot/base", "json",
                                          writer.register_schema("hexapod.base", "jsonschema", b"{}"))
        for i, data in enumerate(messages):
            writer.add_message(channel, i, data, i, i)
        writer.finish()
    log = read_log(path)
    assert log.instances() == {"robot": None, "cpg": None} and log.signals("robot").groups.keys() == {"base"}
    series = log.series["/robot/base"]
    assert list(series.fields) == ["x", "flag"] and series.fields["flag"].dtype == bool
    assert series.fields["x"][0] == 1.5 and np.isnan(series.fields["x"][1])
    assert log.damage == ["3 message(s) on /robot/base are not JSON objects; skipped",
                          "/robot/base: field(s) name, p are not numbers of one shape in every message; left out"]


# ---------------------------------------------------------------- branches of the scanner (each killed a mutant)

def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, length) of the records up to the footer, by framing the file."""
    out, position = [], len(MAGIC)
    while position + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, position)
        out.append((opcode, position, length))
        position += 9 + length
        if opcode == 0x02:
            break
    return out


@pytest.mark.parametrize("summary", [True, False])
def test_a_footer_without_a_data_end_before_it_is_damage(tmp_path, sound, summary):
    data = bytearray(sound) if summary else without_summary(sound)
    data[next(p for op, p, _ in _records(sound) if op == 0x0F)] = 0x80       # DataEnd -> a private record
    result, found = scan(bytes(data), tmp_path)
    said = "do not frame to its start" if summary else "no DataEnd record before the footer"
    assert any(said in d.what for d in result.damage) and sorted(found) == sorted(WRITTEN)


def test_a_changed_message_outside_chunks_is_not_reported_as_data(tmp_path):
    """Unchunked logs (a foreign writer's): only the data section's CRC covers their messages."""
    path = tmp_path / "unchunked.mcap"
    with path.open("wb") as file:
        writer = Writer(file, use_chunking=False, enable_data_crcs=True)
        writer.start()
        channel = writer.register_channel("/robot/base", "json",
                                          writer.register_schema("hexapod.base", "jsonschema", b"{}"))
        for i in range(10):
            writer.add_message(channel, i * 10**7, json.dumps({"i": i}).encode(), i * 10**7, i)
        writer.finish()
    sound_result, sound_found = scan(path.read_bytes(), tmp_path)
    assert len(sound_found) == 10 and not sound_result.damage
    result, found = scan(path.read_bytes().replace(b'{"i": 5}', b'{"i": 9}', 1), tmp_path)
    assert set(found) <= WRITTEN and result.damage


@pytest.mark.parametrize("extra", [0, 4])
def test_a_cut_at_or_just_after_a_record_boundary_is_cut_off_there(tmp_path, sound, extra):
    chunk = _chunk_offsets(sound)[4]
    result, _ = scan(sound[:chunk + extra], tmp_path)
    assert result.cut_off_at == chunk and not result.complete


def test_framing_lost_before_a_footer_is_damage_not_a_cut(tmp_path, sound):
    data = without_summary(sound)
    data[next(p for op, p, _ in _records(sound) if op == 0x0F) + 8] = 0x7F    # DataEnd's length runs past the end
    result, found = scan(bytes(data), tmp_path)
    assert result.cut_off_at is None and sorted(found) == sorted(WRITTEN)
    assert any("up to the footer" in d.what for d in result.damage)
    assert "the summary section fails its CRC" in result.damage[-1].what and not result.complete


def test_a_chunk_claiming_a_huge_unpacked_size_is_skipped_unread(tmp_path, sound):
    data = bytearray(sound)
    struct.pack_into("<Q", data, _chunk_offsets(sound)[2] + 9 + 16, 2**40)      # its uncompressed_size
    result, found = scan(bytes(data), tmp_path)
    assert any("bytes unpacked" in d.what for d in result.damage) and set(found) < WRITTEN


def test_framing_resumes_only_at_a_chunk_with_a_matching_crc(tmp_path, sound):
    """A chunk without a CRC is no place to resume (it could be a false start): the scan goes on to the next."""
    data = without_summary(sound)
    chunks = _chunk_offsets(sound)
    struct.pack_into("<I", data, chunks[2] + 9 + 24, 0)      # the third chunk's uncompressed_crc: "not stored"
    data[chunks[1] + 8] = 0x7F                              # the second chunk's length runs past the end
    result, _ = scan(bytes(data), tmp_path)
    assert result.damage[0].start == chunks[1] and result.damage[0].end == chunks[3]


# ---------------------------------------------------------------- SeriesBuilder's columns

def test_columns_keep_their_type_and_widen_integers_to_floats():
    from cosim.log_reader import series_from_messages

    assert series_from_messages([(0, {"x": True}), (1, {"x": 2})])[1] == ["x"]
    assert series_from_messages([(0, {"x": 2}), (1, {"x": True})])[1] == ["x"]
    assert series_from_messages([(0, {"x": 1.0}), (1, {"x": "a"})])[1] == ["x"]
    widened, left_out = series_from_messages([(0, {"x": 1}), (1, {"x": 1.5})])
    assert not left_out and widened.fields["x"].dtype == np.float64 and list(widened.fields["x"]) == [1.0, 1.5]
    exact, _ = series_from_messages([(0, {"n": 2**53 + 1})])
    assert exact.fields["n"].dtype == np.int64 and int(exact.fields["n"][0]) == 2**53 + 1


def test_columns_grow_and_drop_a_row_missing_a_field():
    from cosim.log_reader import FIRST_ROWS, series_from_messages

    rows = 3 * FIRST_ROWS + 5                        # past two doublings
    grown, _ = series_from_messages([(t, {"x": t, "v": [t, -t]}) for t in range(rows)])
    assert list(grown.fields["x"]) == list(range(rows)) and grown.fields["v"].shape == (rows, 2)
    assert list(grown.times_s) == list(range(rows))
    short, _ = series_from_messages([(0, {"x": 1, "y": 2}), (1, {"x": 3}), (2, {"x": 4, "y": 5})])
    assert list(short.times_s) == [0, 2] and list(short.fields["x"]) == [1, 4] and len(short.fields["y"]) == 2


def test_a_foreign_logs_ragged_fields_and_odd_component_records_are_tolerated(tmp_path):
    """Review: a ragged list field, a component's kind that is a list and start values that are not a table were
    internal errors in analyze."""
    from cosim.log_reader import read_log

    path = tmp_path / "foreign.mcap"
    with path.open("wb") as file:
        writer = Writer(file)
        writer.start()
        writer.add_metadata("components", {"robot": json.dumps({"kind": [1], "start_values": [2]})})
        channel = writer.register_channel("/robot/base", "json",
                                          writer.register_schema("hexapod.base", "jsonschema", b"{}"))
        for i, data in enumerate([b'{"p": [[1, 2], [3]], "x": 1}', b'{"p": [[1], [2, 3]], "x": 2}']):
            writer.add_message(channel, i, data, i, i)
        writer.finish()
    log = read_log(path)
    assert log.instances() == {"robot": None} and log.signals("robot").start_values == {}
    assert list(log.series["/robot/base"].fields) == ["x"] and "field(s) p are not numbers" in log.damage[-1]


def test_training_records_without_their_required_fields_are_skipped(tmp_path, monkeypatch):
    from learning import training_log

    monkeypatch.setattr(training_log, "git_revision", lambda: "test")
    path = tmp_path / "training.mcap"
    with training_log.TrainingLog(path, {"scenario_path": "x"}) as log:
        log.episode(1.0, {"episode": 1})                       # no "return": the learning curve needs it
    data = training_log.read_training_log(path)
    assert data.episodes == [] and "required fields; skipped" in data.warnings[-1]


def test_a_message_nested_past_the_decoder_is_no_object():
    """Hostile test: a message of 10^5 nested lists was a RecursionError in analyze (and in the training log)."""
    from cosim.log_reader import json_object_message

    assert json_object_message(b"[" * 100_000 + b"]" * 100_000) is None
    assert json_object_message(b'{"x": NaN}')["x"] != 0.0 and json_object_message(b"[1]") is None
