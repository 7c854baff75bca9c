"""`hexapod train`: DDPG in the loop, with K rollout worker processes feeding the learner's buffer.

The loop is a pipeline (gymnasium's AsyncVectorEnv, one process per worker): the learner sends the
workers their actions, makes its minibatch updates while they run their co-simulations for one
action period, then takes their transitions. So the learner and the workers compute at the same
time, and the actions of a step come from the weights before that step's updates (a lag of one
round: K updates per worker step, bounded and logged as `staleness_updates`). The schedule is
fixed by the seed and K, so the same seed and worker count give the same learning curve, and a
run resumed from a checkpoint continues exactly as an uninterrupted one.

Checkpoints (`DIR/checkpoint-<episode>.safetensors`, `DIR/final.safetensors`, and on Ctrl-C
`DIR/interrupted.safetensors`, each with its policy file beside it, learning/checkpoint.py):
checkpoint.py. Where the workers run: backends.py (local processes) and ray_backend.py.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cosim.interrupts import StopRequests
from cosim.scenario import Scenario
from learning.backends import LocalRollouts, Rollouts, make_env
from learning.checkpoint import SUFFIX, Checkpoint, training_meta
from learning.config import DdpgConfig, parse_learning
from learning.ddpg import Ddpg
from learning.output_dir import exclusive, require_fresh
from learning.training_log import UPDATE_LOG_EVERY, TrainingLog


@dataclass
class TrainState:
    """The trainer's own counters and the episodes in progress (the learner and the workers keep theirs)."""

    global_step: int = 0                                       #: environment steps of all workers
    episodes: list[dict] = field(default_factory=list)         #: every finished episode's record
    obs: np.ndarray | None = None                              #: the workers' current observations (K, n_obs)
    returns: np.ndarray | None = None                          #: reward so far of each worker's episode (K,)
    wall_s: float = 0.0


@dataclass(frozen=True)
class TrainResult:
    out_dir: Path | None
    final_checkpoint: Path | None
    episodes: list[dict]
    interrupted: bool
    wall_s: float
    global_step: int
    updates: int
    learner: Ddpg


class Trainer:
    """The pipelined DDPG loop over K rollouts (any gymnasium env with a [-1, 1] Box action space)."""

    def __init__(self, rollouts: Rollouts, config: DdpgConfig, seed: int, seconds_per_step: float = 1.0,  # noqa: ANN401
                 log: TrainingLog | None = None, checkpoints: tuple[Path, int] | None = None,
                 meta: dict | None = None, evaluation: tuple[Callable[[Ddpg], dict], int] | None = None) -> None:
        """`seconds_per_step`: simulated time of one env step (the logs' clock); `checkpoints`: (folder, every
        N episodes); `evaluation`: (a greedy evaluator, every N episodes)."""
        self.rollouts, self.config, self.seed, self.evaluation = rollouts, config, seed, evaluation
        self.k = rollouts.n
        self.seconds_per_step, self.log, self.checkpoints, self.meta = seconds_per_step, log, checkpoints, meta or {}
        obs = rollouts.reset([seed * 1000 + i for i in range(self.k)])
        self.learner = Ddpg(obs.shape[1], rollouts.n_actions, config, seed)
        self.state = TrainState(obs=obs, returns=np.zeros(self.k))
        self._started = time.perf_counter()

    def restore(self, checkpoint: Checkpoint) -> None:
        """Continue from a checkpoint (its learner, workers, counters)."""
        self.learner.load_state_dict(checkpoint.learner)
        self.rollouts.set_states(checkpoint.env_states)
        self.state = TrainState(checkpoint.global_step, list(checkpoint.episodes), checkpoint.obs,
                                checkpoint.returns, checkpoint.wall_s)
        self._started = time.perf_counter() - self.state.wall_s

    def run(self, target_episodes: int, progress: Callable[[dict, int], None] | None = None) -> bool:
        """Step until `target_episodes` episodes are done; False if Ctrl-C stopped it first (state consistent)."""
        with StopRequests() as stop:      # Ctrl-C or SIGTERM: finish the round, save a checkpoint, stop
            while len(self.state.episodes) < target_episodes and stop.received is None:
                self._round(target_episodes, progress)
        self.state.wall_s = time.perf_counter() - self._started
        return stop.received is None

    def run_steps(self, target_steps: int, after_round: Callable[[TrainState], None] | None = None) -> bool:
        """Step until `target_steps` environment steps are done (a budget of experience: episodes a safety event
        ends early are shorter), calling `after_round` after each round; False if Ctrl-C or SIGTERM stopped it
        first (at the end of a round: the state is consistent). No checkpoints of its own."""
        with StopRequests() as stop:
            while self.state.global_step < target_steps and stop.received is None:
                self._round(sys.maxsize, None)
                if after_round is not None:
                    after_round(self.state)
        self.state.wall_s = time.perf_counter() - self._started
        return stop.received is None

    def _round(self, target: int, progress: Callable | None) -> None:
        """One step of every worker; the learner's updates run while the workers simulate."""
        c, learner, state = self.config, self.learner, self.state
        random = state.global_step < c.learning_starts
        actions = learner.act(state.obs, explore=True, random=random)
        self.rollouts.step_async(actions)
        updates_before = learner.updates
        to_log = None
        if not random and learner.buffer.size >= c.batch_size:
            for _ in range(c.updates_per_step * self.k):
                stats = learner.update()
                if learner.updates % UPDATE_LOG_EVERY == 0:
                    to_log = {**asdict(stats), "updates": learner.updates}
        if self.log and to_log is not None:
            # the round's updates: the next actions come from weights this many updates newer than these
            to_log["staleness_updates"] = learner.updates - updates_before
            self.log.update(state.global_step * self.seconds_per_step, to_log)
        next_obs, rewards, terminated, truncated, infos = self.rollouts.step_wait()
        episodes_before = len(state.episodes)
        state.global_step += self.k
        state.returns = state.returns + rewards
        discarded = infos.get("discarded", np.zeros(self.k, dtype=bool))
        for i in range(self.k):
            if discarded[i]:                   # its worker died: the episode is lost, it starts a new one
                state.returns[i] = 0.0
                continue
            done = bool(terminated[i] or truncated[i])
            real_next = infos["final_obs"][i] if done else next_obs[i]
            learner.buffer.add(state.obs[i], actions[i], float(rewards[i]), real_next, bool(terminated[i]))
            if done:
                extra = env_entry(infos["final_info"]["episode"], i) if "episode" in infos.get("final_info", {}) \
                    else {}
                self._episode_done(i, extra, target, progress)
        state.obs = next_obs
        if self.checkpoints:                   # at the end of a round: every worker's transition is in
            folder, every = self.checkpoints
            done = len(state.episodes)
            if done < target and episodes_before // every < done // every:
                self.save(folder / f"checkpoint-{done}{SUFFIX}")

    def _episode_done(self, worker: int, extra: dict, target: int, progress: Callable | None) -> None:
        state = self.state
        if len(state.episodes) < target:
            record = {**extra, "return": float(state.returns[worker]), "episode": len(state.episodes) + 1,
                      "worker": worker, "global_step": state.global_step,
                      "wall_s": time.perf_counter() - self._started}
            record.setdefault("steps", 0)
            if self.evaluation and len(state.episodes) % self.evaluation[1] == self.evaluation[1] - 1:
                record["evaluation"] = self.evaluation[0](self.learner)
            state.episodes.append(record)
            if self.log:
                self.log.episode(state.global_step * self.seconds_per_step, record)
            if progress:
                progress(record, target)
        state.returns[worker] = 0.0

    def save(self, path: Path) -> Path:
        """A checkpoint of everything (learner, workers, counters) at the end of the current round."""
        self.state.wall_s = time.perf_counter() - self._started
        return Checkpoint(self.learner.state_dict(), self.state.global_step, self.state.episodes, self.state.obs,
                          self.state.returns, self.rollouts.get_states(), self.meta, self.state.wall_s).save(path)


