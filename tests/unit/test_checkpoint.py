"""The checkpoint format (learning/checkpoint.py, learning/safe_state.py): a round trip, a policy file beside
every checkpoint, nothing in a file that can run code, and every file that is not one of ours refused with a
CheckpointError naming the file and what is wrong."""

from __future__ import annotations

import json
import os
import pickle

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from components.errors import CheckpointError
from cosim.master import SystemState
from cosim.scenario import load_scenario
from learning.checkpoint import CHECKPOINT_FORMAT, CHECKPOINT_VERSION, Checkpoint, Policy, policy_path, training_meta
from learning.config import parse_learning
from learning.env import EpisodeTotals
from learning.safe_state import decode, encode
from tests.helpers import LEARN_FLAT


def _checkpoint() -> Checkpoint:
    scenario = load_scenario(LEARN_FLAT)
    config = parse_learning(scenario)
    episode = EpisodeTotals(config, 2, 0.25, [np.array([0.1, -0.2])],
                            {"progress": 0.5, "energy": -2.0, "joint_speed": 0.0, "torque": 0.0,
                             "orientation": 0.0, "height": 0.0, "terminal": 0.0})
    env_state = {"step_index": 3, "fmu_states": {"robot": b"\x00\x01raw", "cpg": b""},
                 "rng": {"bit_generator": "PCG64", "state": {"state": 2**127 + 5, "inc": 7}},
                 "last_action": np.array([0.5, 0.25]), "episode": episode, "start": None}
    learner = {"actor": {"net.0.weight": torch.arange(4 * 51, dtype=torch.float32).reshape(4, 51)},
               "actor_optimizer": {"state": {0: {"step": torch.tensor(3.0)}}, "param_groups": [
                   {"lr": 1e-4, "betas": (0.9, 0.999), "params": [0, 1]}]},
               "torch_rng": torch.get_rng_state(), "updates": 7}
    return Checkpoint(learner, 12, [{"episode": 1, "return": -1.5, "mean_action": {"cpg.mu": 1.75}}],
                      np.ones((2, 51), dtype=np.float32), np.zeros(2), [env_state, {"step_index": 4}],
                      training_meta(scenario, config, 2), 1.25)


def test_a_checkpoint_round_trips_exactly(tmp_path):
    original = _checkpoint()
    saved = original.save(tmp_path / "c.safetensors")
    loaded = Checkpoint.load(saved)
    assert loaded.global_step == 12 and loaded.workers == 2 and loaded.policy().n_observations == 51
    assert loaded.scenario().text == load_scenario(LEARN_FLAT).text and not list(tmp_path.glob("*.partial"))
    np.testing.assert_array_equal(loaded.obs, np.ones((2, 51)))
    assert loaded.obs.dtype == np.float32
    state = loaded.env_states[0]
    assert state["fmu_states"] == {"robot": b"\x00\x01raw", "cpg": b""}
    assert state["rng"]["state"]["state"] == 2**127 + 5                          # a 128-bit generator state
    episode = state["episode"]
    assert isinstance(episode, EpisodeTotals) and (episode.reward, episode.steps) == (-1.5, 2)
    np.testing.assert_array_equal(state["episode"].actions[0], [0.1, -0.2])
    assert state["episode"].config == parse_learning(load_scenario(LEARN_FLAT))
    groups = loaded.learner["actor_optimizer"]["param_groups"][0]
    assert groups["betas"] == (0.9, 0.999) and list(loaded.learner["actor_optimizer"]["state"]) == [0]
    assert torch.equal(loaded.learner["torch_rng"], original.learner["torch_rng"])
    assert torch.equal(loaded.learner["actor"]["net.0.weight"], original.learner["actor"]["net.0.weight"])


def test_a_policy_file_is_written_beside_and_holds_what_evaluate_needs(tmp_path):
    saved = _checkpoint().save(tmp_path / "final.safetensors")
    beside = policy_path(saved)
    assert beside.name == "final.policy.safetensors" and beside.stat().st_size < saved.stat().st_size
    policy = Policy.load(beside)
    assert policy.n_observations == 51 and policy.scenario().text == load_scenario(LEARN_FLAT).text
    assert Policy.load(saved).meta == policy.meta                            # a full checkpoint also gives one
    with pytest.raises(CheckpointError, match="a policy file, not a training checkpoint"):
        Checkpoint.load(beside)


def test_genuine_files_of_every_header_length_load(tmp_path):
    """safetensors' first 8 bytes are the header's length; one whose low byte is 0x80 (a pickle's first byte) is
    still ours: the layout is checked before any pickle signature."""
    checkpoint, lows = _checkpoint(), set()
    for extra in range(0, 520, 8):                 # the header grows by 8 bytes a step: every low byte comes by
        checkpoint.meta = {**checkpoint.meta, "scenario_text": load_scenario(LEARN_FLAT).text + " " * extra}
        saved = checkpoint.save(tmp_path / f"c{extra}.safetensors")
        lows.add(saved.read_bytes()[0])
        assert Policy.load(policy_path(saved)).n_observations == 51
    assert 0x80 in lows


def test_a_pickled_checkpoint_is_refused_without_running_it(tmp_path):
    """A format-1 style .pt whose unpickling would create a file: refused, and the file is never created."""
    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):  # noqa: ANN204 - the attack
            return (os.system, (f"touch {marker}",))

    for name, dump in (("zip.pt", lambda p: torch.save({"meta": Payload()}, p)),
                       ("raw.pt", lambda p: p.write_bytes(pickle.dumps(Payload())))):
        path = tmp_path / name
        dump(path)
        with pytest.raises(CheckpointError, match="pickled checkpoint"):
            Checkpoint.load(path)
        with pytest.raises(CheckpointError, match="pickled checkpoint"):
            Policy.load(path)
    assert not marker.exists()


