"""The scenario's `[learning]` section, parsed into typed, validated objects (docs/scenarios.md, "Learning").

Every key is optional; the defaults are the paper's protocol (Sec. 4-5.1) where it gives one, and the
servo model's limits (components/robot/README.md) where Table 7 leaves the numbers out. A mistake
raises ScenarioError naming `learning.<key>`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from components.errors import ScenarioError
from components.robot.servo import ServoParameters
from cosim.scenario import MAX_COMMUNICATION_STEPS, Scenario, TomlTable
from cosim.system import System

SERVO = ServoParameters()


@dataclass(frozen=True)
class ActionSpec:
    """One action: an input of an FMU instance, scaled from the policy's [-1, 1] to [low, high]."""

    input: str             #: "instance.variable", e.g. "cpg.mu"
    low: float
    high: float

    @property
    def component(self) -> str:
        return self.input.split(".", 1)[0]

    @property
    def variable(self) -> str:
        return self.input.split(".", 1)[1]

    def value(self, normalized: float) -> float:
        """The input's value for a policy output in [-1, 1] (clipped)."""
        return self.low + (min(max(normalized, -1.0), 1.0) + 1.0) / 2.0 * (self.high - self.low)

    def normalized(self, value: float) -> float:
        return 2.0 * (value - self.low) / (self.high - self.low) - 1.0

    @property
    def circular(self) -> bool:
        """Whether the range is a whole circle (a phase): its values are averaged on the circle."""
        return self.high - self.low >= 2 * math.pi - 1e-9


#: The paper's action, eq. (22): limb amplitude and hip-knee phase (the whole circle).
PAPER_ACTIONS = (ActionSpec("cpg.mu", 0.5, 3.0), ActionSpec("cpg.phi_hk", -math.pi, math.pi))


@dataclass(frozen=True)
class RewardConfig:
    """Eq. (23) integrated over the action period, Table 6's costs, Table 7's terminal reward.

    Table 6's speed and torque costs start at the actuator's own maxima (the servo's no-load speed and stall
    torque), below Table 7's events (1.25 x those, `SafetyConfig`), so they act before an episode ends. Weights:
    one joint at Table 7's speed limit costs 0.91 (what a period at 9 cm/s earns), at its torque limit 0.27. The
    torque weight is the largest that keeps the reward's best fixed action the fastest one on sand paper, where
    a back-driven servo brakes above its stall torque at every stride: in the benchmark's reference search
    (bench/results/learning/sand_paper_omega3.14) the return's best fixed action walks at the fastest one's
    speed with weights up to 10, and at a third of it with 20 (the cost then outweighs the progress)."""

    kv_per_m: float = 10.0                #: weight of the forward displacement (eq. 23's Kv v_x, times the period)
    ke: float = 0.05                      #: weight of int (|tau . qdot| + sum tau^2) dt over the period (eq. 23's Ke)
    joint_speed_cost: float = 1.0         #: Table 6: || max(|qdot| - cost_joint_speed, 0) ||^2 (peaks in the period)
    torque_cost: float = 5.0              #: Table 6: || max(|tau| - cost_joint_torque, 0) ||^2 (peaks in the period)
    cost_joint_speed_rad_per_s: float = SERVO.no_load_speed_rad_per_s   #: Table 6's qdot_max: 3.81 rad/s
    cost_joint_torque_nm: float = SERVO.stall_torque_nm                  #: Table 6's tau_max: 0.925 N.m
    orientation_cost: float = 1.0         #: Table 6: || (roll, pitch - slope, yaw) ||^2 at the period's end (rad^2)
    yaw_in_orientation: bool = True       #: Table 6's orientation is the whole attitude; false leaves the heading out
    height_cost: float = 100.0            #: Table 6: (z_c - z_c0)^2 at the period's end (m^2)
    terminal: float = -10.0               #: Table 7: added to the last step of an episode ended by a safety event


@dataclass(frozen=True)
class SafetyConfig:
    """Table 7's events: any of them ends the episode. Limits are the servo model's, with a margin: the
    default tripod already peaks at 3.94 rad/s, above the AX-12A's 3.81 rad/s no-load speed at 7.4 V
    (a joint driven by the ground can outrun its motor), so Table 7 read literally would end every
    episode of the paper's own gait."""

    max_joint_speed_rad_per_s: float = 1.25 * SERVO.no_load_speed_rad_per_s   #: 4.76 rad/s
    max_joint_torque_nm: float = 1.25 * SERVO.stall_torque_nm                  #: 1.16 N.m
    max_roll_rad: float = math.radians(30.0)   #: Table 7's roll-over limit (|roll| and |pitch - slope|)
    min_leg_clearance_m: float = 0.0           #: adjacent legs' links closer than this: a leg-leg collision
    fall: bool = True                          #: a body corner touches the ground (Table 7's z_c < 0)


