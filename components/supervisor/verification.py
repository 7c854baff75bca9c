"""`hexapod verify supervisor`: the FMU against criterion.py on a synthetic run, hysteresis and dwell (it never
chatters), the incline and stall rules, the heading hold's sign, and parameters it refuses."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from components.fmi3.importer import FmuInstance
from components.supervisor.criterion import (
    CLIMB,
    EASY,
    EXPECTED,
    FALLBACK,
    INCLINE,
    MAX_CRAB_RAD,
    PERFORMANCE,
    SLOW,
    SupervisorParameters,
    SupervisorState,
    expected_velocity,
    step,
)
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


def incline_parameters() -> SupervisorParameters:
    """The defaults with the incline criterion (the rule these synthetic checks were written for)."""
    return SupervisorParameters(criterion=INCLINE)


def reference_run(inputs: np.ndarray, params: SupervisorParameters) -> np.ndarray:
    """(n, 6): gait, steer, mode, filtered velocity, filtered pitch, cross track after each step (criterion.py);
    `inputs` (n, 4) velocity, roll, pitch, yaw, or (n, 7) with the position x, y, z after them."""
    state, rows = SupervisorState(), []
    for n, row in enumerate(inputs, start=1):
        dt = n * DT_S - (n - 1) * DT_S              # the step the FMU is given (do_step_to's difference)
        position = (float(row[4]), float(row[5]), float(row[6])) if len(row) > 4 else (0.0, 0.0, 0.0)
        out = step(state, params, float(row[0]), (float(row[1]), float(row[2]), float(row[3])), dt, position)
        rows.append((out.gait, out.steer, out.mode, state.filtered_velocity, state.filtered_pitch,
                     state.cross_track_m))
    return np.array(rows)


def fmu_run(fmu_path: Path, inputs: np.ndarray, start: dict | None = None) -> np.ndarray:
    """reference_run's rows, from the FMU."""
    with FmuInstance(fmu_path, "supervisor_check") as fmu:
        fmu.initialize(0.0, start or {})
        rows = []
        for n, row in enumerate(inputs, start=1):
            fmu.set("velocity", float(row[0]))
            fmu.set("rpy", np.array(row[1:4]))
            if len(row) > 4:
                fmu.set("position", np.array(row[4:7]))
            fmu.do_step_to(n * DT_S)
            rows.append((fmu.get("gait"), fmu.get("steer"), fmu.get("mode"), fmu.get("filtered_velocity"),
                         fmu.get("filtered_pitch"), fmu.get("cross_track")))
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
        heading_target_rad=0.21, steer_gain_per_rad=0.83, steer_integral_gain_per_rad_s=0.37, steer_limit=0.29,
        criterion=INCLINE)


#: A table for the performance criterion's branch run, no two entries equal (m/s; tripod, quadruped, wave, mirror
#: quadruped at -25, -11, 1, 13, 27 deg): the tripod best on the level, the wave best uphill beyond the margin, the
#: quadruped best downhill, the mirror quadruped best beyond -25 deg, the quadruped never chosen beyond 27 deg (0
#: there).
DISTINCT_TABLE = (0.061, 0.083, 0.087, 0.035, 0.012,
                  0.079, 0.096, 0.052, 0.029, 0.0,
                  0.047, 0.051, 0.054, 0.044, 0.021,
                  0.089, 0.071, 0.058, 0.026, 0.015)


def performance_distinct_parameters(seed: int = 5) -> SupervisorParameters:
    """The performance criterion with parameters no two of which are equal (time constants, dwells, the grid and
    the table), in the ranges model.c takes."""
    rng = np.random.default_rng(seed)
    times = rng.permutation(np.array([0.8, 1.4, 2.3, 3.1, 4.3]))       # 3 time constants, slow_dwell, min_dwell
    return SupervisorParameters(
        velocity_time_constant_s=float(times[0]), pitch_time_constant_s=float(times[1]),
        yaw_time_constant_s=float(times[2]), slow_dwell_s=float(times[3]), min_dwell_s=float(times[4]),
        slow_retry_s=13.7, heading_target_rad=0.21, steer_gain_per_rad=0.83, steer_integral_gain_per_rad_s=0.37,
        steer_limit=0.29, criterion=PERFORMANCE,
        incline_grid_rad=tuple(math.radians(d) for d in (-25.0, -11.0, 1.0, 13.0, 27.0)),
        expected_velocity_m_per_s=DISTINCT_TABLE, stall_fraction=0.31, switch_margin=0.07, retry_distance_m=0.53,
        line_follow=True, line_offset_m=-0.13, line_lookahead_m=0.41, line_integral_gain_per_s=0.23)