def _crafted(path, document, tensors=None, **metadata) -> None:
    save_file(tensors or {"0": torch.zeros(1)}, str(path), metadata={
        "format": CHECKPOINT_FORMAT, "version": str(CHECKPOINT_VERSION), "state": json.dumps(document),
        **metadata})


@pytest.mark.parametrize("document, message", [
    ({"version": CHECKPOINT_VERSION, "x": {"$dataclass": "Popen", "fields": {}}}, "not one a checkpoint may hold"),
    ({"version": CHECKPOINT_VERSION, "x": {"$dataclass": "os.system", "fields": {}}}, "not one a checkpoint may"),
    ({"version": CHECKPOINT_VERSION, "x": {"$eval": "1"}}, "unknown tag"),
    ({"version": CHECKPOINT_VERSION, "x": {"$tensor": "missing"}}, "no stored tensor"),
    ({"version": CHECKPOINT_VERSION, "x": {"$dataclass": "Reading", "fields": {"time_s": 1.0}}}, "needs exactly"),
    ({"version": CHECKPOINT_VERSION, "x": {"$scalar": "V", "value": 2**31 - 1}}, "only numbers are stored"),
    ({"version": CHECKPOINT_VERSION, "x": {"$scalar": "O", "value": 1}}, "only numbers are stored"),
    ({"version": CHECKPOINT_VERSION, "x": [{"$tensor": "0"}, {"$tensor": "0"}]}, "referenced twice"),
    ({"version": CHECKPOINT_VERSION, "x": {"$bytes": "0"}}, "not 1-D uint8"),
])
def test_a_crafted_document_builds_nothing_it_should_not(tmp_path, document, message):
    path = tmp_path / "crafted.safetensors"
    _crafted(path, document)
    with pytest.raises(CheckpointError, match=message):
        Checkpoint.load(path)


@pytest.mark.parametrize("change, message", [
    (lambda c: c.meta.update(workers="abc"), "meta.workers = 'abc' is not an integer"),
    (lambda c: c.learner["actor"].update({"net.0.weight": torch.zeros(10)}), "not a 2-D float weight"),
    (lambda c: c.learner["actor"].update({"net.0.weight": torch.zeros(0, 10**6)}), "not a 2-D float weight"),
    (lambda c: setattr(c, "learner", {"critic": {}}), "holds no actor"),
])
def test_a_checkpoint_with_wrong_contents_is_named(tmp_path, change, message):
    checkpoint = _checkpoint()
    change(checkpoint)
    path = checkpoint.save(tmp_path / "c.safetensors") if "actor" in checkpoint.learner else None
    if path is None:
        from learning.checkpoint import _write

        path = tmp_path / "c.safetensors"
        _write(path, CHECKPOINT_FORMAT, {"version": CHECKPOINT_VERSION, **{k: getattr(checkpoint, k) for k in (
            "learner", "global_step", "episodes", "obs", "returns", "env_states", "meta", "wall_s")}})
    with pytest.raises(CheckpointError, match=message):
        Checkpoint.load(path)


def test_only_data_can_be_encoded():
    with pytest.raises(TypeError, match=r"state\.x: a SystemState cannot be stored"):
        encode({"x": SystemState(1, {})})
    document, tensors = encode({"a": (1, 2.5, None), 3: np.float32(1.5), "$odd": [b"\x07"], "z": np.array(2.0)})
    decoded = decode(json.loads(json.dumps(document)), tensors.__getitem__)
    assert decoded.pop("z").shape == ()                                           # a 0-d array stays 0-d
    assert decoded == {"a": (1, 2.5, None), 3: np.float32(1.5), "$odd": [b"\x07"]}


@pytest.mark.parametrize("content, message", [
    (None, "no such checkpoint"),
    (b"not a checkpoint file", "not a readable checkpoint"),
    ("other version", "not a hexapod training checkpoint or policy"),
    ("no global_step", "a checkpoint without global_step"),
    ("no meta text", "a checkpoint without meta.scenario_text"),
    ("meta not a table", "a checkpoint without meta$"),
])
def test_what_is_not_a_checkpoint_is_named(tmp_path, content, message):
    path = tmp_path / "bad.safetensors"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content == "other version":
        _crafted(path, {"version": CHECKPOINT_VERSION + 1}, version=str(CHECKPOINT_VERSION + 1))
    elif content == "no global_step":
        _crafted(path, {"version": CHECKPOINT_VERSION, "learner": {}})
    elif content == "no meta text":
        checkpoint = _checkpoint()
        del checkpoint.meta["scenario_text"]
        checkpoint.save(path)
    elif content == "meta not a table":
        from learning.checkpoint import _write

        _write(path, CHECKPOINT_FORMAT, {"version": CHECKPOINT_VERSION, "learner": {}, "global_step": 1,
                                         "episodes": [], "obs": np.zeros(1), "returns": np.zeros(1),
                                         "env_states": [], "meta": "x", "wall_s": 0.0})
    with pytest.raises(CheckpointError, match=message) as error:
        Checkpoint.load(path)
    assert str(error.value).startswith(f"{path}: ")


def test_a_version_2_checkpoint_is_refused_with_the_reason(tmp_path):
    """Version 2 trained on the reward before Table 6's costs got their own thresholds: named, not decoded."""
    path = tmp_path / "old.safetensors"
    _crafted(path, {"version": 2}, version="2")
    for load in (Checkpoint.load, Policy.load):
        with pytest.raises(CheckpointError, match="version-2 checkpoint.*train again"):
            load(path)
