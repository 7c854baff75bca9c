"""Benchmark groups of learning: training throughput with 1 and 2 workers, the learner's cost per update, the
paper's schedule projected; the Ray backend against local processes."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from bench.figures import ROOT, Figure, interleaved

#: Short trainings for throughput: no greedy evaluation, random actions for the first steps.
THROUGHPUT_LEARNING = {"learning.evaluate_every": 0}


def training_figures(repeats: int, quick: bool) -> tuple[list[Figure], dict[str, float]]:
    """DDPG in the loop: environment steps (1 s each) per second with 1 and 2 rollout workers (the learner
    updating alongside, one update per environment step), the learner's cost per update, and the paper's
    schedule (1400 episodes x 200 steps) projected from the 2-worker rate."""
    import tempfile

    import torch

    from cosim.scenario import load_scenario, scenario_variant
    from learning.config import DdpgConfig
    from learning.ddpg import Ddpg
    from learning.train import train

    scenario = ROOT / "scenarios" / "learn_tripod_flat.toml"
    steps_per_episode = 20 if quick else 50
    variant = scenario_variant(load_scenario(scenario), {**THROUGHPUT_LEARNING, "learning.ddpg.learning_starts": 130,
                                                         "learning.episode_steps": steps_per_episode})
    episodes = 4 if quick else 8

    def rate(workers: int) -> float:
        with tempfile.TemporaryDirectory() as tmp:
            result = train(variant, episodes, workers, Path(tmp))
        first = result.episodes[workers - 1]                  # after the workers' first episodes (start-up)
        steps = result.global_step - first["global_step"]
        return steps / (result.wall_s - first["wall_s"])

    one, two = interleaved(max(1, repeats - 1), lambda: rate(1), lambda: rate(2))
    torch.set_num_threads(1)
    learner = Ddpg(51, 2, DdpgConfig(), 0)
    rng = np.random.default_rng(0)
    for _ in range(1000):
        learner.buffer.add(rng.normal(size=51), rng.uniform(-1, 1, 2), 1.0, rng.normal(size=51), False)
    for _ in range(20):
        learner.update()
    started, n = time.perf_counter(), 300
    for _ in range(n):
        learner.update()
    update_ms = (time.perf_counter() - started) / n * 1e3
    two_rate = statistics.median(two)
    paper_steps = 1400 * 200
    # the shipped learn_* scenarios also run a greedy 200 s episode every 10th, in the learner (at 1 worker's rate)
    evaluation_steps = 1400 // 10 * 200
    projected_min = (paper_steps / two_rate + evaluation_steps / statistics.median(one)) / 60
    from bench.learning_substep import shipped_sub_step_s

    physics = f"{shipped_sub_step_s(variant) * 1e3:g} ms physics ({scenario.stem})"
    return [Figure("training: environment steps (1 s) per second, 2 workers", two_rate, statistics.median(one),
                   "the same with 1 worker", "steps/s", "ratio >= 1"),
            Figure("training: learner cost per update (batch 128, 64-64 networks)", update_ms,
                   1e3 / statistics.median(one), "one environment step of 1 worker (ms)", "ms"),
            Figure(f"paper schedule (1400 x 200 steps, a greedy episode every 10th), 2 workers, {physics}: "
                   "projected wall time", projected_min, 30.0, "target 30 min", "min", "ratio <= 1"),
            Figure("workers at which the learner becomes the bottleneck (projection: one update per step)",
                   1e3 / statistics.median(one) / update_ms, 1.0, "one worker", "workers")], \
        {"training_steps_per_s_1_worker": statistics.median(one), "training_steps_per_s_2_workers": two_rate,
         "learner_bound_workers": 1e3 / statistics.median(one) / update_ms,
         "learner_update_ms": update_ms, "paper_schedule_projected_min": projected_min}


def ray_figures(quick: bool) -> tuple[list[Figure], dict[str, float]]:
    """The Ray backend against the local one on this machine (2 CPUs for both): sweep points per second and
    training environment steps per second, after Ray has started (its start-up, ~5 s, is reported apart). Where
    a cluster would make the learner the bottleneck is a training figure (training_figures). Without Ray the
    group says so in the JSON and adds no figure."""
    import tempfile

    try:
        import ray
    except ImportError:
        return [], {"ray": 'not installed (pip install -e ".[ray]")'}
    from cosim.scenario import load_scenario, scenario_variant
    from cosim.system import load_system
    from learning.sweep import grid_axes, sweep
    from learning.train import train

    scenario = ROOT / "scenarios" / "learn_tripod_flat.toml"
    axes = grid_axes(load_system(scenario), "1:3:2", "0:150:6")
    stop = 2.0 if quick else 5.0
    started = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    ray_start_s = time.perf_counter() - started
    try:
        def sweep_rate(backend: str) -> float:
            t0 = time.perf_counter()
            sweep(load_scenario(scenario), axes, stop, workers=2, backend=backend)
            return len(axes[0].values) * len(axes[1].values) / (time.perf_counter() - t0)

        variant = scenario_variant(load_scenario(scenario), {**THROUGHPUT_LEARNING, "learning.episode_steps": 30,
                                                             "learning.ddpg.learning_starts": 70})

        def train_rate(backend: str) -> float:
            with tempfile.TemporaryDirectory() as tmp:
                result = train(variant, 4 if quick else 6, 2, Path(tmp), backend=backend)
            first = result.episodes[1]
            return (result.global_step - first["global_step"]) / (result.wall_s - first["wall_s"])

        local_sweep, ray_sweep = interleaved(1, lambda: sweep_rate("local"), lambda: sweep_rate("ray"))
        local_train, ray_train = interleaved(1, lambda: train_rate("local"), lambda: train_rate("ray"))
    finally:
        ray.shutdown()
    return [Figure("Ray backend: sweep points per second (5 s runs, 2 CPUs)", ray_sweep[0], local_sweep[0],
                   "local processes", "points/s"),
            Figure("Ray backend: training environment steps per second, 2 actors", ray_train[0], local_train[0],
                   "2 local worker processes", "steps/s")], \
        {"ray_start_s": ray_start_s, "ray_sweep_points_per_s": ray_sweep[0], "local_sweep_points_per_s": local_sweep[0],
         "ray_training_steps_per_s": ray_train[0], "local_training_steps_per_s": local_train[0]}

