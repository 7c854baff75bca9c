"""The supervisor's criterion as pure Python (the FMU's model.c computes the same, step by step).

Per communication step of length dt, with the robot's forward velocity v (m/s, world x) and its roll, pitch
and yaw (rad):

    filters:  v_f += (1 - exp(-dt / tau_v)) (v - v_f),   p_f += (1 - exp(-dt / tau_p)) (pitch - p_f)
    mode, re-decided only after min_dwell s in the current one:
        EASY  -> CLIMB   when |p_f| > climb_pitch_on          (an incline, up or down)
        CLIMB -> EASY    when |p_f| < climb_pitch_off          (hysteresis: off < on)
        EASY  -> SLOW    when v_f < slow_velocity for slow_dwell s on level ground (a stall)
        SLOW  -> EASY    after slow_retry s (a slower gait cannot show that the ground got easier: probe)
    gait = easy_gait, climb_gait or slow_gait by mode
    (criterion = 0, "incline": the rule above; criterion = 1, "performance", the default: below)
    performance: incline = -p_f (uphill positive), E_g = the gait's expected velocity at that incline (linear in
        incline_grid, clamped at its ends; expected_velocity holds 5 values per gait, measured on course), and
        after min_dwell s on the current gait g:
        a stall      when v_f < stall_fraction E_g for slow_dwell s (on any slope): g is marked failed until the
                     robot has advanced retry_distance (integrated v_f) or slow_retry s have passed, and the best
                     unmarked gait by E takes over
        a better one when the best unmarked gait b has E_b > (1 + switch_margin) E_g
        a gait with E = 0 at the incline is never chosen there; mode 3 while no gait is marked, 4 while one is
    line follower (line_follow): d = -x sin(heading_target) + (y - line_offset) cos(heading_target) (left of the
                  line through (0, line_offset) along heading_target), c += k_c (d / L) dt (|c| <= MAX_CRAB_RAD: the
                  crab angle learnt), the heading to hold psi = heading_target - atan(d / L) - c (L the look-ahead)
    heading hold: e += (1 - exp(-dt / tau_yaw)) wrap(wrap(yaw - psi) - e)   (filtered, on the circle; psi =
                  heading_target without the line follower),
                  I += e dt (clamped so that |Ki I| <= steer_limit),
                  steer = clamp(-(Kp e + Ki I), +-steer_limit)          (positive steer turns left)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

EASY, CLIMB, SLOW, EXPECTED, FALLBACK = 0, 1, 2, 3, 4
MODE_NAMES = ("easy", "climb", "slow", "expected", "fallback")
INCLINE, PERFORMANCE = 0, 1                #: the two criteria
#: The CPG's gaits (components/cpg/gaits.py; a test holds the two equal): tripod, quadruped, wave, mirror quadruped.
GAIT_NAMES = ("tripod", "quadruped", "wave", "mirror_quadruped")
N_GAITS, N_INCLINES = len(GAIT_NAMES), 5
MAX_CRAB_RAD = math.pi / 4                 #: the line follower's crab-angle estimate is held within +-45 deg
#: Inclines of the expected-velocity table (deg, uphill positive).
INCLINE_GRID_DEG = (-28.0, -14.0, 0.0, 14.0, 28.0)
#: Expected forward velocity (world x, m/s) per gait (GAIT_NAMES) at INCLINE_GRID_DEG, at the CPG's
#: default command with the joint mapping, heading held, mu 1.0, measured on course (`python -m
#: bench.supervisor_comparison --expected`; bench/results/supervisor_expected_velocity.json; a test holds these to
#: it). 0 where the gait never got onto the incline.
EXPECTED_VELOCITY_M_PER_S = (0.0649, 0.0823, 0.0755, 0.0454, 0.0176,
                             0.0681, 0.06, 0.053, 0.0367, 0.0,
                             0.0567, 0.0538, 0.0533, 0.0426, 0.0178,
                             0.0684, 0.0689, 0.0604, 0.0477, 0.0)


@dataclass(frozen=True)
class SupervisorParameters:
    """Defaults and where they come from: components/supervisor/README.md ("Parameters")."""

    velocity_time_constant_s: float = 2.0     #: one gait cycle at omega = 3.14 rad/s
    pitch_time_constant_s: float = 1.0        #: half a cycle: the body's pitch swings +-0.7 deg per stride
    yaw_time_constant_s: float = 1.0          #: half a cycle: the yaw strays 1.8-2.6 deg (std) from its trend
    climb_pitch_on_rad: float = math.radians(5.0)    #: half the 10 deg ramp; level walking stays within 1.2 deg
    climb_pitch_off_rad: float = math.radians(2.5)
    slow_velocity_m_per_s: float = 0.02       #: a stall: every gait walks faster than this on every terrain
    slow_dwell_s: float = 2.0                 #: one gait cycle: a stall outlasts the stride's ripple (README)
    slow_retry_s: float = 20.0
    min_dwell_s: float = 4.0                  #: two gait cycles; the CPG's transition takes 1.79-2.62 s
    easy_gait: int = 0                        #: tripod
    climb_gait: int = 2                       #: wave: uphill the steadiest and best steered (README); paper: quadruped
    slow_gait: int = 2                        #: wave, five-leg support
    heading_hold: bool = True
    heading_target_rad: float = 0.0
    steer_gain_per_rad: float = 1.0           #: with 0.3-0.55 rad/s of yaw rate per unit steer: 2-3 s to correct
    steer_integral_gain_per_rad_s: float = 0.2
    steer_limit: float = 0.3
    criterion: int = PERFORMANCE
    incline_grid_rad: tuple[float, ...] = tuple(math.radians(d) for d in INCLINE_GRID_DEG)
    expected_velocity_m_per_s: tuple[float, ...] = EXPECTED_VELOCITY_M_PER_S
    stall_fraction: float = 0.25              #: walking measures >= 0.33 of the table, a hang on a crest < 0.2
    switch_margin: float = 0.1                #: the table's differences within 10 % are not worth a transition
    retry_distance_m: float = 0.24            #: one body length (Table 1): past the place where the gait stalled
    line_follow: bool = False
    line_offset_m: float = 0.0
    line_lookahead_m: float = 0.6             #: measured on the crabbing quadruped (README, "Line follower")
    line_integral_gain_per_s: float = 0.1     #: measured with it: 0.05-0.2 hold it within 5-19 cm

    def __post_init__(self) -> None:
        size = N_GAITS * N_INCLINES
        if len(self.expected_velocity_m_per_s) != size or len(self.incline_grid_rad) != N_INCLINES:
            raise ValueError(f"expected_velocity needs {size} values ({N_INCLINES} per gait: "
                             f"{', '.join(GAIT_NAMES)}) and incline_grid {N_INCLINES}; got "
                             f"{len(self.expected_velocity_m_per_s)} and {len(self.incline_grid_rad)}")


@dataclass
class SupervisorState:
    filtered_velocity: float = 0.0
    filtered_pitch: float = 0.0
    mode: int = EASY
    in_mode_s: float = 0.0
    slow_s: float = 0.0
    heading_integral: float = 0.0
    filtered_heading_error: float = 0.0
    gait: int = -1                           #: the performance criterion's gait (-1: not chosen yet)
    failed_s: list[float] = field(default_factory=lambda: [0.0] * N_GAITS)   #: time left on each gait's mark
    failed_m: list[float] = field(default_factory=lambda: [0.0] * N_GAITS)   #: distance left on it
    last_gait: int = -1                      #: the gait output last step (a change resets the crab estimate)
    crab_rad: float = 0.0                    #: the line follower's crab-angle estimate
    cross_track_m: float = 0.0               #: the line follower's distance left of the line


@dataclass(frozen=True)
class SupervisorOutput:
    gait: int
    steer: float
    mode: int


def wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def next_mode(state: SupervisorState, p: SupervisorParameters) -> int:
    """The mode after this step's filtered values (dwell and hysteresis applied)."""
    if state.in_mode_s < p.min_dwell_s:
        return state.mode
    inclined = abs(state.filtered_pitch)
    if state.mode != CLIMB and inclined > p.climb_pitch_on_rad:
        return CLIMB
    if state.mode == CLIMB:
        return EASY if inclined < p.climb_pitch_off_rad else CLIMB
    if state.mode == EASY and state.slow_s >= p.slow_dwell_s:
        return SLOW
    if state.mode == SLOW and state.in_mode_s >= p.slow_retry_s:
        return EASY
    return state.mode