def performance_branch_inputs(seed: int = 12) -> np.ndarray:
    """(n, 7) inputs that take every branch of the performance criterion, in order: level walking (the tripod);
    uphill 12 deg (the wave by the table); a stall there (the wave marked, the next best takes over); sliding back
    (the mark's distance counts forward walking only); walking on until the mark runs out (the wave again: the
    retry); downhill 10 deg (the quadruped); level; 30 deg uphill,
    beyond the grid's end (clamped; the quadruped's 0 there: never chosen) with a stall (all but one gait marked
    in turn); level; 31 deg downhill, beyond the grid's other end (the mirror quadruped); level; with the branch
    run's yaw (past +-180
    deg, held off its target) and a path crabbing 25 deg to the left of the line."""
    rng = np.random.default_rng(seed)
    segments = [  # (seconds, velocity m/s, pitch deg: uphill is negative)
        (12, 0.085, -0.5), (20, 0.05, -12.0), (14, 0.002, -12.0), (5, -0.03, -12.0), (25, 0.05, -12.0),
        (20, 0.08, 10.0),
        (15, 0.085, -0.5), (30, 0.002, -30.0), (20, 0.085, -0.5), (12, 0.07, 31.0), (21, 0.085, 0.3)]
    velocity = np.concatenate([np.full(int(t / DT_S), v) for t, v, _ in segments])
    pitch = np.concatenate([np.full(int(t / DT_S), math.radians(d)) for t, _, d in segments])
    t = np.arange(velocity.size) * DT_S
    yaw = np.where(t < 60, 0.12 * t, np.where(t < 140, 1.0, -1.0))
    yaw = np.arctan2(np.sin(yaw), np.cos(yaw)) + math.radians(0.5) * rng.normal(size=t.size)
    noise = math.radians(0.3) * rng.normal(size=t.size)
    x = np.cumsum(velocity) * DT_S
    y = 0.3 + np.cumsum(velocity * math.tan(math.radians(25.0))) * DT_S     # crabbing 25 deg to the left
    return np.column_stack([velocity + 0.002 * rng.normal(size=t.size), np.zeros_like(t), pitch + noise, yaw,
                            x, y, np.zeros_like(t)])


def performance_visited(inputs: np.ndarray, rows: np.ndarray, p: SupervisorParameters) -> dict[str, bool]:
    """Which of the performance criterion's branches a run took (from criterion.py's rows)."""
    gait, mode = rows[:, 0].astype(int), rows[:, 2].astype(int)
    incline = -np.degrees(rows[:, 4])
    changes = np.flatnonzero(np.diff(gait) != 0)
    clamped, endings = _state_facts(inputs, p)
    by_table = [k for k in changes if mode[k] != FALLBACK and mode[k + 1] != FALLBACK
                and expected_velocity(p, int(gait[k + 1]), math.radians(incline[k + 1]))
                > (1 + p.switch_margin) * expected_velocity(p, int(gait[k]), math.radians(incline[k + 1]))]
    fallbacks = np.flatnonzero(np.diff((mode == FALLBACK).astype(int)) == 1)
    return {"a change by the table": bool(by_table),
            "a stall on a slope marks the gait": bool(fallbacks.size) and bool(abs(incline[fallbacks[0]]) > 5.0),
            "the mark runs out (the retry)": bool(np.any(np.diff((mode == FALLBACK).astype(int)) == -1)),
            "by the table: the tripod level, the wave uphill, the quadruped downhill, the mirror quadruped steeply "
            "downhill": all(
                bool(((gait == g) & (mode != FALLBACK) & where).any())
                for g, where in ((0, np.abs(incline) < 2.0), (2, incline > 5.0), (1, (incline < -5.0) &
                                                                                 (incline > -20.0)),
                                 (3, incline < -25.0))),
            "beyond the grid (clamped), the gait of 0 never chosen": bool(
                (incline > 27.0).any() and not (gait[incline > 27.0] == 1).any()),
            "below the grid (clamped)": bool((incline < -25.0).any()),
            "steer at its limit": bool(np.isclose(np.abs(rows[:, 1]), p.steer_limit).any()),
            "the line follower's crab estimate at its clamp": bool((np.abs(rows[:, 5]) > 0).all() and clamped),
            "marks run out by distance and by time": endings == {"distance", "time"}}