def env_entry(vectorised: dict, i: int) -> dict:
    """Env i's part of a vector env's info dict (gymnasium stacks each key into an array, masks in `_key`)."""
    entry = {}
    for key, value in vectorised.items():
        if key.startswith("_"):
            continue
        if isinstance(value, dict):
            entry[key] = env_entry(value, i)
        else:
            item = value[i]
            entry[key] = item.item() if isinstance(item, np.generic) else item
    return entry


def train(scenario: Scenario | None, episodes: int | None = None, workers: int | None = None,
          out_dir: Path = Path("runs/train"), resume: Path | Checkpoint | None = None,
          progress: Callable[[dict, int], None] | None = None,
          rollouts_factory: Callable[[list[Callable[[], Any]]], Rollouts] | None = None,
          backend: str = "local", address: str | None = None, force: bool = False) -> TrainResult:
    """Train on a parsed scenario until `episodes` episodes are done (default: its [learning] episodes); the
    training log, checkpoints and final.safetensors go to `out_dir`, which the training holds alone
    (OutputInUseError if another holds it) and which must be empty unless resuming or `force`. With `resume` (a
    checkpoint or its file), the checkpoint's own scenario and worker count are used (`scenario` may be None).
    `backend` "ray" puts the rollout workers on Ray actors (learning/ray_backend.py; `address` joins an existing
    cluster)."""
    from cosim.system import resolve
    from learning.evaluate import GreedyEvaluator

    checkpoint = Checkpoint.load(resume) if isinstance(resume, Path) else resume
    if checkpoint is not None:
        scenario = checkpoint.scenario()
    if scenario is None:
        raise ValueError("train() needs a scenario or a checkpoint to resume")
    config = parse_learning(scenario)
    k = checkpoint.workers if checkpoint else (workers or config.workers)
    target = episodes or config.episodes
    with exclusive(out_dir, "training"):          # one writer per folder, from before its first file
        if checkpoint is None and not force:
            require_fresh(out_dir)
        torch.set_num_threads(1)
        meta = training_meta(scenario, config, k)
        if backend == "ray":
            from learning.ray_backend import RayRollouts

            rollouts = RayRollouts(resolve(scenario), k, address)
        else:
            env_fns = [functools.partial(make_env, scenario, i) for i in range(k)]
            rollouts = (rollouts_factory or LocalRollouts)(env_fns)
        try:
            with contextlib.ExitStack() as stack, TrainingLog(out_dir / "training.mcap", meta) as log:
                evaluator = GreedyEvaluator(resolve(scenario), config) if config.evaluate_every else None
                if evaluator:
                    stack.callback(evaluator.close)
                trainer = Trainer(rollouts, config.ddpg, scenario.seed, config.action_period_s, log,
                                  (out_dir, config.checkpoint_every), meta,
                                  (evaluator, config.evaluate_every) if evaluator else None)
                if checkpoint is not None:
                    trainer.restore(checkpoint)
                for record in trainer.state.episodes:         # a resumed log holds the whole history
                    log.episode(record["global_step"] * config.action_period_s, record)
                finished = trainer.run(target, progress)
                final = trainer.save(out_dir / (("final" if finished else "interrupted") + SUFFIX))
        finally:
            rollouts.close()
        return TrainResult(out_dir, final, trainer.state.episodes, not finished, trainer.state.wall_s,
                           trainer.state.global_step, trainer.learner.updates, trainer.learner)
