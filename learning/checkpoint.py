"""The training checkpoint and the policy file: saved and loaded here only (their format lives nowhere else).

A checkpoint (`DIR/checkpoint-<episode>.safetensors`, `DIR/final.safetensors`, on Ctrl-C
`DIR/interrupted.safetensors`) holds the learner (networks, optimisers, buffer, generators), every rollout
worker's co-simulation state, the trainer's counters and episode history, and `meta`: the training scenario's
path and text, its seed, the worker count and the learning configuration. The scenario travels inside, so
`train --resume` and `evaluate` need nothing but the file. Beside each one, `<name>.policy.safetensors` holds
only what `evaluate` needs: the actor's weights and `meta`.

Both are safetensors files: raw tensors plus a JSON document (`safe_state.py`), so loading one runs no code
from the file; the pickle-based `.pt` files of format 1 are refused, never unpickled.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from components.errors import CheckpointError, HexapodError

if TYPE_CHECKING:
    from cosim.scenario import Scenario
    from learning.config import DdpgConfig
    from learning.ddpg import Ddpg

#: The on-disk format's version; a file of another version is refused, not guessed at (1: pickled .pt files).
#: 3: Table 6's costs at their own thresholds and the heading in the orientation cost, episode records with the
#: reward terms (the learning-rigor issue); a version-2 file trained on another reward and is refused.
CHECKPOINT_VERSION = 3
#: The safetensors metadata's "format" of a checkpoint and of a policy file.
CHECKPOINT_FORMAT, POLICY_FORMAT = "hexapod-checkpoint", "hexapod-policy"
#: The keys of the saved payload (a dict, so the file reads without this module's classes).
PAYLOAD_KEYS = ("version", "learner", "global_step", "episodes", "obs", "returns", "env_states", "meta", "wall_s")
#: The keys of its `meta` (training_meta).
META_KEYS = ("scenario_path", "scenario_text", "seed", "workers", "learning")


@dataclass
class Checkpoint:
    """Everything to continue a training exactly, or to run its policy."""

    learner: dict[str, Any]           #: Ddpg.state_dict(): networks, optimisers, buffer, generators
    global_step: int                  #: environment steps of all workers
    episodes: list[dict]              #: every finished episode's record
    obs: np.ndarray                   #: the workers' current observations (K, n_obs)
    returns: np.ndarray               #: reward so far of each worker's episode (K,)
    env_states: list[dict]            #: each worker's HexapodEnv.get_state()
    meta: dict[str, str]              #: scenario_path, scenario_text, seed, workers, learning (see training_meta)
    wall_s: float                     #: training wall time so far

    def save(self, path: Path) -> Path:
        """Write the checkpoint and its policy file beside it (`policy_path`), each atomically (a partial file,
        then a rename), with Ctrl-C deferred until both are on disk."""
        payload = {"version": CHECKPOINT_VERSION, **{key: getattr(self, key) for key in PAYLOAD_KEYS[1:]}}
        policy = {"version": CHECKPOINT_VERSION, "actor": self.learner["actor"], "meta": self.meta}
        from cosim.interrupts import deferred_interrupts

        with deferred_interrupts():
            _write(path, CHECKPOINT_FORMAT, payload)
            _write(policy_path(path), POLICY_FORMAT, policy)
        return path

    @classmethod
    def load(cls, path: Path) -> Checkpoint:
        """Read a checkpoint written by `save`; CheckpointError for anything else (a policy file included)."""
        payload = _read(path, CHECKPOINT_FORMAT)
        missing = [key for key in PAYLOAD_KEYS if key not in payload]
        meta = payload.get("meta")
        if isinstance(meta, dict):
            missing += [f"meta.{key}" for key in META_KEYS if not isinstance(meta.get(key), str)]
        elif "meta" not in missing:
            missing.append("meta")          # there, but not a table
        if missing:
            raise CheckpointError(str(path), f"a checkpoint without {', '.join(missing)}")
        _check_meta(path, meta)
        learner = payload["learner"]
        if not isinstance(learner, dict) or not isinstance(learner.get("actor"), dict):
            raise CheckpointError(str(path), "a checkpoint whose learner holds no actor")
        _check_actor(path, learner["actor"])
        return cls(**{key: payload[key] for key in PAYLOAD_KEYS[1:]})

    def policy(self) -> Policy:
        return Policy(self.learner["actor"], self.meta)

    @property
    def workers(self) -> int:
        return int(self.meta["workers"])

    def scenario(self) -> Scenario:
        """The training scenario, parsed from the text stored inside."""
        return self.policy().scenario()


@dataclass
class Policy:
    """What acting needs: the actor's weights and the training's `meta` (its scenario inside)."""

    actor_state: dict[str, torch.Tensor]     #: the actor network's state_dict
    meta: dict[str, str]

    @classmethod
    def load(cls, path: Path) -> Policy:
        """A policy file, or the policy of a full checkpoint; CheckpointError for anything else."""
        payload, kind = _read_either(path)
        if kind == CHECKPOINT_FORMAT:
            return Checkpoint.load(path).policy()
        actor, meta = payload.get("actor"), payload.get("meta")
        if not isinstance(meta, dict) or any(not isinstance(meta.get(key), str) for key in META_KEYS):
            raise CheckpointError(str(path), f"a policy file without meta ({', '.join(META_KEYS)})")
        _check_meta(path, meta)
        _check_actor(path, actor)
        return cls(actor, meta)

    def scenario(self) -> Scenario:
        """The training scenario, parsed from the text stored inside."""
        from cosim.scenario import parse_scenario

        try:
            return parse_scenario(self.meta["scenario_text"], self.meta["scenario_path"])
        except HexapodError as error:
            raise CheckpointError(self.meta.get("scenario_path", "?"), f"its stored scenario no longer parses: "
                                                                      f"{error}") from None

    @property
    def n_observations(self) -> int:
        """The actor's input width (the observation the policy was trained on)."""
        return int(self.actor_state["net.0.weight"].shape[1])

    def actor(self, n_actions: int, config: DdpgConfig) -> Ddpg:
        """A learner holding this actor (for acting greedily; its critic and buffer are fresh)."""
        from learning.ddpg import Ddpg

        try:
            learner = Ddpg(self.n_observations, n_actions, config, 0)
            learner.actor.load_state_dict(self.actor_state)
        except (RuntimeError, ValueError, TypeError, KeyError, MemoryError) as error:
            raise CheckpointError(self.meta.get("scenario_path", "?"), f"the stored actor does not fit the "
                                                                      f"scenario's actions ({error})") from None
        return learner


