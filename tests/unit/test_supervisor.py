"""The gait supervisor (gait-transition issue): alone (inputs in, selector out, hysteresis and dwell), and in the
closed loop robot -> supervisor -> CPG -> robot on the hill course."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.supervisor.criterion import (
    CLIMB,
    EASY,
    EXPECTED,
    FALLBACK,
    INCLINE,
    INCLINE_GRID_DEG,
    SupervisorParameters,
    SupervisorState,
    expected_velocity,
    step,
)
from cosim.master import step_order
from cosim.scenario import load_scenario
from tests.helpers import ROOT

HILL = ROOT / "scenarios" / "hill_course_supervised.toml"


def test_an_incline_needs_the_dwell_and_the_hysteresis_to_switch():
    p = SupervisorParameters(criterion=INCLINE)
    state = SupervisorState()
    gaits = [step(state, p, 0.08, (0.0, -math.radians(8.0), 0.0), 0.01).gait for _ in range(300)]
    assert set(gaits) == {p.easy_gait}                        # 3 s < min_dwell: still the easy gait
    gaits = [step(state, p, 0.03, (0.0, -math.radians(8.0), 0.0), 0.01).gait for _ in range(200)]
    assert gaits[-1] == p.climb_gait and state.mode == CLIMB
    # back between the thresholds (3.5 deg): no return however long
    gaits = [step(state, p, 0.08, (0.0, -math.radians(3.5), 0.0), 0.01).gait for _ in range(2000)]
    assert set(gaits) == {p.climb_gait}
    gaits = [step(state, p, 0.08, (0.0, -math.radians(1.0), 0.0), 0.01).gait for _ in range(500)]
    assert gaits[-1] == p.easy_gait and state.mode == EASY


def test_the_loop_is_stepped_cpg_robot_supervisor():
    """Gauss-Seidel breaks the cycle at the first declared FMU: the CPG uses the supervisor's outputs of the
    previous communication point, the supervisor the robot's of this one (hill_course_supervised.toml)."""
    scenario = load_scenario(HILL)
    assert step_order([c.name for c in scenario.components], scenario.connections) == ["cpg", "robot", "supervisor"]


def test_the_heading_integral_stays_within_its_clamp_and_the_steer_recovers():
    """Anti-windup (an independent property, not the FMU's twin): held 0.79 rad off its heading for 80 s, the
    integral term never exceeds the steer limit, and once the error changes sign the steer changes sign within
    3 s (wound up, the integral of 80 s would hold it for tens of seconds)."""
    from components.supervisor.verification import DT_S, branch_inputs, distinct_parameters

    p, state = distinct_parameters(), SupervisorState()
    inputs = branch_inputs()
    t = np.arange(1, len(inputs) + 1) * DT_S
    steer = []
    for velocity, roll, pitch, yaw in inputs:
        steer.append(step(state, p, float(velocity), (float(roll), float(pitch), float(yaw)), DT_S).steer)
        assert abs(p.steer_integral_gain_per_rad_s * state.heading_integral) <= p.steer_limit + 1e-12
    steer = np.array(steer)
    held = (t > 100) & (t < 140)
    assert (steer[held] < 0).all()                           # yaw 1 rad left of the target: steer right
    flipped = np.flatnonzero((t > 140) & (steer > 0))
    assert flipped.size and t[flipped[0]] - 140 < 3.0


def _walk(state: SupervisorState, p: SupervisorParameters, seconds: float, velocity: float, incline_deg: float) -> list:
    """(gait, mode) after each 10 ms step of a walk at `velocity` (m/s) on `incline_deg` (uphill positive)."""
    return [(out.gait, out.mode) for out in (step(state, p, velocity, (0.0, -math.radians(incline_deg), 0.0), 0.01)
                                            for _ in range(round(seconds / 0.01)))]


