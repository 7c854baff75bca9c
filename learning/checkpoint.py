"""The training checkpoint: one type, saved and loaded here only (its format lives nowhere else).

A checkpoint (`DIR/checkpoint-<episode>.pt`, `DIR/final.pt`, on Ctrl-C `DIR/interrupted.pt`) holds the
learner (networks, optimisers, buffer, generators), every rollout worker's co-simulation state, the
trainer's counters and episode history, and `meta`: the training scenario's path and text, its seed,
the worker count and the learning configuration. The scenario travels inside, so `train --resume` and
`evaluate` need nothing but the file.
"""

from __future__ import annotations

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

#: The on-disk format's version; a file of another version is refused, not guessed at.
CHECKPOINT_VERSION = 1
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
        """Write atomically (a partial file, then a rename), with Ctrl-C deferred until it is on disk."""
        from cosim.interrupts import deferred_interrupts

        payload = {"version": CHECKPOINT_VERSION, **{key: getattr(self, key) for key in PAYLOAD_KEYS[1:]}}
        partial = path.with_suffix(".pt.partial")
        with deferred_interrupts():
            torch.save(payload, partial)
            partial.replace(path)
        return path

    @classmethod
    def load(cls, path: Path) -> Checkpoint:
        """Read a checkpoint written by `save`; CheckpointError for anything else."""
        if not path.is_file():
            raise CheckpointError(str(path), "no such checkpoint")
        try:
            payload = torch.load(path, weights_only=False)
        except Exception as error:  # noqa: BLE001 - torch raises many kinds for a bad file
            raise CheckpointError(str(path), f"not a readable checkpoint ({error})") from None
        if not isinstance(payload, dict) or payload.get("version") != CHECKPOINT_VERSION:
            raise CheckpointError(str(path), f"not a hexapod training checkpoint (version {CHECKPOINT_VERSION})")
        missing = [key for key in PAYLOAD_KEYS if key not in payload]
        meta = payload.get("meta")
        if isinstance(meta, dict):
            missing += [f"meta.{key}" for key in META_KEYS if not isinstance(meta.get(key), str)]
        elif "meta" not in missing:
            missing.append("meta")          # there, but not a table
        if missing:
            raise CheckpointError(str(path), f"a checkpoint without {', '.join(missing)}")
        return cls(**{key: payload[key] for key in PAYLOAD_KEYS[1:]})

    @property
    def workers(self) -> int:
        return int(self.meta["workers"])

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
        return int(self.learner["actor"]["net.0.weight"].shape[1])

    def actor(self, n_actions: int, config: DdpgConfig) -> Ddpg:
        """A learner holding this checkpoint's actor (for acting greedily; its critic and buffer are fresh)."""
        from learning.ddpg import Ddpg

        learner = Ddpg(self.n_observations, n_actions, config, 0)
        learner.actor.load_state_dict(self.learner["actor"])
        return learner


def training_meta(scenario: Scenario, learning: object, workers: int) -> dict[str, str]:
    """The `meta` of a training's checkpoints and its log: the scenario (path and text), seed, workers, config."""
    import json
    from dataclasses import asdict

    return {"scenario_path": str(scenario.path), "scenario_text": scenario.text, "seed": str(scenario.seed),
            "workers": str(workers), "learning": json.dumps(asdict(learning), default=str)}