@dataclass(frozen=True)
class ResetConfig:
    """Randomised initial conditions of an episode (drawn from the scenario's seed)."""

    phase_noise_deg: float = 5.0          #: each oscillator's phase off the gait's pattern (normal, sd)
    base_height_noise_m: float = 0.002    #: start height off the standing height (uniform, +-)
    base_yaw_noise_deg: float = 2.0       #: start heading (uniform, +-)


@dataclass(frozen=True)
class DdpgConfig:
    """DDPG (Sec. 4.2, 4.5, 5.1; CleanRL's ddpg_continuous_action.py where the paper is silent)."""

    #: Sec. 5.1 gives 0.005; with it the actor's tanh saturates within three episodes and the policy sticks
    #: at the corner (mu 3.0, phi_hk 180 deg: 0.4 cm/s) on every seed we tried, so 1e-4 (README, learning)
    actor_lr: float = 1e-4
    critic_lr: float = 0.001              #: Sec. 5.1
    gamma: float = 0.99                   #: discount (eq. 10)
    tau: float = 0.005                    #: soft target update kappa (eq. 16, 17)
    batch_size: int = 128                 #: minibatch H (eq. 18)
    buffer_size: int = 1_000_000          #: replay buffer (Remark 2)
    hidden: tuple[int, ...] = (64, 64)    #: three FC layers: two hidden widths (ours) and the output (Sec. 4.5)
    exploration_noise: float = 0.2        #: Gaussian, sd in units of the normalised action
    learning_starts: int = 200            #: environment steps of random actions before the first update
    updates_per_step: int = 1             #: minibatch updates per environment step (per worker)


