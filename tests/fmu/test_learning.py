"""The learning env over the co-simulation: gymnasium's and stable-baselines3's checkers, the reward by hand,
each safety event, truncation, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.scenario import Scenario
from cosim.system import resolve
from learning.config import parse_learning
from learning.env import HexapodEnv
from tests.helpers import NO_RESET_NOISE, short_learning


def env_of(scenario: Scenario) -> HexapodEnv:
    return HexapodEnv(resolve(scenario))


@pytest.fixture(scope="module")
def env(cpg_fmu_path, robot_fmu_path):
    environment = env_of(short_learning())
    yield environment
    environment.close()


def test_the_env_passes_gymnasiums_and_stable_baselines3s_checkers(env):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)
    assert env.observation_space.shape == (51,) and env.action_space.shape == (2,)


def test_the_reward_is_eq_23_and_table_6_by_hand(env):
    """One step's reward from the FMU's own outputs before and after it, computed here independently."""
    env.reset(seed=3)
    robot = env.robot
    get = env.master.get
    x0, work0, squared0, height0 = (get(robot, "base_position")[0], get(robot, "total_abs_work"),
                                    get(robot, "total_torque_squared"), get(robot, "base_height"))
    _, reward, terminated, _, info = env.step(np.array([0.4, 0.5], dtype=np.float32))
    r = parse_learning(env.system.scenario).reward
    s = parse_learning(env.system.scenario).safety
    x1, work1, squared1, height1 = (get(robot, "base_position")[0], get(robot, "total_abs_work"),
                                    get(robot, "total_torque_squared"), get(robot, "base_height"))
    roll, pitch, _ = get(robot, "base_rpy")
    speed_excess = np.maximum(get(robot, "window_peak_abs_qdot") - s.max_joint_speed_rad_per_s, 0)
    torque_excess = np.maximum(get(robot, "window_peak_abs_tau") - s.max_joint_torque_nm, 0)
    expected = (r.kv_per_m * (x1 - x0) - r.ke * ((work1 - work0) + (squared1 - squared0))
                - r.joint_speed_cost * np.sum(speed_excess**2) - r.torque_cost * np.sum(torque_excess**2)
                - r.orientation_cost * (roll**2 + pitch**2) - r.height_cost * (height1 - height0) ** 2)
    assert not terminated and reward == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert info["reward_terms"]["progress"] == pytest.approx(r.kv_per_m * (x1 - x0))
    assert info["action_values"]["cpg.mu"] == pytest.approx(0.5 + 1.4 / 2 * 2.5)        # [-1, 1] -> [0.5, 3]
    assert get("cpg", "phi_hk") == pytest.approx(0.5 * np.pi)


@pytest.mark.parametrize("event, changes", [
    ("joint speed", {"learning.safety.max_joint_speed_rad_per_s": 0.5}),
    ("joint torque", {"learning.safety.max_joint_torque_nm": 0.1}),
    ("roll", {"learning.safety.max_roll_rad": 0.0001}),
    ("leg collision", {"learning.safety.min_leg_clearance_m": 0.2}),
    ("fall", {"components.robot.parameters.base_position_start": [0.0, 0.0, 0.06],     # legs folded up: the
              "components.robot.parameters.q_start": [0.0, 1.2, 0.0] * 6}),            # body drops
])
def test_each_safety_event_ends_the_episode_with_the_terminal_reward(event, changes, cpg_fmu_path, robot_fmu_path):
    environment = env_of(short_learning({**NO_RESET_NOISE, **changes}))
    try:
        environment.reset(seed=0)
        _, reward, terminated, truncated, info = environment.step(np.zeros(2, dtype=np.float32))
    finally:
        environment.close()
    assert terminated and not truncated and info["termination"] == event
    assert info["reward_terms"]["terminal"] == -10.0 and reward <= -10.0 + info["reward_terms"]["progress"]
    assert info["episode"]["termination"] == event


def test_an_episode_is_truncated_after_its_steps(env):
    env.reset(seed=1)
    flags = [env.step(np.zeros(2, dtype=np.float32))[3] for _ in range(8)]
    assert flags == [False] * 7 + [True]


def test_the_same_seed_gives_the_same_episode(env):
    def episode(seed: int) -> np.ndarray:
        obs, _ = env.reset(seed=seed)
        rows = [obs] + [env.step(np.array([0.3, 0.4], dtype=np.float32))[0] for _ in range(3)]
        return np.array(rows)

    assert np.array_equal(episode(5), episode(5)) and not np.array_equal(episode(5), episode(6))


@pytest.mark.slow
def test_stable_baselines3_ddpg_trains_on_the_env_unchanged(env):
    from stable_baselines3 import DDPG

    model = DDPG("MlpPolicy", env, learning_starts=8, batch_size=8, train_freq=1, seed=0, verbose=0)
    model.learn(total_timesteps=24)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)


def test_a_failed_step_ends_the_episode_as_an_instability(cpg_fmu_path, robot_fmu_path):
    """The physics leaving its valid region (a MasterError after every halving) terminates the episode with the
    terminal reward; `hexapod evaluate` ends the same way (tests/e2e/test_learning.py)."""
    environment = env_of(short_learning({**NO_RESET_NOISE, "components.robot.parameters.max_penetration": 0.00001,
                                         "experiment.max_step_halvings": 1}))
    try:
        environment.reset(seed=0)
        _, reward, terminated, truncated, info = environment.step(np.zeros(2, dtype=np.float32))
    finally:
        environment.close()
    assert terminated and not truncated and info["termination"].startswith("instability: ")
    assert "penetrates" in info["termination"] and info["reward_terms"]["terminal"] == -10.0
