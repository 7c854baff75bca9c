"""Where rollouts run: the `Rollouts` interface the trainer steps, and the local backend (worker processes on
this machine). The Ray backend (ray_backend.py) implements the same interface on Ray actors."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from cosim.interrupts import children_start_deaf

if TYPE_CHECKING:
    from cosim.scenario import Scenario


class Rollouts(Protocol):
    """K environments stepped together (a gymnasium vector env's interface, autoreset in the same step)."""

    n: int              #: K
    n_actions: int

    def reset(self, seeds: list[int]) -> np.ndarray:
        """Observations (K, n_obs) of new episodes."""

    def step_async(self, actions: np.ndarray) -> None:
        """Start one step of every worker with actions (K, n_actions)."""

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """(obs, rewards, terminated, truncated, infos) of the step started; infos["discarded"] (K,) marks a
        worker that died and whose episode is lost."""

    def get_states(self) -> list[dict]:
        """Every worker's state (HexapodEnv.get_state), for a checkpoint."""

    def set_states(self, states: list[dict]) -> None:
        """Continue every worker from a checkpoint's states."""

    def close(self) -> None: ...


def process_start_method() -> str:
    """How local worker processes start: "fork" (fast: the parent's FMUs and imports are inherited), but
    "forkserver" once Ray runs in this process, whose threads a forked child cannot shut down (it crashes at
    exit). Looks at Ray only if it is already imported."""
    ray = sys.modules.get("ray")
    return "forkserver" if ray is not None and ray.is_initialized() else "fork"


def make_env(scenario: Scenario, worker: int) -> Any:  # noqa: ANN401 - a gymnasium.Env
    """The HexapodEnv of rollout worker `worker` (in its own process; Ctrl-C is left to the trainer)."""
    from cosim.system import resolve
    from learning.env import HexapodEnv

    return HexapodEnv(resolve(scenario), ignore_interrupts=True, worker=worker)


def _vector_env_class() -> type:
    """gymnasium's AsyncVectorEnv re-raising a worker's error as itself. gymnasium raises `type(error)(error)`,
    which for an error whose constructor takes several arguments (FmuCallError: instance, function, status, ...)
    is a TypeError that hides the message (resuming a checkpoint of another FMU build showed only that)."""
    from gymnasium.vector import AsyncVectorEnv
    from gymnasium.vector.async_vector_env import AsyncState

    class ReraisingAsyncVectorEnv(AsyncVectorEnv):
        def _raise_if_errors(self, successes: Any) -> None:  # noqa: ANN401 - gymnasium's signature
            if all(successes):
                return
            errors = [self.error_queue.get() for _ in range(self.num_envs - sum(successes))]
            for index, _, _, _ in errors:             # as gymnasium does: the failed workers are shut down
                self.parent_pipes[index].close()
                self.parent_pipes[index] = None
            self._state = AsyncState.DEFAULT
            _, kind, value, _ = errors[-1]
            raise value if isinstance(value, BaseException) else kind(value)

    return ReraisingAsyncVectorEnv


class LocalRollouts:
    """K worker processes on this machine (gymnasium AsyncVectorEnv, autoreset in the same step)."""

    def __init__(self, env_fns: list[Callable[[], Any]]) -> None:
        from gymnasium.vector import AutoresetMode

        with children_start_deaf():     # each worker lifts the block once its own handlers are set (HexapodEnv)
            self.envs = _vector_env_class()(env_fns, autoreset_mode=AutoresetMode.SAME_STEP,
                                            context=process_start_method())
        self.n = len(env_fns)
        self.n_actions = int(np.prod(self.envs.single_action_space.shape))

    def reset(self, seeds: list[int]) -> np.ndarray:
        return self.envs.reset(seed=seeds)[0]

    def step_async(self, actions: np.ndarray) -> None:
        self.envs.step_async(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        return self.envs.step_wait()

    def get_states(self) -> list[dict]:
        return list(self.envs.call("get_state"))

    def set_states(self, states: list[dict]) -> None:
        self.envs.call("set_own_state", states)

    def close(self) -> None:
        self.envs.close()
