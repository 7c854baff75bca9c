"""The training log survives a killed training (issue 19 row 4): small chunks written through to the file,
read back without a footer; a log cut by one byte is still recognised as a training log."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from learning import training_log
from learning.training_log import TrainingLog, is_training_log, read_training_log


@pytest.fixture(autouse=True)
def _no_git(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(training_log, "git_revision", lambda: "test")     # git is a process: not in this tier


def _episode(number: int) -> dict:
    """An episode record of the size the trainer writes (learning/train.py)."""
    return {"episode": number, "worker": 0, "global_step": 25 * number, "return": -12.345678 * number, "steps": 25,
            "termination": "", "forward_velocity_cm_per_s": 3.14159, "lateral_drift_cm": -0.271828,
            "heading_change_deg": -3.21, "abs_work_j": 12.5,
            "reward_terms": {"progress": 1.7, "energy": -0.9, "joint_speed": -0.012, "torque": -0.34,
                             "orientation": -0.056, "height": -0.0012, "terminal": 0.0},
            "mean_action": {"mu": 1.234567, "phi_hk": 0.987654},
            "action_spread": {"mu": {"sd": 0.123, "step_change": 0.0456}, "phi_hk": {"sd": 0.2, "step_change": 0.1}},
            "wall_s": 1.5 * number}


def test_a_killed_training_keeps_all_but_its_last_few_episodes(tmp_path: Path):
    path = tmp_path / "training.mcap"
    log = TrainingLog(path, {"scenario_path": "learn.toml", "workers": "1"})
    for number in range(1, 41):
        log.episode(float(number), _episode(number))
    # the file as SIGKILL would leave it now: the writer is neither finished nor closed
    killed = tmp_path / "killed.mcap"
    shutil.copyfile(path, killed)
    log.close()
    data = read_training_log(killed)
    episodes = [e["episode"] for e in data.episodes]
    assert episodes == list(range(1, len(episodes) + 1))
    assert 40 - len(episodes) <= 8, f"a kill loses {40 - len(episodes)} of 40 episodes"   # "the last few" (issue)
    assert data.warnings and "cut off" in data.warnings[0] and data.metadata["workers"] == "1"
    finished = read_training_log(path)
    assert [e["episode"] for e in finished.episodes] == list(range(1, 41)) and not finished.warnings


def test_a_training_log_cut_short_is_still_one(tmp_path: Path):
    path = tmp_path / "training.mcap"
    with TrainingLog(path, {"scenario_path": "learn.toml"}) as log:
        for number in range(1, 11):
            log.episode(float(number), _episode(number))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:-1])
    assert is_training_log(path) and is_training_log(cut)
    assert [e["episode"] for e in read_training_log(cut).episodes] == list(range(1, 11))


def test_a_run_log_is_not_a_training_log(tmp_path: Path):
    from mcap.writer import Writer

    path = tmp_path / "run.mcap"
    with path.open("wb") as file:
        writer = Writer(file)
        writer.start()
        writer.add_metadata("scenario", {"name": "tripod_flat"})
        writer.finish()
    assert not is_training_log(path) and not is_training_log(tmp_path / "missing.mcap")


def test_a_full_disk_is_a_log_error_and_the_episodes_before_it_stay(tmp_path: Path):
    """Issue 19 row 7: the file size limit (RLIMIT_FSIZE, as a full disk: EFBIG) stands in for ENOSPC."""
    import resource

    from components.errors import LogError

    path = tmp_path / "training.mcap"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    log = TrainingLog(path, {"scenario_path": "learn.toml"})
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, hard))
    try:
        with pytest.raises(LogError, match="the training log cannot be written .File too large"):
            for number in range(1, 10_000):
                log.episode(float(number), _episode(number))
        log.close()                                   # quiet: the error above is the one to report
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    episodes = [e["episode"] for e in read_training_log(path).episodes]
    assert episodes == list(range(1, len(episodes) + 1)) and len(episodes) > 20


def test_what_is_not_a_training_log(tmp_path: Path):
    """A zip, an MCAP without records, one whose metadata comes after a message, a FIFO (refused unread)."""
    import os

    from mcap.writer import Writer

    (tmp_path / "zip.mcap").write_bytes(b"PK\x03\x04 zip")
    bare, late = tmp_path / "bare.mcap", tmp_path / "late.mcap"
    with bare.open("wb") as file:
        writer = Writer(file)
        writer.start()
        writer.finish()
    with late.open("wb") as file:
        writer = Writer(file, use_chunking=False)
        writer.start()
        channel = writer.register_channel("/robot/base", "json",
                                          writer.register_schema("hexapod.base", "jsonschema", b"{}"))
        writer.add_message(channel, 0, b"{}", 0, 0)
        writer.add_metadata("training", {})
        writer.finish()
    os.mkfifo(tmp_path / "fifo.mcap")
    assert not any(is_training_log(tmp_path / name) for name in ("zip.mcap", "bare.mcap", "late.mcap", "fifo.mcap"))


def test_the_training_log_carries_a_data_section_crc(tmp_path: Path):
    """Its metadata (the scenario, the settings) sits outside the chunks: only the data section's CRC covers it."""
    path = tmp_path / "training.mcap"
    with TrainingLog(path, {"scenario_path": "learn.toml"}) as log:
        log.episode(1.0, _episode(1))
    data = path.read_bytes()
    at = data.index(b"scenario_path")
    path.write_bytes(data[:at] + b"scenario_patX" + data[at + 13:])
    assert any("data section fails its CRC" in warning for warning in read_training_log(path).warnings)
