"""A worker's error reaches the learner as itself (gymnasium re-raises `type(error)(error)`, a TypeError for an
error whose constructor takes several arguments)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from components.errors import FmuCallError
from learning.backends import _vector_env_class


class _FailingEnv(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple:
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action: np.ndarray) -> tuple:
        raise FmuCallError("cpg", "fmi3DeserializeFMUState", 3, 0.0, ["size 2576, expected 2728"])


def test_a_workers_fmu_error_arrives_as_itself():
    envs = _vector_env_class()([_FailingEnv, _FailingEnv], context="spawn")
    try:
        envs.reset(seed=[1, 2])
        with pytest.raises(FmuCallError, match="size 2576, expected 2728") as error:
            envs.step(np.zeros((2, 1), dtype=np.float32))
        assert error.value.function == "fmi3DeserializeFMUState"
    finally:
        envs.close(terminate=True)