#: The widest observation an actor may take (ours take 51): a larger stored weight is a crafted file.
MAX_OBSERVATIONS = 4096


def _check_meta(path: Path, meta: dict) -> None:
    for key in ("seed", "workers"):
        try:
            int(meta[key])
        except ValueError:
            raise CheckpointError(str(path), f"meta.{key} = {meta[key]!r} is not an integer") from None
    if not 1 <= int(meta["workers"]) <= 4096:
        raise CheckpointError(str(path), f"meta.workers = {meta['workers']} is not a worker count")


def _check_actor(path: Path, actor: object) -> None:
    """The actor's state_dict: tensors, a 2-D float first weight of a sane width."""
    if not isinstance(actor, dict) or not all(isinstance(v, torch.Tensor) for v in actor.values()):
        raise CheckpointError(str(path), "the actor's weights are not a table of tensors")
    weight = actor.get("net.0.weight")
    if weight is None or weight.dim() != 2 or not weight.is_floating_point() \
            or not 1 <= weight.shape[1] <= MAX_OBSERVATIONS or weight.shape[0] < 1:
        raise CheckpointError(str(path), "the actor's first layer is not a 2-D float weight of a sane size")


def policy_path(checkpoint_path: Path) -> Path:
    """The policy file written beside a checkpoint: final.safetensors -> final.policy.safetensors."""
    return checkpoint_path.with_name(checkpoint_path.name.removesuffix(SUFFIX) + ".policy" + SUFFIX)