def test_the_performance_criterion_keeps_a_gait_that_walks_as_its_table_says():
    """At the defaults (the joint mapping's table) the tripod is the best gait on the level, uphill to 14 deg and
    downhill to 28 deg (the quadruped's 6.87 cm/s there is within the 10 % margin of the tripod's 6.49): walking at
    60 % of its expectation, no change and no mark."""
    p, state = SupervisorParameters(), SupervisorState()
    for incline in (0.0, 14.0, 0.0, -28.0):
        speed = 0.6 * expected_velocity(p, 0, math.radians(incline))
        assert set(_walk(state, p, 20.0, speed, incline)) == {(0, EXPECTED)}


def test_a_stall_on_a_slope_hands_over_and_the_mark_runs_out():
    """Stalled 20 deg uphill (the incline rule's stall detector is gated off there), the tripod is marked once it
    has been min_dwell on its gait and below stall_fraction of its table for slow_dwell; on the same step the best
    unmarked gait by the table takes over (the wave: 3.2 cm/s expected against the quadruped's 2.1). Walking on,
    the mark runs out once the robot has advanced retry_distance (the integral of the filtered velocity), the wave
    stays while the tripod is within the margin (3.35 cm/s at 20 deg) and hands back on the level. A stall that
    does not move runs out with slow_retry."""
    p, state = SupervisorParameters(), SupervisorState()
    rows, walked = [], 0.0
    for _ in range(1000):                                   # 10 s stalled at 1 mm/s
        out = step(state, p, 0.001, (0.0, -math.radians(20.0), 0.0), 0.01)
        if out.mode == FALLBACK:                             # what the mark's distance counts
            walked += max(state.filtered_velocity, 0.0) * 0.01
        rows.append((out.gait, out.mode))
    changes = [(k + 1) * 0.01 for k in range(len(rows) - 1) if rows[k][0] != rows[k + 1][0]]
    assert rows[0] == (0, EXPECTED) and rows[-1][0] == 2
    first = changes[0]
    assert p.min_dwell_s + p.slow_dwell_s - 0.02 <= first <= p.min_dwell_s + p.slow_dwell_s + 0.02
    marked = next(k for k, row in enumerate(rows) if row[1] == FALLBACK)
    assert rows[marked - 1] == (0, EXPECTED) and rows[marked] == (2, FALLBACK)   # marked and handed over at once
    unmarked = None
    for k in range(round(30.0 / 0.01)):                     # the wave walks (3 cm/s): no stall of its own
        out = step(state, p, 0.03, (0.0, -math.radians(20.0), 0.0), 0.01)
        assert out.gait == 2                                 # at 20 deg the tripod is within the margin
        if unmarked is None and out.mode == EXPECTED:
            unmarked = (k, walked)
        walked += max(state.filtered_velocity, 0.0) * 0.01
    assert unmarked is not None and unmarked[0] * 0.01 < p.slow_retry_s - 5.0        # by distance, not time
    assert unmarked[1] == pytest.approx(p.retry_distance_m, abs=0.001)
    assert _walk(state, p, 10.0, 0.05, 0.0)[-1] == (0, EXPECTED)   # on the level the tripod is 42 % faster
    p, state = SupervisorParameters(), SupervisorState()
    rows = _walk(state, p, 40.0, 0.0, 20.0)                 # it does not move: every mark runs out with time
    first_mark = next(k for k, row in enumerate(rows) if row[1] == FALLBACK)
    gaits = [row[0] for row in rows]
    assert gaits[first_mark] == 2 and 0 in gaits[first_mark + round(p.slow_retry_s / 0.01) - 2:]


def test_a_mark_counts_forward_walking_only():
    """Sliding back while a gait is marked does not count towards retry_distance: the mark runs out once the
    robot has walked the distance forward (the filtered velocity's positive part), not earlier."""
    p, state = SupervisorParameters(), SupervisorState()
    _walk(state, p, 10.0, 0.001, 20.0)                      # stalled: the tripod marked, the wave walks
    assert state.mode == FALLBACK
    forward = 0.0
    for seconds, velocity in ((5.0, -0.03), (60.0, 0.03)):
        for _ in range(round(seconds / 0.01)):
            out = step(state, p, velocity, (0.0, -math.radians(20.0), 0.0), 0.01)
            if out.mode != FALLBACK:
                break
            forward += max(state.filtered_velocity, 0.0) * 0.01
        if out.mode != FALLBACK:
            break
    assert out.mode == EXPECTED and forward == pytest.approx(p.retry_distance_m, abs=0.002)


