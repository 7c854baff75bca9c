"""The learning benchmark's tasks (learning-rigor issue, item 1): the shipped `learn_*` scenarios at both readings
of the CPG frequency the paper gives (Sec. 3: omega = 3.14 rad/s; Sec. 5.1: a 1 s cycle, omega = 6.28), and the
extended actions on flat ground (the hip amplitude and the frequency too), with flat ground at the paper's two
actions kept as the easy control.

A task is a scenario variant and a way to score a greedy episode; nothing here runs a simulation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

from cosim.scenario import Scenario, load_scenario, scenario_variant

ROOT = Path(__file__).resolve().parents[1]
#: Committed results of the learning benchmark: DIR/<task>/reference.json, DIR/<task>/<learner>/seed<k>.json.
RESULTS_DIR = ROOT / "bench" / "results" / "learning"

EXTENDED_ACTIONS = (
    {"input": "cpg.mu", "low": 0.5, "high": 3.0},
    {"input": "cpg.phi_hk", "low": -math.pi, "high": math.pi},
    {"input": "cpg.mu_body", "low": 0.5, "high": 1.5},
    {"input": "cpg.omega", "low": 3.14, "high": 6.28},
)
#: The CPG's own defaults (components/cpg/README.md): what a user gets without learning.
CPG_DEFAULT = {"cpg.mu": 2.0, "cpg.phi_hk": math.pi / 2, "cpg.mu_body": 1.0}


@dataclass(frozen=True)
class Task:
    """One learning task: a shipped scenario at a CPG frequency, optionally with the extended actions."""

    name: str
    scenario: str                          #: the shipped scenario's file stem
    omega_rad_per_s: float                 #: the CPG frequency (with the extended actions: the default's)
    extended: bool = False
    changes: dict[str, object] = field(default_factory=dict)

    def variant(self, seed: int, episodes: int | None = None) -> Scenario:
        """The task's scenario with `seed`, a greedy evaluation after every episode."""
        edits: dict[str, object] = {"components.cpg.inputs.omega": self.omega_rad_per_s, "seed": seed,
                                    "learning.evaluate_every": 1, **self.changes}
        if self.extended:
            edits["learning.actions"] = [dict(a) for a in EXTENDED_ACTIONS]
        if episodes is not None:
            edits["learning.episodes"] = episodes
        return scenario_variant(load_scenario(ROOT / "scenarios" / f"{self.scenario}.toml"), edits,
                                name=f"{self.name}_seed{seed}")

    def default_action(self) -> dict[str, float]:
        """The CPG default as values of this task's action inputs (the frequency: the task's own)."""
        values = {**CPG_DEFAULT, "cpg.omega": self.omega_rad_per_s}
        inputs = [a["input"] for a in EXTENDED_ACTIONS] if self.extended else ["cpg.mu", "cpg.phi_hk"]
        return {name: values[name] for name in inputs}


def _tasks() -> dict[str, Task]:
    tasks = [Task("flat_extended", "learn_tripod_flat", 3.14, extended=True)]
    for stem, short in (("learn_tripod_flat", "flat"), ("learn_tripod_sand_paper", "sand_paper"),
                        ("learn_tripod_soft_sand", "soft_sand"), ("learn_quadruped_up_slope", "quadruped_slope")):
        for omega in (3.14, 6.28):
            tasks.append(Task(f"{short}_omega{omega:g}", stem, omega))
    return {t.name: t for t in tasks}


TASKS = _tasks()


@functools.cache
def task_actions(name: str) -> tuple:
    """The task's action specs (learning.config.ActionSpec), parsed once per process."""
    from learning.config import parse_learning

    return parse_learning(task(name).variant(1)).actions


def task(name: str) -> Task:
    try:
        return TASKS[name]
    except KeyError:
        raise KeyError(f"no task {name!r}; the tasks are: {', '.join(TASKS)}") from None