#: The file name suffix of checkpoints and policy files.
SUFFIX = ".safetensors"


def _write(path: Path, kind: str, payload: dict) -> None:
    from safetensors.torch import save_file

    from learning.safe_state import encode

    document, tensors = encode(payload)
    partial = path.with_name(path.name + ".partial")
    try:
        save_file(tensors, str(partial), metadata={"format": kind, "version": str(CHECKPOINT_VERSION),
                                                   "state": json.dumps(document)})
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)


def _read_either(path: Path) -> tuple[dict, str]:
    """The payload of a checkpoint or policy file, and which it is; CheckpointError for anything else."""
    from safetensors import safe_open

    from learning.safe_state import decode

    if not path.is_file():
        raise CheckpointError(str(path), "not a file" if path.exists() else "no such checkpoint")
    if not _looks_like_safetensors(path) and _looks_like_pickle(path):
        raise CheckpointError(str(path), "a pickled checkpoint (format 1, .pt): not loaded, since unpickling a "
                                         "file can run any code; train again to get a .safetensors checkpoint")
    try:
        with safe_open(str(path), framework="pt") as stored:
            metadata = stored.metadata() or {}
            kind = metadata.get("format")
            if kind in (CHECKPOINT_FORMAT, POLICY_FORMAT) and metadata.get("version") == "2":
                raise CheckpointError(str(path), "a version-2 checkpoint, from before Table 6's costs got their own "
                                                 "thresholds and the heading joined the orientation cost: its "
                                                 "policy learned another reward; train again")
            if kind not in (CHECKPOINT_FORMAT, POLICY_FORMAT) or metadata.get("version") != str(CHECKPOINT_VERSION):
                raise CheckpointError(str(path), f"not a hexapod training checkpoint or policy (format "
                                                 f"{CHECKPOINT_VERSION})")
            payload = decode(json.loads(metadata["state"]), stored.get_tensor)
    except CheckpointError:
        raise
    except Exception as error:  # noqa: BLE001 - safetensors, json and decode raise their own kinds
        raise CheckpointError(str(path), f"not a readable checkpoint ({error})") from None
    if not isinstance(payload, dict) or payload.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(str(path), f"not a hexapod training checkpoint (version {CHECKPOINT_VERSION})")
    return payload, kind


def _looks_like_safetensors(path: Path) -> bool:
    """safetensors' layout: an 8-byte little-endian header length N, then N bytes of JSON starting with '{'."""
    with path.open("rb") as stream:
        head = stream.read(9)
    if len(head) < 9:
        return False
    return 8 + int.from_bytes(head[:8], "little") <= path.stat().st_size and head[8:9] == b"{"


def _looks_like_pickle(path: Path) -> bool:
    """torch.save's zip archive, or a bare pickle of protocol 2 to 5."""
    with path.open("rb") as stream:
        head = stream.read(4)
    return head == b"PK\x03\x04" or (head[:1] == b"\x80" and head[1:2] in (b"\x02", b"\x03", b"\x04", b"\x05"))


def _read(path: Path, kind: str) -> dict:
    payload, found = _read_either(path)
    if found != kind:
        raise CheckpointError(str(path), "a policy file, not a training checkpoint (train --resume needs the "
                                         "checkpoint beside it)")
    return payload


def training_meta(scenario: Scenario, learning: object, workers: int) -> dict[str, str]:
    """The `meta` of a training's checkpoints and its log: the scenario (path and text), seed, workers, config."""
    import json
    from dataclasses import asdict

    return {"scenario_path": str(scenario.path), "scenario_text": scenario.text, "seed": str(scenario.seed),
            "workers": str(workers), "learning": json.dumps(asdict(learning), default=str)}
