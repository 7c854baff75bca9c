"""`hexapod run` and `hexapod analyze` as a user types them; logs that end well, on Ctrl-C and cut off."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.log_reader import read_log
from cosim.scenario import load_scenario, scenario_variant
from tests.helpers import ROOT, hexapod, interruptible

SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


@pytest.fixture(scope="module")
def tripod_log(tmp_path_factory, cpg_fmu_path, robot_fmu_path) -> Path:
    out = tmp_path_factory.mktemp("logs") / "tripod.mcap"
    result = hexapod("run", "scenarios/tripod_flat.toml", "--stop-time", "3", "--out", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    return out


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_runs_for_one_second(scenario, tmp_path, cpg_fmu_path, robot_fmu_path):
    summary = tmp_path / "summary.json"
    result = hexapod("run", str(scenario.relative_to(ROOT)), "--stop-time", "1", "--no-log", "--json", str(summary))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "mean forward velocity" in result.stdout
    data = json.loads(summary.read_text())
    assert data["simulated_s"] == pytest.approx(1.0) and data["log"] is None
    assert not data["metrics"]["fell"]


def test_the_log_holds_every_channel_and_the_metadata(tripod_log):
    log = read_log(tripod_log)
    assert not log.truncated
    assert {"/cpg/cpg", "/robot/joints", "/robot/base", "/robot/contacts", "/robot/energy",
            "/robot/joint_references"} <= set(log.series)
    assert log.metadata["scenario"]["name"] == "tripod_flat" and "[experiment]" in log.metadata["scenario"]["text"]
    assert log.metadata["run"]["git_revision"] and log.metadata["run"]["version_pin"]
    assert "hexapod.urdf" in log.attachments
    base = log.series["/robot/base"]
    np.testing.assert_allclose(np.diff(base.times_s), 0.02, atol=1e-9)      # log_time = simulation time, 50 Hz
    assert base["position"][-1, 0] > 0.1                                     # it walked forward


def test_frame_transforms_cover_every_link(tripod_log):
    from mcap.reader import make_reader

    with tripod_log.open("rb") as stream:
        reader = make_reader(stream)
        schema, channel, message = next(reader.iter_messages(topics=["/tf"]))
    assert schema.name == "foxglove.FrameTransforms" and channel.message_encoding == "json"
    transforms = json.loads(message.data)["transforms"]
    children = {t["child_frame_id"] for t in transforms}
    assert {"body", "leg1_coxa", "leg6_foot", "body_corner_fr"} <= children
    assert next(t for t in transforms if t["child_frame_id"] == "body")["parent_frame_id"] == "world"


def test_two_runs_log_identical_data(tripod_log, tmp_path):
    again = tmp_path / "again.mcap"
    assert hexapod("run", "scenarios/tripod_flat.toml", "--stop-time", "3", "--out", str(again)).returncode == 0
    first, second = read_log(tripod_log), read_log(again)
    for topic, series in first.series.items():
        for name, values in series.fields.items():
            assert np.array_equal(values, second.series[topic][name]), (topic, name)


def test_analyze_prints_metrics_and_writes_plots(tripod_log, tmp_path):
    result = hexapod("analyze", str(tripod_log), "--out", str(tmp_path / "plots"))
    assert result.returncode == 0, result.stderr
    assert "mean forward velocity" in result.stdout
    for name in ("cpg", "body_position", "joints", "torque_power", "footfalls", "contact_forces"):
        assert (tmp_path / "plots" / f"{name}.png").stat().st_size > 10_000


def test_user_text_prints_as_typed_and_an_out_that_is_a_file_is_named(tripod_log, tmp_path):
    """Issue 19 rows 8-9 (review): a path with [/x] was a MarkupError after the plots were written; --out naming a
    file was a FileExistsError."""
    out = tmp_path / "[/x] :smile:"
    result = hexapod("analyze", str(tripod_log), "--out", str(out))
    assert result.returncode == 0 and f"in {out}" in result.stdout, result.stderr
    afile = tmp_path / "afile"
    afile.write_text("kept")
    refused = hexapod("analyze", str(tripod_log), "--out", str(afile))
    assert refused.returncode == 1 and "is an existing file" in refused.stderr and afile.read_text() == "kept"


def test_analyze_compares_logs_as_json(tripod_log, tmp_path):
    result = hexapod("analyze", str(tripod_log), str(tripod_log), "--json", "--out", str(tmp_path))
    report = json.loads(result.stdout)
    assert len(report["logs"]) == 2 and set(report["logs"][0]["components"]) == {"robot"}
    assert report["logs"][0]["metrics"]["forward_velocity_cm_per_s"] > 1.0


def test_analyze_reads_a_cut_off_log_up_to_its_last_chunk(tripod_log, tmp_path):
    cut = tmp_path / "cut.mcap"
    data = tripod_log.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    log = read_log(cut)
    assert log.truncated and 0.5 < log.series["/robot/base"].times_s[-1] < 3.0
    result = hexapod("analyze", str(cut), "--out", str(tmp_path / "plots"))
    assert result.returncode == 0, result.stderr
    assert "is cut off" in result.stderr


def test_analyze_skips_a_damaged_chunk_reads_the_rest_and_says_so(tripod_log, tmp_path):
    """Issue 19 row 3: one changed byte in a chunk (before: analysed as if sound). The chunk is skipped, the rest
    read (the channels come from the summary even when the damaged chunk is the one that declared them), and the
    warning says which time span was lost and how many messages."""
    import struct

    from cosim.mcap_scan import MAGIC

    data = bytearray(tripod_log.read_bytes())
    chunks, position = [], len(MAGIC)
    while position + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, position)
        chunks += [(position, length)] if opcode == 0x06 else []
        position += 9 + length
        if opcode == 0x0F:
            break
    start, length = chunks[0]
    data[start + length // 2] ^= 0x20
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    sound, log = read_log(tripod_log), read_log(damaged)
    assert not sound.damage and not log.truncated
    times, sound_times = log.series["/robot/base"].times_s, sound.series["/robot/base"].times_s
    lost = sorted(set(sound_times) - set(times))
    assert lost and set(times) < set(sound_times) and times[-1] == sound_times[-1]
    span = next(line for line in log.damage if "messages of t = " in line).split("t = ")[1].split(" s")[0]
    first, last = (float(t) for t in span.split("-"))
    assert first <= lost[0] and lost[-1] <= last
    assert f"/robot/base: {len(lost)} of {len(sound_times)} messages lost" in log.damage
    result = hexapod("analyze", str(damaged), "--json", "--out", str(tmp_path / "plots"))
    assert result.returncode == 0, result.stderr
    assert "warning:" in result.stderr and ("fails its CRC" in result.stderr or "does not decompress" in result.stderr)
    assert "Damage(" not in result.stderr and f": bytes {start}-" in result.stderr
    assert json.loads(result.stdout)["logs"][0]["damage"] == log.damage


@pytest.mark.parametrize("stop_signal, code, said", [(signal.SIGINT, 130, "Ctrl-C"), (signal.SIGTERM, 143, "SIGTERM")])
def test_ctrl_c_and_sigterm_leave_a_finished_log_and_no_temp_folders(tmp_path, cpg_fmu_path, robot_fmu_path,
                                                                    stop_signal, code, said):
    out = tmp_path / "interrupted.mcap"
    temp = tmp_path / "tmp"                        # the run's own temp directory: its unpacked FMUs go there
    temp.mkdir()
    # 600 s of walking: long enough that it is still running when the signal comes, however busy the machine
    process = subprocess.Popen([sys.executable, "-m", "hexapod_cli", "run", "scenarios/tripod_flat.toml",
                                "--stop-time", "600", "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, preexec_fn=interruptible,
                               env={**os.environ, "TMPDIR": str(temp)})
    deadline = time.time() + 60
    while not (out.exists() and out.stat().st_size > 0) and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)                 # well into the run (600 s take about 10 s of wall time on an idle machine)
    assert process.poll() is None, "the run ended before the signal"
    assert list(temp.iterdir()), "the run unpacks its FMUs into TMPDIR"
    os.kill(process.pid, stop_signal)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    assert "interrupted at t =" in stderr and "log closed" in stderr and "Traceback" not in stderr
    log = read_log(out)
    assert not log.truncated
    assert (log.events[-1]["kind"], log.events[-1]["detail"]) == ("interrupted", said)
    assert not list(temp.iterdir()), "unpacked FMU folders left behind"


@pytest.mark.parametrize("args, message", [
    (("run", "scenarios/nowhere.toml"), "no such file"),
    (("run", "scenarios/tripod_flat.toml", "--stop-time", "-1"), "after the scenario's start time"),
    (("analyze", "logs/nowhere.mcap"), "no such log file"),
])
def test_mistakes_are_messages_not_tracebacks(args, message):
    result = hexapod(*args)
    assert result.returncode == 1
    assert message in result.stderr and "Traceback" not in result.stderr


def test_a_bad_scenario_names_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "scenarios" / "tripod_flat.toml").read_text().replace("stop = 20.0", "stop = -5.0"))
    # (a file as a user mistypes it; the builder itself refuses a bad value before it reaches a file)
    result = hexapod("run", str(bad))
    assert result.returncode == 1
    assert f"{bad}: experiment.stop: must be after start" in result.stderr.replace("\n", "")


def test_a_failing_run_names_the_cause_and_closes_its_log(tmp_path, cpg_fmu_path, robot_fmu_path):
    scenario = tmp_path / "deep.toml"
    scenario.write_text(scenario_variant(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"),
                                         {"components.robot.parameters.max_penetration": 0.00001,
                                          "experiment.max_step_halvings": 1}).text)
    out = tmp_path / "deep.mcap"
    result = hexapod("run", str(scenario), "--out", str(out))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "penetrates the ground" in result.stderr and "log closed" in result.stderr
    log = read_log(out)
    assert not log.truncated and log.events[-1]["kind"] == "error"


def test_analyze_a_cpg_only_log(tmp_path, cpg_fmu_path):
    scenario = tmp_path / "cpg.toml"
    scenario.write_text('[experiment]\nstop = 3.0\n[components.cpg]\nfmu = "cpg"\n')
    out = tmp_path / "cpg.mcap"
    assert hexapod("run", str(scenario), "--out", str(out)).returncode == 0
    result = hexapod("analyze", str(out), "--out", str(tmp_path / "plots"))
    assert result.returncode == 0, result.stderr
    assert "mean forward velocity" not in result.stdout        # the CPG has no locomotion metrics
    assert (tmp_path / "plots" / "cpg.png").exists() and not (tmp_path / "plots" / "footfalls.png").exists()