def test_the_switch_margin_decides():
    """A table where the quadruped is 5 % faster than the tripod at 14 deg and 15 % faster at 28 deg (margin 10 %):
    the tripod stays at 14 deg and hands over at 28 deg; the wave and the mirror quadruped (0 everywhere) are never
    chosen."""
    table = (0.05, 0.05, 0.08, 0.05, 0.05,
             0.0575, 0.0525, 0.04, 0.0525, 0.0575,
             0.0, 0.0, 0.0, 0.0, 0.0,
             0.0, 0.0, 0.0, 0.0, 0.0)
    assert INCLINE_GRID_DEG == (-28.0, -14.0, 0.0, 14.0, 28.0)
    p, state = SupervisorParameters(expected_velocity_m_per_s=table), SupervisorState()
    assert {g for g, _ in _walk(state, p, 30.0, 0.05, 14.0)} == {0}
    assert _walk(state, p, 30.0, 0.05, 28.0)[-1] == (1, EXPECTED)


def test_a_table_of_the_wrong_size_is_refused():
    with pytest.raises(ValueError, match="20 values"):
        SupervisorParameters(expected_velocity_m_per_s=(0.05,) * 15)


def test_the_default_table_is_the_committed_measurement():
    """criterion.py's defaults are bench/results/supervisor_expected_velocity.json's joint-mapping row (and its
    grid); the steep supervised scenario with the Cartesian mapping takes that file's other row (the bench)."""
    import json

    measured = json.loads((ROOT / "bench" / "results" / "supervisor_expected_velocity.json").read_text())
    assert tuple(measured["incline_grid_deg"]) == INCLINE_GRID_DEG
    assert SupervisorParameters().expected_velocity_m_per_s == tuple(
        measured["mappings"]["joint"]["expected_velocity_m_per_s"])


def _steep() -> dict:
    import json

    return json.loads((ROOT / "bench" / "results" / "steep_hill_course.json").read_text())


def _finish(runs: list[dict], label: str) -> float:
    time = next(r for r in runs if r["label"] == label)["finish_s"]
    return math.inf if time is None else time


def test_the_supervisor_readme_tables_are_the_committed_results():
    import json

    from bench import supervisor_comparison as bench
    from components import doc_blocks

    expected = json.loads(bench.EXPECTED_RESULT.read_text())
    hill = json.loads(bench.HILL_RESULT.read_text())
    for marker, content in (("expected", bench.expected_markdown(expected)), ("steep", bench.steep_markdown(_steep())),
                            ("hill", bench.markdown(hill["course"], hill["straight"])),
                            ("variants", bench.variants_markdown(_steep())),
                            ("substep", bench.substep_markdown(json.loads(bench.STEEP_SUBSTEP_RESULT.read_text()))),
                            ("line", bench.line_markdown(json.loads(bench.LINE_RESULT.read_text())))):
        block = doc_blocks.block(bench.README, bench.KIND, marker)
        assert block is not None and block.strip() == content.strip(), \
            f"supervisor README's {marker} block: run python -m bench.supervisor_comparison --tables"
    overview = doc_blocks.block(bench.TOP_README, bench.KIND, "overview")
    substep = json.loads(bench.STEEP_SUBSTEP_RESULT.read_text())
    assert overview is not None and overview.strip() == bench.overview_markdown(_steep(), hill, substep).strip(), \
        "README.md's supervisor overview: run python -m bench.supervisor_comparison --tables"


