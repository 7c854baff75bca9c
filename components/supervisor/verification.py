"""`hexapod verify supervisor`: the FMU against criterion.py on a synthetic run, hysteresis and dwell (it never
chatters), the incline and stall rules, the heading hold's sign, and parameters it refuses."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from components.fmi3.importer import FmuInstance
from components.supervisor.criterion import CLIMB, EASY, SLOW, SupervisorParameters, SupervisorState, step
from components.verification import Check, CheckGroup, run_groups

DT_S = 0.01


def synthetic_inputs(duration_s: float = 120.0, seed: int = 3) -> np.ndarray:
    """(n, 4): velocity (m/s), roll, pitch, yaw (rad) of a walk: level at 8 cm/s, a 10 deg ramp up (20-45 s) at
    3 cm/s, level, a stall (70-90 s), level, the pitch hovering at the 5 deg threshold (95-110 s); pitch noise
    of the stride (0.7 deg) and 0.3 deg of random noise throughout, a yaw drift of -1.2 deg/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, DT_S)
    ramp = (t > 20) & (t < 45)
    velocity = np.where(ramp, 0.03, 0.08)
    velocity = np.where((t > 70) & (t < 90), 0.005, velocity) + 0.01 * np.sin(2 * math.pi * t / 2.0)
    hover = (t > 95) & (t < 110)                     # the pitch hovering at the threshold, stride noise on it
    level = np.where(hover, -math.radians(5.0), -math.radians(1.2))
    pitch = np.where(ramp, -math.radians(10), level) + math.radians(0.7) * np.sin(
        2 * math.pi * t / 1.0) + math.radians(0.3) * rng.normal(size=t.size)
    yaw = -math.radians(1.2) * t
    return np.column_stack([velocity, np.zeros_like(t), pitch, yaw])


def reference_run(inputs: np.ndarray, params: SupervisorParameters) -> np.ndarray:
    """(n, 5): gait, steer, mode, filtered velocity, filtered pitch after each step (criterion.py)."""
    state, rows = SupervisorState(), []
    for n, (velocity, roll, pitch, yaw) in enumerate(inputs, start=1):
        dt = n * DT_S - (n - 1) * DT_S              # the step the FMU is given (do_step_to's difference)
        out = step(state, params, float(velocity), (float(roll), float(pitch), float(yaw)), dt)
        rows.append((out.gait, out.steer, out.mode, state.filtered_velocity, state.filtered_pitch))
    return np.array(rows)


def fmu_run(fmu_path: Path, inputs: np.ndarray, start: dict | None = None) -> np.ndarray:
    with FmuInstance(fmu_path, "supervisor_check") as fmu:
        fmu.initialize(0.0, start or {})
        rows = []
        for n, (velocity, roll, pitch, yaw) in enumerate(inputs, start=1):
            fmu.set("velocity", float(velocity))
            fmu.set("rpy", np.array([roll, pitch, yaw]))
            fmu.do_step_to(n * DT_S)
            rows.append((fmu.get("gait"), fmu.get("steer"), fmu.get("mode"), fmu.get("filtered_velocity"),
                         fmu.get("filtered_pitch")))
    return np.array(rows, dtype=float)


def branch_inputs(seed: int = 11) -> np.ndarray:
    """(n, 4) inputs that take every branch of the criterion (stroke-and-gaits issue, item 5), in order: level
    walking; a ramp up (pitch -9 deg) on which the robot stalls; level; a ramp down (+9 deg); level; a stall on
    a 3.5 deg incline (between the thresholds: EASY, and the stall rule gated off there); a stall on level ground
    long enough for SLOW and its retry; and through all of it a yaw that turns past +-180 deg and then holds at
    1 rad (0.79 rad off the target) for 80 s (the integral against its anti-windup clamp) before swinging to -1."""
    rng = np.random.default_rng(seed)
    segments = [  # (seconds, velocity m/s, pitch deg)
        (10, 0.08, -1.0), (25, 0.03, -9.0), (12, 0.003, -9.0), (15, 0.08, -1.0), (20, 0.06, 9.0), (15, 0.08, 0.5),
        (20, 0.004, -3.5), (45, 0.005, 0.0), (20, 0.08, -0.5)]
    velocity = np.concatenate([np.full(int(t / DT_S), v) for t, v, _ in segments])
    pitch = np.concatenate([np.full(int(t / DT_S), math.radians(d)) for t, _, d in segments])
    t = np.arange(velocity.size) * DT_S
    yaw = np.where(t < 60, 0.12 * t, np.where(t < 140, 1.0, -1.0))          # 7.2 rad by 60 s: one wrap
    yaw = np.arctan2(np.sin(yaw), np.cos(yaw)) + math.radians(0.5) * rng.normal(size=t.size)
    noise = math.radians(0.3) * rng.normal(size=t.size)
    return np.column_stack([velocity + 0.002 * rng.normal(size=t.size), np.zeros_like(t), pitch + noise, yaw])