def _state_facts(inputs: np.ndarray, p: SupervisorParameters) -> tuple[bool, set[str]]:
    """From criterion.py's state on `inputs`, in one pass: whether the line follower's crab-angle estimate reaches
    MAX_CRAB_RAD, and how the marks ran out ("distance": retry_distance walked first, or "time")."""
    state, clamped, endings = SupervisorState(), False, set()
    for row in inputs:
        before = list(state.failed_s)
        step(state, p, float(row[0]), (float(row[1]), float(row[2]), float(row[3])), DT_S,
             (float(row[4]), float(row[5]), float(row[6])))
        clamped = clamped or abs(state.crab_rad) >= MAX_CRAB_RAD
        for g in range(len(before)):
            if before[g] > 0.0 and state.failed_s[g] == 0.0:
                endings.add("distance" if state.failed_m[g] == 0.0 else "time")
    return clamped, endings


def fmu_start(p: SupervisorParameters) -> dict[str, object]:
    """The FMU's start values for `p` (variable names as in fmu.py)."""
    return {"criterion": p.criterion, "incline_grid": np.array(p.incline_grid_rad),
            "expected_velocity": np.array(p.expected_velocity_m_per_s), "stall_fraction": p.stall_fraction,
            "switch_margin": p.switch_margin, "retry_distance": p.retry_distance_m, "line_follow": p.line_follow,
            "line_offset": p.line_offset_m,
            "line_lookahead": p.line_lookahead_m, "line_integral_gain": p.line_integral_gain_per_s,
            "velocity_time_constant": p.velocity_time_constant_s,
            "pitch_time_constant": p.pitch_time_constant_s,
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


def _branch_check(fmu_path: Path, title: str, inputs: np.ndarray, p: SupervisorParameters,
                  visited: Callable[[np.ndarray, np.ndarray, SupervisorParameters], dict[str, bool]]) -> Check:
    """The FMU against criterion.py on `inputs` with `p`, and every branch `visited` names taken."""
    ours, reference = fmu_run(fmu_path, inputs, fmu_start(p)), reference_run(inputs, p)
    worst = float(np.abs(ours - reference).max())
    branches = visited(inputs, reference, p)
    return Check(title, f"{worst:.1e}; branches: " + ", ".join(k for k, v in branches.items() if v),
                 "<= 1e-12, every branch", "the same criterion written twice; a branch reading the wrong parameter "
                 "or taking the wrong way differs", worst <= 1e-12 and all(branches.values()),
                 {"max": worst, **{k: int(v) for k, v in branches.items()}})


def check_branches(fmu_path: Path) -> Iterator[Check]:
    yield _branch_check(fmu_path, "FMU vs criterion.py with distinct parameters on a run through every branch "
                        "(gait, steer, mode, filters)", branch_inputs(), distinct_parameters(), visited_branches)
    yield _branch_check(fmu_path, "performance criterion: FMU vs criterion.py with distinct parameters and table on "
                        "a run through every branch", performance_branch_inputs(), performance_distinct_parameters(),
                        performance_visited)


def check_initial_gait(fmu_path: Path) -> Iterator[Check]:
    """Before any step: the performance criterion starts on the table's best gait on the level (the first of a
    tie), in mode 3 (tables where that is the wave, and a quadruped-wave tie)."""
    seen = []
    for table, expected in (((0.05,) * 5 + (0.06,) * 5 + (0.07,) * 5 + (0.065,) * 5, 2),
                            ((0.05,) * 5 + (0.07,) * 10 + (0.06,) * 5, 1)):
        with FmuInstance(fmu_path, "supervisor_initial") as fmu:
            fmu.initialize(0.0, {"expected_velocity": np.array(table)})
            seen.append((int(fmu.get("gait")), int(fmu.get("mode"))))
        reference = SupervisorParameters(expected_velocity_m_per_s=table)
        rows = reference_run(np.zeros((1, 4)), reference)
        seen.append((int(rows[0, 0]), int(rows[0, 2])))
        seen.append((expected, EXPECTED))
    yield Check("performance criterion's start: the table's best on the level, the first of a tie, mode 3 (FMU at "
                "initialisation, criterion.py after one step, expected)", str(seen), "all three equal per table",
                "criterion.best_gait", seen[0] == seen[1] == seen[2] and seen[3] == seen[4] == seen[5], {})


def check_against_reference(fmu_path: Path) -> Iterator[Check]:
    inputs = synthetic_inputs()
    ours, reference = fmu_run(fmu_path, inputs), reference_run(inputs, SupervisorParameters())
    worst = float(np.abs(ours - reference).max())
    yield Check("FMU vs criterion.py at the defaults (the performance criterion), 120 s synthetic walk",
                f"{worst:.1e}", "<= 1e-12", "the same criterion written twice", worst <= 1e-12, {"max": worst})
    p = incline_parameters()
    ours, reference = fmu_run(fmu_path, inputs, fmu_start(p)), reference_run(inputs, p)
    worst = float(np.abs(ours - reference).max())
    yield Check("FMU vs criterion.py, incline criterion, 120 s synthetic walk (gait, steer, mode, filters)",
                f"{worst:.1e}", "<= 1e-12", "the same criterion written twice", worst <= 1e-12, {"max": worst})


def _switch_times(gaits: np.ndarray) -> np.ndarray:
    return (np.flatnonzero(np.diff(gaits) != 0) + 1) * DT_S


def check_rules(fmu_path: Path) -> Iterator[Check]:
    inputs = synthetic_inputs()
    rows = fmu_run(fmu_path, inputs, fmu_start(incline_parameters()))
    t = np.arange(1, len(rows) + 1) * DT_S
    mode = rows[:, 2].astype(int)
    switches = _switch_times(rows[:, 0])
    expected = {"climb on the ramp": bool((mode[(t > 30) & (t < 45)] == CLIMB).all()),
                "easy after it": bool((mode[(t > 55) & (t < 70)] == EASY).all()),
                "slow in the stall": bool((mode[(t > 80) & (t < 90)] == SLOW).any()),
                "easy again after slow_retry": bool(mode[-1] == EASY)}
    yield Check("incline criterion's rules on the synthetic walk: incline -> climbing gait, level -> easy, "
                "stall -> slow, retry",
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
    defaults = SupervisorParameters()
    grid = np.array(defaults.incline_grid_rad)
    table = np.array(defaults.expected_velocity_m_per_s)
    table[4] = -0.01
    not_finite = np.array(defaults.expected_velocity_m_per_s)
    not_finite[7] = math.nan
    for start in ({"climb_pitch_off": 0.2, "climb_pitch_on": 0.1}, {"velocity_time_constant": 0.0},
                  {"steer_limit": 0.8}, {"criterion": 2}, {"incline_grid": grid[[0, 2, 1, 3, 4]]},
                  {"expected_velocity": table}, {"expected_velocity": not_finite}, {"stall_fraction": 1.0},
                  {"line_lookahead": 0.0}, {"retry_distance": 0.0}):
        try:
            fmu_run(fmu_path, synthetic_inputs(0.05), start)
            refused.append(False)
        except Exception:  # noqa: BLE001 - any refusal counts (an FMU error)
            refused.append(True)
    yield Check("refuses inverted hysteresis, a zero time constant, |steer_limit| > 0.5, criterion 2, a grid that "
                "does not increase, a negative or NaN expected velocity, stall_fraction 1, a zero look-ahead or "
                "retry distance",
                f"{sum(refused)} of {len(refused)}",
                f"{len(refused)} of {len(refused)}", "check_parameters in model.c", all(refused), {})


def all_checks(fmu_path: Path, progress: Callable[[str], None] | None = None, **_: object) -> list[Check]:
    groups: list[CheckGroup] = [
        ("reference", lambda: check_against_reference(fmu_path)),
        ("branches", lambda: check_branches(fmu_path)),
        ("initial gait", lambda: check_initial_gait(fmu_path)),
        ("rules", lambda: check_rules(fmu_path)),
        ("refusals", lambda: check_refusals(fmu_path)),
    ]
    return run_groups(groups, progress)
