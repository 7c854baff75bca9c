"""Shared by the tests: the command line as a user types it, and a minimal two-component scenario."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

from cosim.scenario import Scenario, load_scenario, scenario_variant

ROOT = Path(__file__).resolve().parents[1]
LEARN_FLAT = ROOT / "scenarios" / "learn_tripod_flat.toml"
#: learn_tripod_flat made quick: short episodes, an early start of the updates, checkpoints every 2 episodes
SHORT_LEARNING = {"learning.episode_steps": 8, "learning.ddpg.learning_starts": 12, "learning.ddpg.batch_size": 8,
                  "learning.checkpoint_every": 2, "learning.evaluate_every": 0}
#: the learning scenario's randomised starts switched off
NO_RESET_NOISE = {"learning.reset.phase_noise_deg": 0.0, "learning.reset.base_height_noise_m": 0.0,
                  "learning.reset.base_yaw_noise_deg": 0.0}

#: The CPG driving the robot on flat ground, nothing else set.
MINIMAL_SCENARIO = """[experiment]
stop = 1.0
[components.cpg]
fmu = "cpg"
[components.robot]
fmu = "robot"
terrain = "flat"
[[connections]]
from = "cpg.q_ref"
to = "robot.q_ref"
"""


def short_learning(changes: dict[str, object] | None = None) -> Scenario:
    """learn_tripod_flat with SHORT_LEARNING and any other changes (dotted key paths, scenario_variant)."""
    return scenario_variant(load_scenario(LEARN_FLAT), {**SHORT_LEARNING, **(changes or {})})


def hexapod(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """`hexapod ARGS` in the project folder (through `python -m hexapod_cli`, the same entry point)."""
    return subprocess.run([sys.executable, "-m", "hexapod_cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout)


def interruptible() -> None:
    """preexec_fn of a child that a test sends Ctrl-C: SIGINT back to its default, so Python raises
    KeyboardInterrupt on it (a shell without job control starts background jobs with SIGINT ignored, and a child
    inherits that: pytest run with `&`)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def log_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of an MCAP log by topic: (log time, data), to compare two logs message for message."""
    from mcap.reader import make_reader

    topics: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            topics.setdefault(channel.topic, []).append((message.log_time, message.data))
    return topics
