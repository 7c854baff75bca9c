"""A sweep or a training refuses a folder another one is writing into, before it writes anything there."""

from __future__ import annotations

import pytest

from components.errors import HexapodError
from cosim.scenario import load_scenario
from cosim.system import load_system
from learning.output_dir import OutputInUseError, exclusive
from learning.sweep import grid_axes, sweep
from learning.train import train
from tests.helpers import LEARN_FLAT, short_learning


def test_a_sweep_into_a_held_folder_is_refused_and_writes_nothing(tmp_path, cpg_fmu_path, robot_fmu_path):
    store = tmp_path / "sweep" / "points.jsonl"
    axes = grid_axes(load_system(LEARN_FLAT), "1:2:2", "0:90:2")
    with exclusive(store.parent, "sweep"), pytest.raises(OutputInUseError):
        sweep(load_scenario(LEARN_FLAT), axes, 0.5, workers=1, store=store)
    assert not store.exists()


def test_a_training_into_a_held_or_used_folder_is_refused(tmp_path, cpg_fmu_path, robot_fmu_path):
    out = tmp_path / "train"
    with exclusive(out, "training"), pytest.raises(OutputInUseError):
        train(short_learning(), episodes=1, workers=1, out_dir=out)
    (out / "training.mcap").write_bytes(b"someone else's")
    with pytest.raises(HexapodError, match="not empty"):
        train(short_learning(), episodes=1, workers=1, out_dir=out)
    assert (out / "training.mcap").read_bytes() == b"someone else's"