def expected_velocity(p: SupervisorParameters, gait: int, incline_rad: float) -> float:
    """The table's velocity (m/s) of `gait` at `incline_rad`: linear between the grid's points, clamped at its ends
    (model.c's expected_velocity, the same arithmetic)."""
    grid, table = p.incline_grid_rad, p.expected_velocity_m_per_s[gait * N_INCLINES:(gait + 1) * N_INCLINES]
    if incline_rad <= grid[0]:
        return table[0]
    for k in range(1, N_INCLINES):
        if incline_rad <= grid[k]:
            w = (incline_rad - grid[k - 1]) / (grid[k] - grid[k - 1])
            return table[k - 1] + w * (table[k] - table[k - 1])
    return table[-1]


def best_gait(expected: list[float], allowed: list[bool], fallback: int) -> int:
    """The allowed gait of the highest expected velocity above 0 (the first on a tie), else `fallback`."""
    best = -1
    for g in range(N_GAITS):
        if allowed[g] and expected[g] > 0.0 and (best < 0 or expected[g] > expected[best]):
            best = g
    return fallback if best < 0 else best


def start_gait(p: SupervisorParameters) -> int:
    """The table's best gait on the level: where the performance criterion starts (model.c's start_gait)."""
    return best_gait([expected_velocity(p, g, 0.0) for g in range(N_GAITS)], [True] * N_GAITS, 0)