@dataclass(frozen=True)
class LearningConfig:
    """The whole [learning] section."""

    actions: tuple[ActionSpec, ...] = PAPER_ACTIONS
    action_period_s: float = 1.0          #: Sec. 5.1: the sampling time, 1 s
    episode_steps: int = 200              #: Sec. 5.1: 200 steps per episode
    episodes: int = 1400                  #: Sec. 5.1: 1400 episodes
    workers: int = 1                      #: rollout worker processes
    realised_phase: bool = True           #: observe the legs' actual hip-knee phase (the CPG lags its input)
    checkpoint_every: int = 50            #: episodes between checkpoints
    evaluate_every: int = 0               #: episodes between greedy evaluation episodes (0: none)
    reward: RewardConfig = field(default_factory=RewardConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    reset: ResetConfig = field(default_factory=ResetConfig)
    ddpg: DdpgConfig = field(default_factory=DdpgConfig)


#: Upper bounds of the [learning] numbers, each with its reason (docs/scenarios.md prints both); the
#: lower bounds are in the checks of `parse_learning`. For reward weights the bound is on the magnitude.
UPPER_BOUNDS: dict[str, tuple[float, str]] = {
    "action_period": (3600.0, "an hour of simulated time per action: minutes of wall time for each step"),
    "episode_steps": (10**6, "the paper's episode is 200 actions"),
    "episodes": (10**7, "the paper trains 1400; 10^7 episodes of 200 one-second actions are years of wall time"),
    "ddpg.buffer_size": (10**7, "the replay buffer is allocated up front: 424 bytes per transition with the "
                                "paper's two actions (51 observations), 4.2 GB at the bound"),
    "ddpg.batch_size": (65536, "512 times the default 128; an update's time grows with it"),
    "ddpg.learning_starts": (10**9, "a judgement bound, 100 times the buffer's: random steps beyond the buffer's "
                                    "size are overwritten before the first update"),
    "ddpg.updates_per_step": (1000, "an update (both networks forward and backward, batch 128, 64-64, one thread) "
                                    "took 3.7-4.2 ms here on 2026-12-17: 1000 a step is about 4 s of learner time "
                                    "per action"),
    "ddpg.actor_lr": (1.0, "an Adam step size of 1 moves each weight by about 1 per update"),
    "ddpg.critic_lr": (1.0, "an Adam step size of 1 moves each weight by about 1 per update"),
    "ddpg.exploration_noise": (10.0, "in units of the normalised action, whose range is [-1, 1]: beyond it almost "
                                     "every action is clipped to a bound"),
    **{f"reward.{name}": (1e6, "a judgement bound: the defaults are 0.05 to 100, and 10^4 times the largest "
                               "is far past any weighting the terms need")
       for name in ("kv_per_m", "ke", "joint_speed_cost", "torque_cost", "orientation_cost", "height_cost",
                    "terminal")},
    "reward.cost_joint_speed_rad_per_s": (1000.0, "about 260 times the servo's no-load speed"),
    "reward.cost_joint_torque_nm": (1000.0, "about 1000 times the servo's stall torque"),
    "safety.max_joint_speed_rad_per_s": (1000.0, "about 260 times the servo's no-load speed"),
    "safety.max_joint_torque_nm": (1000.0, "about 1000 times the servo's stall torque"),
    "safety.max_roll_rad": (math.pi, "half a turn"),
    "safety.min_leg_clearance_m": (1.0, "the body is 0.24 x 0.185 m (Table 1): from some centimetres on, every "
                                        "step ends the episode (the tests use 0.2 m to force that event)"),
    "reset.phase_noise_deg": (180.0, "half a cycle"),
    "reset.base_height_noise_m": (0.05, "the legs' reach below the body is about 0.1 m"),
    "reset.base_yaw_noise_deg": (180.0, "half a turn"),
}


def _bounded(key: str, check: Any = None) -> Any:
    """`check` (lower bound, type) and then the upper bound of `key` with its reason."""
    bound, reason = UPPER_BOUNDS[key]

    def text(number: float) -> str:
        return str(number) if isinstance(number, int) else f"{number:.6g}"

    def both(value: float) -> str | None:
        size = abs(value) if key.startswith("reward.") else value
        return (check(value) if check else None) or (
            None if size <= bound else f"must be at most {text(bound)}{' in magnitude' * key.startswith('reward.')} "
                                       f"({reason}), got {text(value)}")
    return both


def check_action_inputs(config: LearningConfig, system: System) -> None:
    """Each action must name a scalar Float64 input of its instance (an array or an integer cannot take a scaled
    action value)."""
    for i, spec in enumerate(config.actions):
        variables = system.component(spec.component).variables
        info = variables.get(spec.variable)
        problem = ("is not a variable of that FMU" if info is None else
                   f"is {info.type}{list(info.shape) if info.shape else ''} with causality {info.causality}; an "
                   "action needs a scalar Float64 input or tunable parameter"
                   if info.type != "Float64" or info.shape or info.causality not in ("input", "parameter") else None)
        if problem:
            raise ScenarioError(str(system.scenario.path), f"learning.actions[{i}].input", f"{spec.input} {problem}")


def _positive(value: float) -> str | None:
    return None if value > 0 and math.isfinite(value) else f"must be a positive number, got {value}"


def _at_least(bound: int) -> Any:
    return lambda v: None if v >= bound else f"must be at least {bound}"


def _numbers(table: TomlTable, cls: type, defaults: object, checks: dict[str, Any] | None = None,
             given: dict[str, Any] | None = None) -> object:
    """A dataclass of numbers from a table: every field optional, of its default's type, within its
    UPPER_BOUNDS (`given`: fields already read)."""
    values = dict(given or {})
    prefix = table.key_path.rsplit(".", 1)[-1]          # "learning.ddpg" -> "ddpg"
    for name in cls.__dataclass_fields__:
        if name in values:
            continue
        default = getattr(defaults, name)
        kind = bool if isinstance(default, bool) else int if isinstance(default, int) else float
        check = (checks or {}).get(name)
        key = f"{prefix}.{name}"
        values[name] = table.take(name, kind, default, _bounded(key, check) if key in UPPER_BOUNDS else check)
    table.done()
    return cls(**values)


def _actions(table: TomlTable, scenario: Scenario) -> tuple[ActionSpec, ...]:
    raw = table.take("actions", list, None)
    if raw is None:
        return PAPER_ACTIONS
    if not raw:
        raise table.error("actions", "needs at least one action")
    actions = []
    names = {c.name for c in scenario.components}
    instances = ", ".join(sorted(names))
    for i, item in enumerate(raw):
        key = f"actions[{i}]"
        if not isinstance(item, dict):
            raise table.error(key, 'expected a table { input = "cpg.mu", low = 0.5, high = 3.0 }')
        entry = TomlTable(item, table.path, table.key(key))
        name = entry.take("input", str, check=lambda v: None if v.count(".") == 1 and v.split(".")[0] in names
                          else f"must be 'instance.input' with an instance of the scenario ({instances})")
        low = entry.take("low", float, check=lambda v: None if math.isfinite(v) else "must be finite")
        high = entry.take("high", float, check=lambda v, low=low: None if math.isfinite(v) and v > low
                          else f"must be finite and above low ({low})")
        entry.done()
        actions.append(ActionSpec(name, low, high))
    if len({a.input for a in actions}) != len(actions):
        raise table.error("actions", "names an input twice")
    return tuple(actions)


def parse_learning(scenario: Scenario) -> LearningConfig:
    """The scenario's [learning] table (defaults for whatever it leaves out)."""
    table = TomlTable(scenario.learning, str(scenario.path), "learning")
    d = LearningConfig()
    actions = _actions(table, scenario)
    period = table.take("action_period", float, d.action_period_s, _bounded("action_period", _positive))
    step_s = scenario.experiment.step_s
    per_action = round(period / step_s)
    if per_action < 1 or abs(per_action * step_s - period) > 1e-9 * max(1.0, period):
        raise table.error("action_period", f"{period:g} s must be a whole number (at least 1) of the scenario's "
                                           f"{step_s:g} s communication steps")
    steps = table.take("episode_steps", int, d.episode_steps, _bounded("episode_steps", _at_least(1)))
    if steps * per_action > MAX_COMMUNICATION_STEPS:
        raise table.error("episode_steps", f"{steps} actions of {per_action} communication steps each are "
                                           f"{steps * per_action:.3g} steps per episode; at most "
                                           f"{MAX_COMMUNICATION_STEPS:.0e}, a run's bound")
    episodes = table.take("episodes", int, d.episodes, _bounded("episodes", _at_least(1)))
    workers = table.take("workers", int, d.workers, lambda v: None if 1 <= v <= 256 else "must be 1 to 256")
    realised = table.take("realised_phase", bool, d.realised_phase)
    every = table.take("checkpoint_every", int, d.checkpoint_every, _at_least(1))
    evaluate_every = table.take("evaluate_every", int, d.evaluate_every, _at_least(0))
    non_negative = {name: (lambda v: None if v >= 0 else "must not be negative")
                    for name in ("kv_per_m", "ke", "joint_speed_cost", "torque_cost", "orientation_cost",
                                 "height_cost")}
    non_negative |= {"cost_joint_speed_rad_per_s": _positive, "cost_joint_torque_nm": _positive}
    reward = _numbers(table.table("reward"), RewardConfig, d.reward, non_negative)
    safety = _numbers(table.table("safety"), SafetyConfig, d.safety,
                      {"max_joint_speed_rad_per_s": _positive, "max_joint_torque_nm": _positive,
                       "max_roll_rad": _positive})
    reset = _numbers(table.table("reset"), ResetConfig, d.reset,
                     {n: (lambda v: None if v >= 0 else "must not be negative")
                      for n in ResetConfig.__dataclass_fields__})
    ddpg_table = table.table("ddpg")
    hidden = ddpg_table.take("hidden", list, list(d.ddpg.hidden),
                             lambda v: None if v and all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x
                                                         <= 4096 for x in v) else "must be a list of widths 1..4096")
    ddpg = _numbers(ddpg_table, DdpgConfig, d.ddpg,
                    {"actor_lr": _positive, "critic_lr": _positive, "tau": lambda v: None if 0 < v <= 1 else
                     "must be in (0, 1]", "gamma": lambda v: None if 0 <= v < 1 else "must be in [0, 1)",
                     "batch_size": _at_least(1), "buffer_size": _at_least(1), "learning_starts": _at_least(0),
                     "updates_per_step": _at_least(0), "exploration_noise": lambda v: None if v >= 0 else
                     "must not be negative"}, given={"hidden": tuple(hidden)})
    if ddpg.batch_size > ddpg.buffer_size:
        raise table.error("ddpg.batch_size", f"{ddpg.batch_size} is more than the replay buffer holds "
                                             f"(ddpg.buffer_size = {ddpg.buffer_size})")
    table.done()
    return LearningConfig(actions, period, steps, episodes, workers, realised, every, evaluate_every, reward, safety,
                          reset, ddpg)