def test_the_steep_course_reading_holds():
    """The supervisor README's reading of the steep course: with either mapping the performance criterion finishes
    before every gait alone, at every stall timing tried and before the incline criterion; the quadruped alone
    (and, with the Cartesian mapping, the wave alone and the incline criterion) never get up the 28 deg ramp, the
    joint mirror quadruped alone gets up it and hangs on the crest; with the joint mapping the supervisor is the
    tripod up to the plateau and takes the mirror quadruped over the crest, with the Cartesian mapping it takes
    the mirror quadruped up the 28 deg ramp (faster there than the tripod) and the quadruped over the crest; the
    joint mirror quadruped alone crawls onto the 14 deg entry (over 100 s, under a tenth of its table's 14 deg
    speed, which was measured entering over a 7 deg lead); the
    tripod's filtered velocity on the crest falls below 0.2 of its expectation with both mappings (the hang the
    stall rule sees), the joint tripod's crossing is the longer; on the course variants it is never behind the
    fastest gait alone by 0.1 s or more, ahead of it on all but one (the joint graded descent, where it never
    switches and is level with the tripod)."""
    from bench.supervisor_comparison import mapping_table
    from components.supervisor.criterion import GAIT_NAMES

    steep = _steep()
    joint, cartesian = steep["mappings"]["joint"], steep["mappings"]["cartesian"]
    alone = [f"{g} only" for g in GAIT_NAMES]
    perf = "supervisor, performance criterion"
    switches = {"joint": ["mirror_quadruped", "tripod"],
                "cartesian": ["mirror_quadruped", "tripod", "quadruped", "tripod"]}
    for mapping, runs in (("joint", joint), ("cartesian", cartesian)):
        best_alone = min(_finish(runs, label) for label in alone)
        supervised = [r["label"] for r in runs if r["label"].startswith(perf)]
        assert len(supervised) == 9 and all(_finish(runs, label) < best_alone for label in supervised), mapping
        assert _finish(runs, perf) < _finish(runs, "supervisor, incline criterion (wave on ramps)")
        supervised_run = next(r for r in runs if r["label"] == perf)
        assert supervised_run["gaits_after"] == switches[mapping]
    tripod_run, supervised_run = (next(r for r in joint if r["label"] == label) for label in ("tripod only", perf))
    assert [r["time_s"] for r in supervised_run["regions"][:4]] == [r["time_s"] for r in tripod_run["regions"][:4]]
    tripod_run, supervised_run = (next(r for r in cartesian if r["label"] == label) for label in ("tripod only", perf))
    assert supervised_run["regions"][2]["time_s"] < 0.8 * tripod_run["regions"][2]["time_s"]   # the 28 deg ramp
    never = [(joint, "quadruped only"), (cartesian, "quadruped only"), (cartesian, "wave only"),
             (cartesian, "supervisor, incline criterion (wave on ramps)")]
    for runs, label in never:                              # the 28 deg ramp ends at x = 2.2 m
        run = next(r for r in runs if r["label"] == label)
        assert run["finish_s"] is None and run["distance_m"] < 2.2, label
    hung = next(r for r in joint if r["label"] == "mirror_quadruped only")   # the plateau ends at x = 3.0 m
    assert hung["finish_s"] is None and 2.9 < hung["distance_m"] < 3.2
    entry = hung["regions"][1]                                # the 14 deg entry, straight from the level
    assert entry["time_s"] > 100.0 and entry["forward_velocity_cm_per_s"] < 0.1 * 100 * mapping_table("joint")[18]
    crest = {}
    for mapping, runs in (("joint", joint), ("cartesian", cartesian)):
        tripod = next(r for r in runs if r["label"] == "tripod only")
        level = mapping_table(mapping)[2]                  # the tripod's expectation on the level
        assert tripod["window_min_filtered_velocity_m_per_s"] < 0.2 * level, mapping
        crest[mapping] = tripod["window_s"]
    assert crest["joint"] > 2 * crest["cartesian"]
    level_without, first = [], []
    for name, mappings in steep["variants"].items():
        for mapping, runs in mappings.items():
            fixed = [r["finish_s"] for r in runs[:-1] if r["finish_s"] is not None]
            supervisor = runs[-1]
            difference = supervisor["finish_s"] - min(fixed)
            assert difference < 0.1, (name, mapping)
            if supervisor["gait_changes"] == 0:
                assert supervisor["finish_s"] == pytest.approx(runs[0]["finish_s"], abs=1e-9), (name, mapping)
                level_without.append((name, mapping))
            else:
                assert difference < -0.1, (name, mapping)
                first.append((name, mapping))
    assert level_without == [("graded descent", "joint")]
    assert len(first) == 2 * len(steep["variants"]) - 1