def distinct_parameters(seed: int = 4) -> SupervisorParameters:
    """Parameters no two of which are equal (a branch that reads the wrong one shows), in the ranges model.c
    takes: three different gaits for the three modes, time constants and dwells all distinct."""
    rng = np.random.default_rng(seed)
    times = rng.permutation(np.array([0.7, 1.3, 2.1, 3.3, 4.7, 6.1]))       # 3 time constants, slow_dwell, min_dwell
    gaits = rng.permutation(3)
    return SupervisorParameters(
        velocity_time_constant_s=float(times[0]), pitch_time_constant_s=float(times[1]),
        yaw_time_constant_s=float(times[2]), slow_dwell_s=float(times[3]), min_dwell_s=float(times[4]),
        slow_retry_s=13.7, climb_pitch_on_rad=math.radians(5.3), climb_pitch_off_rad=math.radians(2.2),
        slow_velocity_m_per_s=0.017, easy_gait=int(gaits[0]), climb_gait=int(gaits[1]), slow_gait=int(gaits[2]),
        heading_target_rad=0.21, steer_gain_per_rad=0.83, steer_integral_gain_per_rad_s=0.37, steer_limit=0.29)


def fmu_start(p: SupervisorParameters) -> dict[str, object]:
    """The FMU's start values for `p` (variable names as in fmu.py)."""
    return {"velocity_time_constant": p.velocity_time_constant_s, "pitch_time_constant": p.pitch_time_constant_s,
            "yaw_time_constant": p.yaw_time_constant_s, "climb_pitch_on": p.climb_pitch_on_rad,
            "climb_pitch_off": p.climb_pitch_off_rad, "slow_velocity": p.slow_velocity_m_per_s,
            "slow_dwell": p.slow_dwell_s, "slow_retry": p.slow_retry_s, "min_dwell": p.min_dwell_s,
            "easy_gait": p.easy_gait, "climb_gait": p.climb_gait, "slow_gait": p.slow_gait,
            "heading_hold": p.heading_hold, "heading_target": p.heading_target_rad,
            "steer_gain": p.steer_gain_per_rad, "steer_integral_gain": p.steer_integral_gain_per_rad_s,
            "steer_limit": p.steer_limit}


def visited_branches(inputs: np.ndarray, rows: np.ndarray, p: SupervisorParameters) -> dict[str, bool]:
    """Which branches a run took: every mode change, the gated stall, the steer at its limit, the yaw wrap."""
    mode = rows[:, 2].astype(int)
    changes = {(int(a), int(b)) for a, b in zip(mode[:-1], mode[1:], strict=True) if a != b}
    t = np.arange(1, len(rows) + 1) * DT_S
    sloped_stall = (t > 100) & (t < 117)
    return {"easy -> climb": (EASY, CLIMB) in changes, "climb -> easy": (CLIMB, EASY) in changes,
            "easy -> slow": (EASY, SLOW) in changes, "slow -> easy (retry)": (SLOW, EASY) in changes,
            "the stall rule gated off on a 3.5 deg incline (today's rule)": bool((mode[sloped_stall] == EASY).all()),
            "climbing up and down": bool((mode[(t > 30) & (t < 45)] == CLIMB).all()
                                         and (mode[(t > 70) & (t < 80)] == CLIMB).all()),
            "steer at its limit": bool(np.isclose(np.abs(rows[:, 1]), p.steer_limit).any()),
            "yaw past +-180 deg": bool((np.abs(np.diff(inputs[:, 3])) > math.pi).any())}


