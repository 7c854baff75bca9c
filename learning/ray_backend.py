"""The Ray backend of `hexapod sweep` and `hexapod train` (`--backend ray [--address ADDR]`).

Ray (an optional extra, `pip install -e ".[ray]"`) runs the same work as the local backend across a cluster:

- **FMUs travel with the job.** The driver resolves the scenario (building the FMUs where it runs), puts each
  FMU's bytes in Ray's object store once, and every task or actor writes them to a local cache directory named
  by their SHA-256 before it builds its co-simulation. No shared disk, no compiler on the workers.
- **Sweep**: each grid point is a Ray task (`run_point` on the shipped system). Ray retries a task whose
  worker dies (`max_retries`); the driver keeps the results in grid order, so the report and the JSON are the
  local backend's, byte for byte apart from timings.
- **Training**: each rollout worker is a Ray actor holding its own co-simulation (a HexapodEnv). The learner
  acts for all workers on their latest observations each round and sends one action each, and trains while
  they simulate, exactly as with local processes: the policy a worker follows is never older than the
  updates of one round (`updates_per_step x workers`, logged as `staleness_updates`). Inference in the learner
  costs ~70 us per call (two workers) against ~21 ms of simulation per 1 s step, so shipping a copy of the actor
  network to each worker would save nothing here; the learning curve is then the local backend's, to the bit. A worker
  whose actor dies is replaced by a new one, its episode is discarded (no transition of it reaches the
  buffer) and it starts a fresh episode.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import socket
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from components.errors import HexapodError
from cosim.system import System

#: Ray retries a grid point this often when its worker dies.
TASK_RETRIES = 3


#: How long a cluster's address may take to accept a connection before --address is called unreachable.
CONNECT_TIMEOUT_S = 5.0


def check_reachable(address: str) -> None:
    """HexapodError unless something accepts a TCP connection at `address` ("host:port" or "ray://host:port";
    "auto" and "local" are Ray's to resolve). Ray itself retries an unreachable address for minutes."""
    if address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise HexapodError(f"--address {address}: expected HOST:PORT (or ray://HOST:PORT, auto)")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as error:
        cause = error.strerror or type(error).__name__
        raise HexapodError(f"--address {address}: no Ray cluster answers there ({cause}); start one with `ray start "
                           "--head`, or leave --address out for a local instance") from None


def require_ray(address: str | None = None) -> Any:  # noqa: ANN401 - the ray module
    """Import Ray and connect: to `address` (an existing cluster) or a local instance."""
    try:
        import ray
    except ImportError:
        raise HexapodError('--backend ray needs Ray: pip install -e ".[ray]"') from None
    if not ray.is_initialized():
        if address:
            check_reachable(address)
        ray.init(address=address, include_dashboard=False, log_to_driver=False, logging_level="ERROR",
                 runtime_env={"py_modules": _our_packages(), "excludes": ["__pycache__", "*.pyc"]})
    return ray


def _our_packages() -> list[str]:
    """Our packages' folders: Ray uploads them with the job, so a worker on another node imports this code,
    not whatever version (if any) its disk holds. Third-party packages must be installed on every node."""
    root = Path(__file__).resolve().parents[1]
    return [str(root / name) for name in ("components", "cosim", "learning")]


def ship_fmus(ray: Any, system: System) -> dict[str, Any]:  # noqa: ANN401
    """Each component's FMU bytes in the object store: instance name -> (sha256, object ref)."""
    shipped = {}
    for component in system.components:
        data = component.fmu_path.read_bytes()
        shipped[component.name] = (hashlib.sha256(data).hexdigest(), ray.put(data))
    return shipped


def materialize(system: System, fmus: dict[str, tuple[str, bytes]]) -> System:
    """The system with every FMU path pointing at a local copy of its shipped bytes (cached by hash)."""
    cache = Path(os.environ.get("HEXAPOD_RAY_CACHE", Path(tempfile.gettempdir()) / "hexapod-ray-fmus"))
    cache.mkdir(parents=True, exist_ok=True)
    components = []
    for component in system.components:
        digest, data = fmus[component.name]
        path = cache / f"{digest}-{component.fmu_path.name}"
        if not path.exists():
            partial = path.with_suffix(f".{os.getpid()}.partial")
            partial.write_bytes(data)
            partial.replace(path)
        components.append(dataclasses.replace(component, fmu_path=path))
    return dataclasses.replace(system, components=tuple(components))


def _fetch(ray: Any, shipped: dict[str, Any]) -> dict[str, tuple[str, bytes]]:  # noqa: ANN401
    """The FMU bytes behind the refs (refs nested in an argument arrive as refs: one copy per node)."""
    return {name: (digest, ray.get(ref)) for name, (digest, ref) in shipped.items()}


# ---------------------------------------------------------------------------- sweep


def sweep_points(system: System, points: list[dict[str, float]], stop_s: float, address: str | None = None,
                 on_result: Callable[[int, dict], None] | None = None) -> list[dict]:
    """Every point as a Ray task on the shipped system; results in the points' order. `on_result(i, result)`
    is called as each one arrives (for progress and for persisting)."""
    ray = require_ray(address)
    shipped = ship_fmus(ray, system)
    system_ref = ray.put(system)

    @ray.remote(max_retries=TASK_RETRIES, num_cpus=1)
    def run(system_arg: System, fmus: dict[str, Any], values: dict[str, float]) -> dict:  # noqa: ANN401
        from learning.sweep_point import run_point

        _die_once_for_the_failure_test()
        return run_point(values, stop_s, materialize(system_arg, _fetch(ray, fmus)))

    pending = {run.remote(system_ref, shipped, values): i for i, values in enumerate(points)}
    results: list[dict | None] = [None] * len(points)
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        i = pending.pop(done[0])
        results[i] = ray.get(done[0])
        if on_result:
            on_result(i, results[i])
    return results  # type: ignore[return-value]


def _die_once_for_the_failure_test() -> None:
    """If $HEXAPOD_RAY_FAIL_ONCE names an existing file, remove it and end this worker process (the test of a
    worker dying in the middle of a grid point; unset in normal use)."""
    marker = os.environ.get("HEXAPOD_RAY_FAIL_ONCE")
    if marker:
        try:
            os.remove(marker)
        except FileNotFoundError:
            return
        os._exit(1)


# ---------------------------------------------------------------------------- training rollouts


class RayRollouts:
    """K rollout workers as Ray actors, the `backends.Rollouts` interface (same-step autoreset, batched infos)."""

    def __init__(self, system: System, n_workers: int, address: str | None = None) -> None:
        from gymnasium.vector import VectorEnv

        self.ray = require_ray(address)
        self.system = system
        self.shipped = ship_fmus(self.ray, system)
        self.system_ref = self.ray.put(system)
        from learning.config import parse_learning

        self.n = n_workers
        self.n_actions = len(parse_learning(system.scenario).actions)
        self.actors = [self._actor(i) for i in range(n_workers)]
        batching = VectorEnv()                      # gymnasium's batching of per-env info dicts
        batching.num_envs = n_workers
        self._merge = batching._add_info
        self._pending: list[Any] = []
        self._fresh: dict[int, tuple[np.ndarray, dict]] = {}   # replaced workers: their first observation
        self.discarded = 0                            # episodes lost to workers that died

    def _actor(self, worker: int) -> Any:  # noqa: ANN401 - a Ray actor handle
        return _env_actor(self.ray).remote(self.system_ref, self.shipped, worker)

    def reset(self, seeds: list[int]) -> np.ndarray:
        results = self.ray.get([actor.reset.remote(seed) for actor, seed in zip(self.actors, seeds, strict=True)])
        return np.stack([obs for obs, _ in results])

    def _replace(self, i: int) -> None:
        """A new actor for a worker that died, on a fresh episode; its next transition is discarded."""
        self.actors[i] = self._actor(i)
        self._fresh[i] = self.ray.get(self.actors[i].reset.remote(None))
        self.discarded += 1

    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [None if i in self._fresh else actor.step.remote(action)
                         for i, (actor, action) in enumerate(zip(self.actors, actions, strict=True))]

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        from ray.exceptions import RayActorError

        observations, rewards, terminated, truncated, infos = [], [], [], [], {}
        discarded = np.zeros(self.n, dtype=bool)
        for i, ref in enumerate(self._pending):
            try:
                if ref is None:
                    raise KeyError(i)
                obs, reward, term, trunc, info, final = self.ray.get(ref)
            except (RayActorError, KeyError):     # the worker died: a new one, a fresh episode, nothing learned
                if i not in self._fresh:
                    self._replace(i)
                obs, info = self._fresh.pop(i)
                reward, term, trunc, final = 0.0, False, False, None
                discarded[i] = True
            if final is not None:
                infos = self._merge(infos, final, i)
            infos = self._merge(infos, info, i)
            observations.append(obs)
            rewards.append(reward)
            terminated.append(term)
            truncated.append(trunc)
        infos["discarded"] = discarded
        return (np.stack(observations), np.array(rewards, dtype=float), np.array(terminated, dtype=bool),
                np.array(truncated, dtype=bool), infos)

    def get_states(self) -> list[dict]:
        from ray.exceptions import RayActorError

        states = []
        for i in range(self.n):
            try:
                states.append(self.ray.get(self.actors[i].get_state.remote()))
            except RayActorError:                 # died since its last step: replaced, saved on its fresh episode
                self._replace(i)
                states.append(self.ray.get(self.actors[i].get_state.remote()))
        return states

    def set_states(self, states: list[dict]) -> None:
        self.ray.get([actor.set_own_state.remote(state) for actor, state in zip(self.actors, states, strict=True)])

    def kill_worker(self, i: int) -> None:
        """End worker i's actor (for the failure test): its next step comes back as a discarded episode."""
        self.ray.kill(self.actors[i], no_restart=True)

    def close(self) -> None:
        for actor in self.actors:
            try:
                self.ray.get(actor.close.remote())
            except Exception:  # noqa: BLE001 - a dead actor has nothing left to close
                pass
            self.ray.kill(actor)


_ENV_ACTOR = None


def _env_actor(ray: Any) -> Any:  # noqa: ANN401 - a Ray actor class
    """The actor class (defined once Ray is imported)."""
    global _ENV_ACTOR
    if _ENV_ACTOR is None:
        @ray.remote(num_cpus=1, max_restarts=0)
        class EnvActor:
            """One rollout worker: a HexapodEnv on the shipped FMUs, stepped with same-step autoreset."""

            def __init__(self, system: System, fmus: dict[str, Any], worker: int) -> None:  # noqa: ANN401
                from learning.env import HexapodEnv

                self.env = HexapodEnv(materialize(system, _fetch(ray, fmus)), ignore_interrupts=True,
                                      worker=worker)

            def reset(self, seed: int | None) -> tuple[np.ndarray, dict]:
                return self.env.reset(seed=seed)

            def step(self, action: np.ndarray) -> tuple:
                obs, reward, terminated, truncated, info = self.env.step(action)
                final = None
                if terminated or truncated:
                    final = {"final_obs": obs, "final_info": info}
                    obs, info = self.env.reset()
                return obs, reward, terminated, truncated, info, final

            def get_state(self) -> dict:
                return self.env.get_state()

            def set_own_state(self, state: dict) -> None:
                self.env.set_state(state)

            def close(self) -> None:
                self.env.close()

        _ENV_ACTOR = EnvActor
    return _ENV_ACTOR