def test_the_expected_table_reading_holds():
    """components/supervisor/README.md on the table: the tripod is the fastest gait or within the 10 % margin of
    it on every incline with either mapping but one: with the Cartesian mapping the mirror quadruped climbs 28 deg
    89 % faster; the exceptions within the margin are the joint quadruped and mirror quadruped 28 deg downhill
    (5 %), the joint mirror quadruped 14 deg uphill (5 %) and the joint wave 28 deg uphill (1 %); the mirror
    quadruped walks straight (under 5 cm of drift on every incline, either mapping) where Table 4's crabs metres;
    the stall fraction lies between the slowest walking gait's share of the table (the quadruped up 10 deg at
    mu 0.5, heading held: 0.33) and the hang's (below 0.2)."""
    import json

    from bench.supervisor_comparison import HILL_RESULT, mapping_table
    from components.supervisor.criterion import GAIT_NAMES

    exceptions = []
    for mapping in ("joint", "cartesian"):
        table = mapping_table(mapping)
        for k, incline in enumerate(INCLINE_GRID_DEG):
            others = {name: table[5 * g + k] for g, name in enumerate(GAIT_NAMES) if g > 0}
            faster = {g: v / table[k] - 1 for g, v in others.items() if v > table[k]}
            exceptions += [(mapping, incline, g, round(100 * f)) for g, f in faster.items()]
    assert exceptions == [("joint", -28.0, "quadruped", 5), ("joint", -28.0, "mirror_quadruped", 5),
                          ("joint", 14.0, "mirror_quadruped", 5), ("joint", 28.0, "wave", 1),
                          ("cartesian", 28.0, "mirror_quadruped", 89)]
    runs = json.loads((ROOT / "bench" / "results" / "supervisor_expected_velocity.json").read_text())["mappings"]
    drifts = [abs(r["lateral_drift_cm"]) for r in runs["joint"]["runs"]["quadruped"] if r["got_on"]]
    assert 230 < max(drifts) < 245 and 210 < abs(runs["joint"]["runs"]["wave"][4]["lateral_drift_cm"]) < 225
    assert all(abs(r["lateral_drift_cm"]) < 5.0 for m in runs.values() for r in m["runs"]["mirror_quadruped"])
    straight = json.loads(HILL_RESULT.read_text())["straight"]
    p = SupervisorParameters()
    shares = {}
    for terrain, incline in (("flat", 0.0), ("sand_paper", 0.0), ("soft_sand", 0.0), ("soft_sand_bekker", 0.0),
                             ("up_slope_10deg", 10.0)):
        for g, gait in enumerate(GAIT_NAMES):
            expected = expected_velocity(p, g, math.radians(incline))
            shares[(terrain, gait)] = straight[terrain][gait]["held"]["v"] / 100 / expected
    slowest = min(shares, key=shares.get)
    assert slowest == ("up_slope_10deg", "quadruped") and round(shares[slowest], 2) == 0.33
    assert shares[slowest] > p.stall_fraction
    assert round(shares[("up_slope_10deg", "wave")], 2) == 0.48
    assert round(shares[("up_slope_10deg", "mirror_quadruped")], 2) == 0.35
    assert round(shares[("up_slope_10deg", "tripod")], 2) == 0.62


