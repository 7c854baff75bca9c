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
    x1, work1, squared1, height1 = (get(robot, "base_position")[0], get(robot, "total_abs_work"),
                                    get(robot, "total_torque_squared"), get(robot, "base_height"))
    roll, pitch, yaw = get(robot, "base_rpy")
    speed_excess = np.maximum(get(robot, "window_peak_abs_qdot") - 3.81, 0)   # Table 6 at the servo's no-load speed
    torque_excess = np.maximum(get(robot, "window_peak_abs_tau") - 0.925, 0)   # and stall torque (Table 2's AX-12A)
    assert np.any(speed_excess > 0), "the step should pass Table 6's speed threshold (it checks that cost)"
    expected = (r.kv_per_m * (x1 - x0) - r.ke * ((work1 - work0) + (squared1 - squared0))
                - r.joint_speed_cost * np.sum(speed_excess**2) - r.torque_cost * np.sum(torque_excess**2)
                - r.orientation_cost * (roll**2 + pitch**2 + yaw**2) - r.height_cost * (height1 - height0) ** 2)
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


def test_the_episode_record_sums_the_reward_terms_and_shows_how_the_actions_moved(env):
    """The summary's reward terms add up to the return, term by term equal to the steps' own; the action spread
    sees a policy that alternates every step (sd and step change of mu by hand), and heading and drift are the
    readings' own differences."""
    from learning.features import REWARD_TERMS

    env.reset(seed=2)
    start_rpy, start_y = env.master.get(env.robot, "base_rpy"), env.master.get(env.robot, "base_position")[1]
    sums, total, info = dict.fromkeys(REWARD_TERMS, 0.0), 0.0, {}
    for k in range(8):                                         # mu 1.125 and 2.375 in turn, phi_hk fixed
        _, reward, _, _, info = env.step(np.array([-0.5 if k % 2 else 0.5, 0.5], dtype=np.float32))
        total += reward
        for name in REWARD_TERMS:
            sums[name] += info["reward_terms"][name]
    episode = info["episode"]
    assert episode["return"] == pytest.approx(total, rel=1e-12)
    assert episode["reward_terms"] == pytest.approx(sums, rel=1e-12, abs=1e-15)
    assert sum(episode["reward_terms"].values()) == pytest.approx(episode["return"], rel=1e-12)
    mu = episode["action_spread"]["cpg.mu"]
    assert mu["sd"] == pytest.approx(0.625) and mu["step_change"] == pytest.approx(1.25)
    assert episode["action_spread"]["cpg.phi_hk"] == {"sd": pytest.approx(0.0, abs=1e-6), "step_change": 0.0}
    end_rpy, end_y = env.master.get(env.robot, "base_rpy"), env.master.get(env.robot, "base_position")[1]
    assert episode["heading_change_deg"] == pytest.approx(np.degrees(end_rpy[2] - start_rpy[2]), abs=1e-9)
    assert episode["lateral_drift_cm"] == pytest.approx((end_y - start_y) * 100, abs=1e-9)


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
