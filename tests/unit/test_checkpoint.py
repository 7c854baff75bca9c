"""The checkpoint format (learning/checkpoint.py): a round trip, and every file that is not one of ours refused
with a CheckpointError naming the file and what is wrong."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from components.errors import CheckpointError
from cosim.scenario import load_scenario
from learning.checkpoint import CHECKPOINT_VERSION, Checkpoint, training_meta
from learning.config import parse_learning
from tests.helpers import LEARN_FLAT


def _checkpoint() -> Checkpoint:
    scenario = load_scenario(LEARN_FLAT)
    return Checkpoint({"actor": {"net.0.weight": torch.zeros(4, 51)}}, 12, [{"episode": 1, "return": -1.5}],
                      np.ones((2, 51)), np.zeros(2), [{"step_index": 3}, {"step_index": 4}],
                      training_meta(scenario, parse_learning(scenario), 2), 1.25)


def test_a_checkpoint_round_trips(tmp_path):
    saved = _checkpoint().save(tmp_path / "c.pt")
    loaded = Checkpoint.load(saved)
    assert loaded.global_step == 12 and loaded.workers == 2 and loaded.n_observations == 51
    assert loaded.scenario().text == load_scenario(LEARN_FLAT).text and not (tmp_path / "c.pt.partial").exists()
    np.testing.assert_array_equal(loaded.obs, np.ones((2, 51)))


@pytest.mark.parametrize("content, message", [
    (None, "no such checkpoint"),
    (b"not a torch file", "not a readable checkpoint"),
    ({"version": CHECKPOINT_VERSION + 1}, "not a hexapod training checkpoint"),
    ({"version": CHECKPOINT_VERSION, "learner": {}}, "a checkpoint without global_step"),
    ("no meta text", "a checkpoint without meta.scenario_text"),
    ("meta not a table", "a checkpoint without meta$"),
])
def test_what_is_not_a_checkpoint_is_named(tmp_path, content, message):
    path = tmp_path / "bad.pt"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content == "no meta text":
        checkpoint = _checkpoint()
        del checkpoint.meta["scenario_text"]
        checkpoint.save(path)
    elif content == "meta not a table":
        checkpoint = _checkpoint()
        checkpoint.meta = "x"
        checkpoint.save(path)
    elif content is not None:
        torch.save(content, path)
    with pytest.raises(CheckpointError, match=message) as error:
        Checkpoint.load(path)
    assert str(error.value).startswith(f"{path}: ")