@pytest.mark.parametrize(("target_rad", "offset_m"), [(0.0, 0.0), (0.5, 0.3), (-2.8, -0.4)])
def test_the_line_follower_brings_a_crabbing_walker_onto_its_line(target_rad, offset_m):
    """A kinematic walker that crabs 30 deg to the left of its heading at 5 cm/s, its yaw rate 0.3 rad/s per unit
    of steer (the quadruped's measured 17 deg/s), starting 20 cm off the line (through (0, offset) along the
    target heading, here also at headings other than x): with the heading held alone it drifts off for ever (the
    path runs 30 deg off the line); with the line follower it ends on the line (within 1 cm) with its body turned
    30 deg into the crab, the crab estimate learnt. The geometry here is written independently of criterion.py."""
    crab, speed, rate = math.radians(30.0), 0.05, 0.3
    normal = (-math.sin(target_rad), math.cos(target_rad))    # left of the line's direction

    def walk(line_follow: bool) -> tuple[float, float, float]:
        p = SupervisorParameters(line_follow=line_follow, heading_target_rad=target_rad, line_offset_m=offset_m)
        state, yaw = SupervisorState(), target_rad
        x, y = 0.2 * normal[0], offset_m + 0.2 * normal[1]
        for _ in range(20000):                                # 200 s at 10 ms
            out = step(state, p, speed, (0.0, 0.0, yaw), 0.01, (x, y, 0.0))
            yaw += rate * out.steer * 0.01
            x += speed * math.cos(yaw + crab) * 0.01
            y += speed * math.sin(yaw + crab) * 0.01
        off_line = x * normal[0] + (y - offset_m) * normal[1]
        return off_line, math.atan2(math.sin(yaw - target_rad), math.cos(yaw - target_rad)), state.crab_rad

    off_held, yaw_held, _ = walk(False)
    assert off_held > 4.0 and abs(yaw_held) < math.radians(2.0)    # heading exact, path 30 deg off
    off, yaw, learnt = walk(True)
    assert abs(off) < 0.01
    assert math.degrees(yaw) == pytest.approx(-30.0, abs=1.0) and math.degrees(learnt) == pytest.approx(30.0, abs=1.0)


def test_a_gait_change_resets_the_crab_estimate():
    """Another gait crabs at another angle: the line follower's estimate starts again from 0 at a gait change (the
    incline criterion's change onto the climbing gait here), and learns again after it."""
    p = SupervisorParameters(criterion=INCLINE, line_follow=True)
    state = SupervisorState()
    for n in range(1000):                                      # 10 s level, 10 cm left of the line
        step(state, p, 0.05, (0.0, 0.0, 0.0), 0.01, (0.0005 * n, 0.1, 0.0))
    assert state.crab_rad > 0.01
    gaits = []
    for _ in range(1000):                                      # 10 s up 8 deg: onto the climbing gait
        gaits.append(step(state, p, 0.05, (0.0, -math.radians(8.0), 0.0), 0.01, (0.5, 0.1, 0.0)).gait)
        if len(gaits) > 1 and gaits[-1] != gaits[-2]:
            assert state.crab_rad == pytest.approx(0.1 / p.line_lookahead_m * p.line_integral_gain_per_s * 0.01)
    assert p.easy_gait != p.climb_gait and gaits[-1] == p.climb_gait and state.crab_rad > 0.01


