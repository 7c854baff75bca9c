"""What the learner sees and is paid: the observation (eq. 21), the reward (eq. 23, Table 6) and Table 7's
safety events, computed from the robot's and the CPG's outputs through the master's public API.

The same functions serve the gymnasium env (training) and the policy controller (`hexapod evaluate`),
so both see identical observations. Reward terms are pure functions of two readings (the start and
the end of an action period), so a test can check them against hand-computed values.

Observation (51 numbers for the paper's two actions with the realised phase, each scaled to order one):

| entries | what | scale |
|---|---|---|
| 1 | body height above the terrain (translation-invariant: no x) | / 0.1 m |
| 1 | lateral offset y from the start line | / 0.1 m |
| 3 | body linear velocity, world | / 0.2 m/s |
| 3 | body angular velocity, world | / 2 rad/s |
| 3 | roll, pitch relative to the terrain, yaw | / 0.5, / 0.5, / pi rad |
| 18 | joint speeds | / 3.81 rad/s (no-load speed) |
| 18 | joint torques | / 0.925 N.m (stall torque) |
| k | the last action, as the policy gave it | in [-1, 1] |
| 2 | the realised hip-knee phase: mean over legs of (cos, sin)(psi_knee - psi_hip) | (optional) |

The last entries exist because the phase the legs have lags the phase the last action asked for: by about
1.4 s with the CPG's limb relock (its default), by minutes without it (k = 0.1: time constant about 52 s).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from components.robot.servo import ServoParameters
from cosim.master import Master
from learning.config import LearningConfig, RewardConfig, SafetyConfig

SERVO = ServoParameters()
#: Observations are clipped to +-this (the observation space's bounds).
OBSERVATION_LIMIT = 10.0
ROBOT_VARIABLES = ("base_position", "base_height", "base_linear_velocity", "base_angular_velocity", "base_rpy",
                   "qdot", "tau", "total_abs_work", "total_torque_squared", "window_peak_abs_qdot",
                   "window_peak_abs_tau", "window_min_leg_clearance", "window_peak_tilt", "window_fallen")


@dataclass(frozen=True)
class Reading:
    """The robot's and CPG's outputs at one communication point (copies)."""

    time_s: float
    position_m: np.ndarray             #: (3,)
    height_m: float
    linear_velocity: np.ndarray        #: (3,)
    angular_velocity: np.ndarray       #: (3,)
    rpy_rad: np.ndarray                #: (3,)
    qdot: np.ndarray                   #: (18,)
    tau: np.ndarray                    #: (18,)
    total_abs_work_j: float
    total_torque_squared: float
    peak_abs_qdot: np.ndarray          #: (18,) since the window restarted
    peak_abs_tau: np.ndarray           #: (18,)
    min_leg_clearance_m: float
    peak_tilt_rad: np.ndarray          #: (2,) |roll|, |pitch - terrain pitch|
    fallen: bool
    hip_knee_phase_rad: np.ndarray     #: (6,) psi_knee - psi_hip per leg


class Observer:
    """Reads a Reading from the master with one get call per FMU and type."""

    def __init__(self, master: Master, robot: str, cpg: str) -> None:
        self.master, self.robot, self.cpg = master, robot, cpg
        self._robot = master.instances[robot].reader(list(ROBOT_VARIABLES))
        self._cpg = master.instances[cpg].reader(["x", "y"])
        self.slope_rad = float(master.get(robot, "slope"))

    def read(self) -> Reading:
        self._robot.read()
        self._cpg.read()
        v, c = self._robot.views, self._cpg.views
        psi = np.arctan2(c["y"], c["x"])
        rpy = v["base_rpy"].copy()
        return Reading(self.master.time_s, v["base_position"].copy(), float(v["base_height"][0]),
                       v["base_linear_velocity"].copy(), v["base_angular_velocity"].copy(), rpy, v["qdot"].copy(),
                       v["tau"].copy(), float(v["total_abs_work"][0]), float(v["total_torque_squared"][0]),
                       v["window_peak_abs_qdot"].copy(), v["window_peak_abs_tau"].copy(),
                       float(v["window_min_leg_clearance"][0]), v["window_peak_tilt"].copy(),
                       bool(v["window_fallen"][0]), psi[1::3] - psi[0::3])


def observation(reading: Reading, start: Reading, last_action: np.ndarray, slope_rad: float,
                realised_phase: bool) -> np.ndarray:
    """Eq. (21) scaled to order one (module docstring), float32, clipped to +-OBSERVATION_LIMIT."""
    roll, pitch, yaw = reading.rpy_rad
    parts = [[reading.height_m / 0.1, (reading.position_m[1] - start.position_m[1]) / 0.1],
             reading.linear_velocity / 0.2, reading.angular_velocity / 2.0,
             [roll / 0.5, (pitch + slope_rad) / 0.5, yaw / math.pi],
             reading.qdot / SERVO.no_load_speed_rad_per_s, reading.tau / SERVO.stall_torque_nm, last_action]
    if realised_phase:
        phase = reading.hip_knee_phase_rad
        parts.append([float(np.mean(np.cos(phase))), float(np.mean(np.sin(phase)))])
    return np.clip(np.concatenate([np.asarray(p, dtype=float) for p in parts]), -OBSERVATION_LIMIT,
                   OBSERVATION_LIMIT).astype(np.float32)


def observation_size(n_actions: int, realised_phase: bool) -> int:
    return 2 + 3 + 3 + 3 + 18 + 18 + n_actions + (2 if realised_phase else 0)


@dataclass(frozen=True)
class RewardTerms:
    """One action period's reward and its parts (each already weighted and signed)."""

    progress: float        #: + kv * (x_end - x_start)
    energy: float          #: - ke * (int |tau . qdot| dt + int sum tau^2 dt)
    joint_speed: float     #: - Table 6 joint-speed cost
    torque: float          #: - Table 6 torque cost
    orientation: float     #: - Table 6 orientation cost (roll, pitch against the slope, yaw)
    height: float          #: - Table 6 height cost
    terminal: float        #: Table 7's terminal reward, or 0

    @property
    def total(self) -> float:
        return (self.progress + self.energy + self.joint_speed + self.torque + self.orientation + self.height
                + self.terminal)