def performance_step(state: SupervisorState, p: SupervisorParameters, dt_s: float) -> None:
    """The performance criterion's decision for this step (after the filters; changes `state`)."""
    incline = -state.filtered_pitch
    expected = [expected_velocity(p, g, incline) for g in range(N_GAITS)]
    advance = max(state.filtered_velocity, 0.0) * dt_s
    for g in range(N_GAITS):                 # a mark runs out with time or with the distance walked
        if state.failed_s[g] > 0.0:
            state.failed_s[g] = max(0.0, state.failed_s[g] - dt_s)
            state.failed_m[g] = max(0.0, state.failed_m[g] - advance)
            if state.failed_m[g] <= 0.0:
                state.failed_s[g] = 0.0
    if state.gait < 0:                      # the FMU chooses it at initialisation
        state.gait = start_gait(p)
    if state.in_mode_s < p.min_dwell_s:
        state.slow_s = 0.0
        return
    under = state.filtered_velocity < p.stall_fraction * expected[state.gait]
    state.slow_s = state.slow_s + dt_s if under else 0.0
    unmarked = [f <= 0.0 for f in state.failed_s]
    if state.slow_s >= p.slow_dwell_s:
        state.failed_s[state.gait], state.failed_m[state.gait] = p.slow_retry_s, p.retry_distance_m
        others = [unmarked[g] and g != state.gait for g in range(N_GAITS)]
        chosen = best_gait(expected, others, state.gait)
    else:
        chosen = best_gait(expected, unmarked, state.gait)
        if expected[chosen] <= (1.0 + p.switch_margin) * expected[state.gait]:
            chosen = state.gait
    if chosen != state.gait:
        state.gait, state.in_mode_s, state.slow_s = chosen, 0.0, 0.0


def heading_to_hold(state: SupervisorState, p: SupervisorParameters, position_m: tuple[float, float, float],
                    dt_s: float) -> float:
    """The heading the hold steers to: heading_target, or with the line follower that corrected for the distance
    from the line and the crab angle learnt (changes `state`)."""
    if not p.line_follow:
        return p.heading_target_rad
    along = p.heading_target_rad
    state.cross_track_m = -position_m[0] * math.sin(along) + (position_m[1] - p.line_offset_m) * math.cos(along)
    ratio = state.cross_track_m / p.line_lookahead_m
    state.crab_rad = min(max(state.crab_rad + p.line_integral_gain_per_s * ratio * dt_s, -MAX_CRAB_RAD), MAX_CRAB_RAD)
    return along - math.atan(ratio) - state.crab_rad


def step(state: SupervisorState, p: SupervisorParameters, velocity_m_per_s: float,
         rpy_rad: tuple[float, float, float], dt_s: float,
         position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> SupervisorOutput:
    """Advance the supervisor by one communication step (changes `state`)."""
    state.filtered_velocity += (1 - math.exp(-dt_s / p.velocity_time_constant_s)) * (
        velocity_m_per_s - state.filtered_velocity)
    state.filtered_pitch += (1 - math.exp(-dt_s / p.pitch_time_constant_s)) * (rpy_rad[1] - state.filtered_pitch)
    state.in_mode_s += dt_s
    if p.criterion == PERFORMANCE:
        performance_step(state, p, dt_s)
        state.mode = FALLBACK if any(f > 0.0 for f in state.failed_s) else EXPECTED
    else:
        level = abs(state.filtered_pitch) < p.climb_pitch_off_rad
        state.slow_s = state.slow_s + dt_s if (state.filtered_velocity < p.slow_velocity_m_per_s and level) else 0.0
        mode = next_mode(state, p)
        if mode != state.mode:
            state.mode, state.in_mode_s, state.slow_s = mode, 0.0, 0.0
    gait = state.gait if p.criterion == PERFORMANCE else (p.easy_gait, p.climb_gait, p.slow_gait)[state.mode]
    if gait != state.last_gait:              # another gait crabs at another angle: learn it afresh
        state.crab_rad = 0.0
    state.last_gait = gait
    steer = 0.0
    if p.heading_hold:
        raw = wrap(rpy_rad[2] - heading_to_hold(state, p, position_m, dt_s))
        state.filtered_heading_error = wrap(state.filtered_heading_error + (1 - math.exp(-dt_s / p.yaw_time_constant_s))
                                            * wrap(raw - state.filtered_heading_error))
        error = state.filtered_heading_error
        limit = p.steer_limit / p.steer_integral_gain_per_rad_s if p.steer_integral_gain_per_rad_s > 0 else 0.0
        state.heading_integral = min(max(state.heading_integral + error * dt_s, -limit), limit)
        steer = -(p.steer_gain_per_rad * error + p.steer_integral_gain_per_rad_s * state.heading_integral)
        steer = min(max(steer, -p.steer_limit), p.steer_limit)
    return SupervisorOutput(gait, steer, state.mode)