def test_the_line_follower_reading_holds():
    """The supervisor README's reading of bench/results/line_follower.json: the default gains have the smallest
    worst-terrain offset of those tried; the quadruped, metres off with its heading held, stays within 5 cm on
    the level terrains and 11 cm up the slope with the line follower, turned into its crab; the tripod and wave
    move by under 2 cm either way; the mirror quadruped, which does not crab, stays within 7 cm with its heading
    held and 3 cm with the line follower, its heading within 3 deg of the line."""
    import json

    from bench.supervisor_comparison import LINE_RESULT

    result = json.loads(LINE_RESULT.read_text())
    worst = {name: max(c["max_late_y_cm"] for c in cells.values()) for name, cells in result["quadruped_gains"].items()}
    d = result["defaults"]
    assert min(worst, key=worst.get) == f"{d['line_lookahead_m']} m, {d['line_integral_gain']} rad/s"
    p = SupervisorParameters()
    assert (p.line_lookahead_m, p.line_integral_gain_per_s) == (d["line_lookahead_m"], d["line_integral_gain"])
    for terrain, limit in (("flat", 5.0), ("sand_paper", 5.0), ("up_slope_10deg", 11.0)):
        quadruped = result["table"][terrain]["quadruped"]
        assert quadruped["held"]["max_late_y_cm"] > 80.0 and quadruped["line"]["max_late_y_cm"] < limit, terrain
        for gait in ("tripod", "wave"):
            cell = result["table"][terrain][gait]
            assert cell["held"]["max_late_y_cm"] < 2.0 and cell["line"]["max_late_y_cm"] < 2.0, (terrain, gait)
    for terrain in ("flat", "sand_paper"):
        assert -35.0 < result["table"][terrain]["quadruped"]["line"]["final_yaw_deg"] < -25.0
    for terrain, cells in result["table"].items():          # the mirror quadruped does not crab
        mirror = cells["mirror_quadruped"]
        assert mirror["held"]["max_late_y_cm"] < 7.0 and mirror["line"]["max_late_y_cm"] < 3.0, terrain
        assert abs(mirror["line"]["final_yaw_deg"]) < 3.0, terrain


def test_the_steep_course_substep_reading_holds():
    """The supervisor README on the sub-step study (1 to 0.125 ms): with the joint mapping supervisor < wave < tripod
    at every sub-step, the supervisor at least 9 s ahead, but its time spread over 10 % (the tripod's climb of the
    28 deg ramp varies by more than 30 %, not monotonically), the wave within 1 %, the mirror quadruped alone never
    finishing; with the Cartesian mapping the tripod falls on the ramp at every sub-step below 1 ms, the supervisor
    finishes first at every sub-step, its times within 1 % of each other."""
    import json

    from bench.supervisor_comparison import STEEP_SUBSTEP_RESULT, substep_leads

    result = json.loads(STEEP_SUBSTEP_RESULT.read_text())
    study = result["mappings"]
    joint = {k: {r["label"]: r for r in runs} for k, runs in study["joint"].items()}
    steps = list(joint)
    assert steps == ["1 ms", "0.5 ms", "0.25 ms", "0.125 ms"]
    finish = {k: {label: r["finish_s"] for label, r in runs.items()} for k, runs in joint.items()}
    perf = "supervisor, performance criterion"
    for k in steps:
        assert finish[k][perf] + 9.0 < finish[k]["wave only"] < finish[k]["tripod only"], k
        assert finish[k]["mirror_quadruped only"] is None, k
    supervised = [finish[k][perf] for k in steps]
    assert max(supervised) / min(supervised) > 1.1
    ramp = [joint[k]["tripod only"]["regions"][2]["time_s"] for k in steps]
    assert ramp != sorted(ramp) and max(ramp) / min(ramp) > 1.3
    waves = [finish[k]["wave only"] for k in steps]
    assert max(waves) / min(waves) < 1.01
    cartesian = {k: {r["label"]: r for r in runs} for k, runs in study["cartesian"].items()}
    assert cartesian["1 ms"]["tripod only"]["finish_s"] is not None
    assert all(cartesian[k]["tripod only"]["fell"] for k in steps[1:])
    times = [cartesian[k][perf]["finish_s"] for k in steps]
    assert None not in times and max(times) / min(times) < 1.01
    for mapping, by_step in substep_leads(result).items():
        assert all(s < best for s, best, _ in by_step.values()), mapping


def test_the_supervisor_knows_the_cpgs_gaits():
    """The supervisor cannot import the CPG (components do not import each other): its gait list is a copy."""
    from components.cpg.gaits import GAITS
    from components.supervisor.criterion import GAIT_NAMES, N_GAITS

    assert GAIT_NAMES == tuple(g.name for g in GAITS) and N_GAITS == len(GAITS)
    assert [g.index for g in GAITS] == list(range(N_GAITS))
