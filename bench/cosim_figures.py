"""Benchmark groups of the co-simulation: real-time factors (with and without a log, at 2 ms physics, at each
contact law's converged default, over an hour), the master's overhead, the episode reset."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from bench.figures import Figure, difference_figure, interleaved, tripod_system


def cosim_figures(duration_s: float, repeats: int) -> list[Figure]:
    """Real-time factor of the whole co-simulation, without and with logging; the logging cost per logged point."""
    import tempfile

    from cosim.run import run_scenario

    system = tripod_system()
    with tempfile.TemporaryDirectory() as tmp:
        counter = iter(range(10**6))

        def run(logged: bool) -> float:
            return run_scenario(system, duration_s, Path(tmp) / f"bench-{next(counter)}.mcap", log=logged).wall_s

        plain, logged = interleaved(repeats, lambda: run(False), lambda: run(True))
    steps = round(duration_s / system.scenario.experiment.step_s)
    logged_points = steps // system.scenario.logging.decimation + 1
    per_point = [(b - a) / logged_points * 1e6 for a, b in zip(plain, logged, strict=True)]
    return [
        Figure("co-simulation real-time factor, no log", duration_s / statistics.median(plain), 100.0, "target 100",
               "x", "ratio >= 1"),
        Figure("co-simulation real-time factor, default logging", duration_s / statistics.median(logged), 50.0,
               "target 50", "x", "ratio >= 1"),
        difference_figure("MCAP logging per logged point (50 Hz)", per_point,
                          [w / steps * 1e6 for w in plain], "a whole unlogged communication step", "us"),
    ]


def live_figures(duration_s: float, repeats: int) -> list[Figure]:
    """A run served live (`--live`, no client connected) against the same run without the server, no log."""
    from cosim.live import LiveView
    from cosim.run import run_scenario

    system = tripod_system()
    with LiveView(system, port=0) as live:
        served, plain = interleaved(max(repeats, 5), lambda: run_scenario(system, duration_s, log=False,
                                                                          live=live).wall_s,
                                    lambda: run_scenario(system, duration_s, log=False).wall_s)
    return [Figure("co-simulation real-time factor, no log, --live with no client connected",
                   duration_s / statistics.median(served), duration_s / statistics.median(plain),
                   "the same run without --live", "x", "ratio >= 0.9")]


def long_run_figures() -> list[Figure]:
    """A 3600 s run against a 60 s one, no log: the real-time factor (the metrics are computed as the run goes)."""
    from cosim.run import run_scenario

    system = tripod_system()
    short = run_scenario(system, 60.0, log=False)
    long = run_scenario(system, 3600.0, log=False)
    short_again = run_scenario(system, 60.0, log=False)
    short_rtf = statistics.mean([short.real_time_factor, short_again.real_time_factor])
    return [Figure("real-time factor of a 3600 s run, no log", long.real_time_factor, short_rtf,
                   "60 s runs before and after", "x", "ratio >= 0.95")]


def _replay_inputs(master: object, steps: int) -> list[object]:
    """The robot's q_ref input in each of the next `steps` steps of a walking run, as ctypes buffers (the
    master then goes back to where it was)."""
    state = master.save_state()
    robot = master.instances["robot"]
    inputs = []
    for _ in range(steps):
        master.step()
        buffer = robot.get_buffer("q_ref")      # the input the robot stepped with (Gauss-Seidel: the CPG's new q_ref)
        inputs.append((type(buffer))(*buffer))
    master.restore_state(state)
    return inputs


def overhead_figures(repeats: int) -> list[Figure]:
    """The master's share of a communication step: master steps against the same FMUs stepped directly with
    the inputs of the same walk replayed (the same contacts, the same work inside the FMUs); and the whole
    co-simulation (`run_scenario`, no log) per step against the same doStep calls."""
    from cosim.master import Master
    from cosim.run import run_scenario

    system = tripod_system()
    steps = 1000                             # 10 s: a measure of 0.2 s, long against the host's spells
    with Master(system) as master:           # the first 10 s of the walk, as run_scenario steps them below
        start_state = master.save_state()
        replay = _replay_inputs(master, steps)
        cpg, robot = master.instances["cpg"], master.instances["robot"]

        def master_steps() -> float:
            master.restore_state(start_state)
            start = time.perf_counter()
            for _ in range(steps):
                master.step()
            return (time.perf_counter() - start) / steps

        setters = [robot.setter("q_ref", q_ref) for q_ref in replay]     # prepared as the master prepares its own

        def fmu_steps() -> float:
            master.restore_state(start_state)
            t0, h = master.time_s, master.step_s
            start = time.perf_counter()
            for n, set_q_ref in enumerate(setters, start=1):
                robot.call(set_q_ref)
                cpg.do_step_to(t0 + n * h, False)
                robot.do_step_to(t0 + n * h, False)
            return (time.perf_counter() - start) / steps

        def cosim_steps() -> float:          # the whole co-simulation as `hexapod run --no-log` steps it
            return run_scenario(system, steps * master.step_s, log=False).wall_s / steps

        whole, physics, cosim = interleaved(max(repeats, 5) * 2, master_steps, fmu_steps, cosim_steps)
    overhead = [(a - b) * 1e6 for a, b in zip(whole, physics, strict=True)]
    h = system.scenario.experiment.step_s
    return [
        difference_figure("master + exchange overhead per 10 ms step", overhead, [w * 1e6 for w in whole],
                          "the whole master step", "us", "ratio <= 0.2"),
        Figure("co-simulation step, no log (run_scenario: master, sampling, metrics) against its FMUs' doStep calls",
               statistics.median(cosim) * 1e6, statistics.median(physics) * 1e6,
               "the same FMUs stepped directly with the same inputs", "us", "ratio <= 1.15"),
        Figure("real-time factor the FMUs' doStep calls alone allow (1 ms physics)", h / statistics.median(physics),
               100.0, "target 100", "x", "ratio >= 1"),
    ]


def coarse_physics_figure(duration_s: float, repeats: int) -> list[Figure]:
    """The co-simulation with a 2 ms physics sub-step against the default 1 ms, interleaved."""
    from cosim.run import run_scenario

    fine = tripod_system()
    coarse = tripod_system({"components.robot.parameters.sub_step": 0.002})
    fine_walls, coarse_walls = interleaved(repeats, lambda: run_scenario(fine, duration_s, log=False).wall_s,
                                           lambda: run_scenario(coarse, duration_s, log=False).wall_s)
    return [Figure("co-simulation real-time factor, no log, 2 ms physics", duration_s / statistics.median(coarse_walls),
                   duration_s / statistics.median(fine_walls), "the same at 1 ms physics", "x")]


def converged_default_figures(duration_s: float, repeats: int) -> list[Figure]:
    """The real-time factor at each contact law's converged default sub-step (terrain.CONVERGED_SUB_STEP_S, set
    by the terrain preset): the tripod on RFT sand (0.5 ms) against the tripod on the flat floor (1 ms)."""
    from cosim.run import run_scenario

    flat = tripod_system()
    sand = tripod_system({"components.robot.terrain": "soft_sand"})
    flat_walls, sand_walls = interleaved(repeats, lambda: run_scenario(flat, duration_s, log=False).wall_s,
                                         lambda: run_scenario(sand, duration_s, log=False).wall_s)
    return [Figure("co-simulation real-time factor, no log, RFT sand at its default 0.5 ms",
                   duration_s / statistics.median(sand_walls), duration_s / statistics.median(flat_walls),
                   "the flat floor at its default 1 ms", "x")]


def reset_figures(repeats: int) -> list[Figure]:
    """Episode reset: restore a saved system state, vs Master.reset() (what a user would call otherwise)."""
    from cosim.master import Master

    system = tripod_system()
    n = 50
    with Master(system) as master:
        state = master.save_state()

        def restore() -> float:
            master.advance(master.time_s + 0.1)
            start = time.perf_counter()
            for _ in range(n):
                master.restore_state(state)
            return (time.perf_counter() - start) / n

        def reset() -> float:
            master.advance(master.time_s + 0.1)
            start = time.perf_counter()
            for _ in range(n):
                master.reset()
            return (time.perf_counter() - start) / n

        restore_s, reset_s = interleaved(repeats * 3, restore, reset)

    def reinstantiate() -> float:
        start = time.perf_counter()
        with Master(system):
            pass
        return time.perf_counter() - start

    rebuild_s = statistics.median(reinstantiate() for _ in range(repeats))
    return [Figure("episode reset: restore saved system state", statistics.median(restore_s) * 1e6,
                   statistics.median(reset_s) * 1e6, "Master.reset(): fmi3Reset + initialization", "us",
                   "ratio <= 1"),
            Figure("episode reset: Master.reset()", statistics.median(reset_s) * 1e6, rebuild_s * 1e6,
                   "re-instantiating the FMUs (unzip, dlopen, URDF)", "us")]

