"""The `[learning]` key table of docs/scenarios.md, written from the config's own dataclasses: the keys and their
defaults come from config.py (so they cannot drift), the type and meaning of each from `MEANINGS` here.

    python -m learning.config_docs      # rewrite the table in docs/scenarios.md
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from components import doc_blocks
from learning.config import PAPER_ACTIONS, UPPER_BOUNDS, LearningConfig

DOCUMENT = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
MARKER = "learning-keys"
#: Top-level keys whose field carries a unit suffix in the dataclass.
FIELD_OF_KEY = {"action_period": "action_period_s"}
#: Key -> (type, meaning). Every key `parse_learning` reads has one (a test checks both directions).
MEANINGS: dict[str, tuple[str, str]] = {
    "actions": ("array of `{ input, low, high }`", "eq. (22): inputs of the scenario's FMU instances the policy sets, "
                "each scaled from [-1, 1] to [low, high]; a range of a whole circle is averaged on the circle in "
                "summaries. Any input may be named (`cpg.mu_body`, `cpg.omega`, `cpg.steer`)"),
    "action_period": ("number (s) > 0", "an action is held this long (the paper's sampling time); a whole number "
                      "(at least 1) of `experiment.step`s; `episode_steps` of them at most 10^8 steps, a run's "
                      "bound"),
    "episode_steps": ("integer >= 1", "actions per episode (Sec. 5.1)"),
    "episodes": ("integer >= 1", "training episodes (Sec. 5.1); `hexapod train --episodes` overrides"),
    "workers": ("integer 1..256", "rollout workers (processes, or Ray actors with `--backend ray`); `--workers` "
                "overrides"),
    "realised_phase": ("boolean", "observe the legs' actual hip-knee phase (it lags the action: about 1.4 s with "
                       "the CPG's limb relock, minutes without)"),
    "checkpoint_every": ("integer >= 1", "episodes between checkpoints"),
    "evaluate_every": ("integer >= 0", "a greedy (noise-free) episode after every n-th; 0: none"),
    "reward.kv_per_m": ("number >= 0", "eq. (23): weight of the forward displacement over the period"),
    "reward.ke": ("number >= 0", "eq. (23): weight of the integral of abs(tau . qdot) + sum tau^2 over the period"),
    "reward.joint_speed_cost": ("number >= 0", "Table 6: squared excess of the period's peak joint speed over "
                                "`reward.cost_joint_speed_rad_per_s`"),
    "reward.torque_cost": ("number >= 0", "Table 6: squared excess of the period's peak joint torque over "
                           "`reward.cost_joint_torque_nm` (5: the largest weight, by tens, that keeps the "
                           "reward's best fixed action on sand paper the fastest one; `learning/config.py`)"),
    "reward.cost_joint_speed_rad_per_s": ("number > 0", "Table 6's maximum joint speed, where its cost starts: the "
                                          "servo's no-load speed at 7.4 V (below Table 7's event, 1.25 x)"),
    "reward.cost_joint_torque_nm": ("number > 0", "Table 6's maximum torque, where its cost starts: the servo's "
                                    "stall torque (below Table 7's event, 1.25 x)"),
    "reward.orientation_cost": ("number >= 0", "Table 6: roll^2 + (pitch - slope)^2 + yaw^2 at the period's end"),
    "reward.yaw_in_orientation": ("boolean", "the heading (yaw against +x) in the orientation cost, as Table 6's "
                                  "whole orientation; false: roll and pitch only"),
    "reward.height_cost": ("number >= 0", "Table 6: (z - z_0)^2 at the period's end"),
    "reward.terminal": ("number", "Table 7: added to the step a safety event ends"),
    "safety.max_joint_speed_rad_per_s": ("number > 0", "1.25 x the servo's no-load speed at 7.4 V"),
    "safety.max_joint_torque_nm": ("number > 0", "1.25 x its stall torque"),
    "safety.max_roll_rad": ("number > 0", "roll or pitch against the terrain"),
    "safety.min_leg_clearance_m": ("number", "adjacent legs' links closer than this end the episode (the model has "
                                   "no leg-leg collision)"),
    "safety.fall": ("boolean", "a body corner on the ground ends the episode"),
    "reset.phase_noise_deg": ("number >= 0", "each oscillator's start phase off the gait's pattern (normal, sd)"),
    "reset.base_height_noise_m": ("number >= 0", "start height off the standing height (uniform, +-)"),
    "reset.base_yaw_noise_deg": ("number >= 0", "start heading (uniform, +-)"),
    "ddpg.actor_lr": ("number > 0", "Adam step size of the actor (the paper's 0.005 saturates: `learning/README.md`)"),
    "ddpg.critic_lr": ("number > 0", "Adam step size of the critic (Sec. 5.1)"),
    "ddpg.gamma": ("number in [0, 1)", "discount"),
    "ddpg.tau": ("number in (0, 1]", "soft target update"),
    "ddpg.batch_size": ("integer >= 1", "minibatch, at most `ddpg.buffer_size`"),
    "ddpg.buffer_size": ("integer >= 1", "replay buffer"),
    "ddpg.hidden": ("array of widths 1..4096", "the hidden layers of actor and critic"),
    "ddpg.exploration_noise": ("number >= 0", "Gaussian action noise, sd in units of the normalised action"),
    "ddpg.learning_starts": ("integer >= 0", "random steps before the first update"),
    "ddpg.updates_per_step": ("integer >= 0", "updates per environment step (per worker)"),
}


def default_keys(config: LearningConfig | None = None) -> dict[str, object]:
    """Every key of the section with its default, as the dataclasses hold it."""
    config = config or LearningConfig()
    keys: dict[str, object] = {}
    for item in dataclasses.fields(config):
        value = getattr(config, item.name)
        key = next((k for k, f in FIELD_OF_KEY.items() if f == item.name), item.name)
        if dataclasses.is_dataclass(value):
            keys.update({f"{key}.{sub.name}": getattr(value, sub.name) for sub in dataclasses.fields(value)})
        else:
            keys[key] = value
    return keys


def _default_text(key: str, value: object) -> str:
    if key == "actions" and value == PAPER_ACTIONS:
        return "`cpg.mu` 0.5..3, `cpg.phi_hk` -pi..pi"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        degrees = math.degrees(value)
        return f"{value:.4g}" + (f" ({degrees:.4g} deg)" if key.endswith("_rad") else "")
    if isinstance(value, tuple):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, int) and value >= 10**5 else str(value)


def keys_table() -> str:
    """The markdown table: key, type, default (from config.py), meaning."""
    lines = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for key, value in default_keys().items():
        kind, meaning = MEANINGS[key]
        if key in UPPER_BOUNDS:
            bound, reason = UPPER_BOUNDS[key]
            text = f"{bound:.4g}" if isinstance(bound, float) else str(bound)
            meaning += f". At most {text}{' in magnitude' * key.startswith('reward.')} ({reason})"
        lines.append(f"| `{key}` | {kind} | {_default_text(key, value)} | {meaning} |")
    return "\n".join(lines)


def documented_table() -> str | None:
    return doc_blocks.block(DOCUMENT, "generated", MARKER)


def main() -> int:
    DOCUMENT.write_text(doc_blocks.replace(DOCUMENT.read_text(), "generated", MARKER, keys_table()))
    print(f"table written: {DOCUMENT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