#: The reward's terms, in the order they are summed (an episode record sums each over the episode).
REWARD_TERMS = tuple(f.name for f in dataclasses.fields(RewardTerms))


def wrapped(angle_rad: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi


def reward_terms(before: Reading, after: Reading, episode_start: Reading, slope_rad: float, reward: RewardConfig,
                 terminated: bool) -> RewardTerms:
    """Eq. (23) integrated over the period from the FMU's own energy integrals, with Table 6's costs (their
    thresholds are the reward's, below Table 7's events; the heading is yaw against the walking direction +x)."""
    energy = (after.total_abs_work_j - before.total_abs_work_j) + (after.total_torque_squared
                                                                    - before.total_torque_squared)
    speed_excess = np.maximum(after.peak_abs_qdot - reward.cost_joint_speed_rad_per_s, 0.0)
    torque_excess = np.maximum(after.peak_abs_tau - reward.cost_joint_torque_nm, 0.0)
    roll, pitch = after.rpy_rad[0], after.rpy_rad[1] + slope_rad
    yaw = wrapped(float(after.rpy_rad[2])) if reward.yaw_in_orientation else 0.0
    return RewardTerms(
        progress=reward.kv_per_m * float(after.position_m[0] - before.position_m[0]),
        energy=-reward.ke * energy,
        joint_speed=-reward.joint_speed_cost * float(speed_excess @ speed_excess),
        torque=-reward.torque_cost * float(torque_excess @ torque_excess),
        orientation=-reward.orientation_cost * float(roll**2 + pitch**2 + yaw**2),
        height=-reward.height_cost * (after.height_m - episode_start.height_m) ** 2,
        terminal=reward.terminal if terminated else 0.0)


def safety_event(after: Reading, safety: SafetyConfig) -> str | None:
    """The Table 7 event of the period just ended (worst first), or None."""
    if safety.fall and after.fallen:
        return "fall"
    if float(np.max(after.peak_tilt_rad)) > safety.max_roll_rad:
        return "roll"
    if after.min_leg_clearance_m < safety.min_leg_clearance_m:
        return "leg collision"
    if float(np.max(after.peak_abs_qdot)) > safety.max_joint_speed_rad_per_s:
        return "joint speed"
    if float(np.max(after.peak_abs_tau)) > safety.max_joint_torque_nm:
        return "joint torque"
    return None


def action_values(config: LearningConfig, action: np.ndarray) -> dict[str, float]:
    """input ("instance.variable") -> value for a normalised action."""
    return {spec.input: spec.value(float(a)) for spec, a in zip(config.actions, action, strict=True)}
