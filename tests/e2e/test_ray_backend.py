"""The Ray backend (scale-out issue): a small sweep and a short training on a local Ray instance
(ray.init(num_cpus=2)) against the local backend, FMUs shipped with the job, workers that die, a sweep that
resumes."""

from __future__ import annotations

import json

import pytest

from cosim.scenario import load_scenario
from cosim.system import load_system
from learning.sweep import grid_axes, sweep
from learning.train import train
from tests.e2e.test_learning import _curve
from tests.helpers import LEARN_FLAT, ROOT, short_learning

ray = pytest.importorskip("ray")


pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ray_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("ray-fmus")


@pytest.fixture(scope="module")
def fail_marker(tmp_path_factory):
    return tmp_path_factory.mktemp("ray-fail") / "die-once"


@pytest.fixture(scope="module")
def local_ray(ray_cache, fail_marker):
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR",
             runtime_env={"env_vars": {"HEXAPOD_RAY_CACHE": str(ray_cache),          # where shipped FMUs go
                                       "HEXAPOD_RAY_FAIL_ONCE": str(fail_marker)}})  # for the dying worker
    yield ray
    ray.shutdown()


def _without_timings(result: dict) -> str:
    return json.dumps(result, sort_keys=True)


def test_a_sweep_on_ray_is_the_local_sweep_byte_for_byte(local_ray, ray_cache, cpg_fmu_path, robot_fmu_path):
    axes = grid_axes(load_system(LEARN_FLAT), "1:2:2", "0:90:2")
    local = sweep(load_scenario(LEARN_FLAT), axes, 2.0, workers=2)
    on_ray = sweep(load_scenario(LEARN_FLAT), axes, 2.0, workers=2, backend="ray")
    assert _without_timings(local) == _without_timings(on_ray)
    shipped = sorted(p.name.split("-", 1)[1] for p in ray_cache.iterdir())   # arrived through the object store
    assert shipped == ["cpg.fmu", "robot.fmu"]


def test_a_grid_point_whose_worker_dies_is_retried(local_ray, fail_marker, cpg_fmu_path, robot_fmu_path):
    axes = grid_axes(load_system(LEARN_FLAT), "1:2:2", "0:90:2")
    reference = sweep(load_scenario(LEARN_FLAT), axes, 2.0, workers=2)
    fail_marker.write_text("")                      # the first task to see it ends its worker process
    on_ray = sweep(load_scenario(LEARN_FLAT), axes, 2.0, workers=2, backend="ray")
    assert not fail_marker.exists() and _without_timings(on_ray) == _without_timings(reference)


def test_an_interrupted_sweep_continues_from_its_points(tmp_path, cpg_fmu_path, robot_fmu_path):
    axes = grid_axes(load_system(LEARN_FLAT), "1:2:2", "0:90:2")
    store = tmp_path / "points.jsonl"
    whole = sweep(load_scenario(LEARN_FLAT), axes, 2.0, workers=2, store=store)
    lines = store.read_text().splitlines()
    store.write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])        # two points done, one cut off
    seen = []
    flat = load_scenario(LEARN_FLAT)
    again = sweep(flat, axes, 2.0, workers=2, store=store, progress=lambda n, total: seen.append(n))
    assert seen[0] == 2 and _without_timings(again) == _without_timings(whole)
    edited = store.read_text().splitlines()                # a stored result that is not its point's: computed again
    entry = json.loads(edited[1])
    entry["result"] = {**entry["result"], "forward_velocity_cm_per_s": float("nan")}
    store.write_text("\n".join([edited[0], json.dumps(entry), *edited[2:]]) + "\n")
    seen.clear()
    assert _without_timings(sweep(flat, axes, 2.0, workers=2, store=store,
                                  progress=lambda n, total: seen.append(n))) == _without_timings(whole)
    assert seen[0] == 3                                    # three of the four kept, the edited one run again
    held = len(store.read_text().splitlines())
    other = sweep(flat, axes, 3.0, workers=1, store=store, progress=lambda n, total: seen.append(n))
    assert other["stop_s"] == 3.0 and seen[-5] == 0                     # another stop time: started over
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("points-replaced-")]  # the other sweep's points kept
    assert len(kept) == 1 and len(kept[0].read_text().splitlines()) == held and "moved to" in other["notes"][0]
    store.write_text("{not json\n")                                      # a damaged header: kept aside too
    assert sweep(flat, axes, 3.0, workers=1, store=store)["notes"]
    assert len([p for p in tmp_path.iterdir() if p.name.startswith("points-replaced-")]) == 2   # neither lost


def test_training_on_ray_actors_is_the_local_training(local_ray, tmp_path, cpg_fmu_path, robot_fmu_path):
    local = train(short_learning(), episodes=4, workers=2, out_dir=tmp_path / "local")
    on_ray = train(short_learning(), episodes=4, workers=2, out_dir=tmp_path / "ray", backend="ray")
    assert _curve(on_ray.episodes) == _curve(local.episodes)
    # resumed on Ray from the episode-2 checkpoint: the actors take their own worker's saved state (each actor is
    # handed one state, not the list), and the run goes on exactly as the uninterrupted one
    resumed = train(None, episodes=4, out_dir=tmp_path / "resumed",
                    resume=tmp_path / "ray" / "checkpoint-2.safetensors", backend="ray")
    assert _curve(resumed.episodes) == _curve(on_ray.episodes)


def test_a_dead_rollout_worker_is_replaced_and_its_episode_discarded(local_ray, tmp_path, cpg_fmu_path,
                                                                      robot_fmu_path):
    from learning.ray_backend import RayRollouts

    made = []

    def factory(system, k, address=None):
        rollouts = RayRollouts(system, k, address)
        made.append(rollouts)
        return rollouts

    killed = []

    def progress(record, target):
        if not killed:                       # after the first episode: kill worker 1 in the middle of its next
            made[0].kill_worker(1)
            killed.append(record["episode"])

    from learning import ray_backend

    original = ray_backend.RayRollouts
    ray_backend.RayRollouts = factory
    try:
        result = train(short_learning(), episodes=4, workers=2, out_dir=tmp_path / "kill",
                       backend="ray", progress=progress)
    finally:
        ray_backend.RayRollouts = original
    assert made[0].discarded == 1 and len(result.episodes) == 4 and not result.interrupted
    assert all(e["steps"] == 8 for e in result.episodes)                 # no cut-short episode was recorded


def test_the_cli_refuses_an_address_without_ray(tmp_path):
    from tests.helpers import hexapod

    result = hexapod("sweep", str(ROOT / "scenarios" / "learn_tripod_flat.toml"), "--address", "auto")
    assert result.returncode == 1 and "--address needs --backend ray" in result.stderr