def check_branches(fmu_path: Path) -> Iterator[Check]:
    inputs, p = branch_inputs(), distinct_parameters()
    ours, reference = fmu_run(fmu_path, inputs, fmu_start(p)), reference_run(inputs, p)
    worst = float(np.abs(ours - reference).max())
    branches = visited_branches(inputs, reference, p)
    yield Check("FMU vs criterion.py with distinct parameters on a run through every branch (gait, steer, mode, "
                "filters)", f"{worst:.1e}; branches: " + ", ".join(k for k, v in branches.items() if v),
                "<= 1e-12, every branch", "the same criterion written twice; a branch reading the wrong parameter "
                "or taking the wrong way differs", worst <= 1e-12 and all(branches.values()),
                {"max": worst, **{k: int(v) for k, v in branches.items()}})


def check_against_reference(fmu_path: Path) -> Iterator[Check]:
    inputs = synthetic_inputs()
    ours, reference = fmu_run(fmu_path, inputs), reference_run(inputs, SupervisorParameters())
    worst = float(np.abs(ours - reference).max())
    yield Check("FMU vs criterion.py, 120 s synthetic walk (gait, steer, mode, filtered velocity and pitch)",
                f"{worst:.1e}", "<= 1e-12", "the same criterion written twice", worst <= 1e-12, {"max": worst})


def _switch_times(gaits: np.ndarray) -> np.ndarray:
    return (np.flatnonzero(np.diff(gaits) != 0) + 1) * DT_S


def check_rules(fmu_path: Path) -> Iterator[Check]:
    inputs = synthetic_inputs()
    rows = fmu_run(fmu_path, inputs)
    t = np.arange(1, len(rows) + 1) * DT_S
    mode = rows[:, 2].astype(int)
    switches = _switch_times(rows[:, 0])
    expected = {"climb on the ramp": bool((mode[(t > 30) & (t < 45)] == CLIMB).all()),
                "easy after it": bool((mode[(t > 55) & (t < 70)] == EASY).all()),
                "slow in the stall": bool((mode[(t > 80) & (t < 90)] == SLOW).any()),
                "easy again after slow_retry": bool(mode[-1] == EASY)}
    yield Check("rules on the synthetic walk: incline -> climbing gait, level -> easy, stall -> slow, retry",
                ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in expected.items()),
                "all yes", "criterion.py (README 'Criterion')", all(expected.values()), expected)
    gaps = np.diff(switches)
    naive = int(np.count_nonzero(np.diff((np.abs(inputs[:, 2]) > math.radians(5)).astype(int)) != 0))
    yield Check("no chatter: gait changes and their shortest spacing (stride noise around the thresholds)",
                f"{len(switches)} changes, shortest gap {gaps.min() if len(gaps) else float('inf'):.2f} s "
                f"(a bare 5 deg threshold on the raw pitch would switch {naive} times)",
                f">= min_dwell = {SupervisorParameters().min_dwell_s:g} s", "hysteresis, low-pass, dwell",
                len(gaps) == 0 or gaps.min() >= SupervisorParameters().min_dwell_s - 1e-9,
                {"changes": len(switches), "naive_threshold_changes": naive})
    steer = rows[:, 1]
    yield Check("heading hold: a robot turning right (yaw falling) is steered left (steer > 0), within the limit",
                f"steer {steer[len(steer) // 2]:+.3f} at 60 s, largest {np.abs(steer).max():.3f}",
                f"> 0, <= {SupervisorParameters().steer_limit}", "the CPG's steer turns left when positive (measured)",
                bool(steer[len(steer) // 2] > 0 and np.abs(steer).max() <= SupervisorParameters().steer_limit + 1e-12),
                {})


def check_refusals(fmu_path: Path) -> Iterator[Check]:
    refused = []
    for start in ({"climb_pitch_off": 0.2, "climb_pitch_on": 0.1}, {"velocity_time_constant": 0.0},
                  {"steer_limit": 0.8}):
        try:
            fmu_run(fmu_path, synthetic_inputs(0.05), start)
            refused.append(False)
        except Exception:  # noqa: BLE001 - any refusal counts (an FMU error)
            refused.append(True)
    yield Check("refuses inverted hysteresis, a zero time constant, |steer_limit| > 0.5", f"{sum(refused)} of 3",
                "3 of 3", "check_parameters in model.c", all(refused), {})


def all_checks(fmu_path: Path, progress: Callable[[str], None] | None = None, **_: object) -> list[Check]:
    groups: list[CheckGroup] = [
        ("reference", lambda: check_against_reference(fmu_path)),
        ("branches", lambda: check_branches(fmu_path)),
        ("rules", lambda: check_rules(fmu_path)),
        ("refusals", lambda: check_refusals(fmu_path)),
    ]
    return run_groups(groups, progress)
