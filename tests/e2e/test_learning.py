"""Training, resume, evaluate and sweep as a user runs them: determinism, exact resume, two workers, the training
log, `hexapod evaluate` / `analyze` / `sweep`, bad [learning] sections, Ctrl-C; our DDPG on Pendulum."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import torch

from cosim.scenario import REMOVE, load_scenario, scenario_variant
from learning.checkpoint import Checkpoint
from learning.train import train
from tests.helpers import LEARN_FLAT, ROOT, hexapod, interruptible, short_learning


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return Checkpoint.load(path).learner["actor"]


def _curve(episodes: list[dict]) -> list[tuple]:
    return [(e["episode"], e["worker"], e["return"], e["steps"], e["global_step"]) for e in episodes]


@pytest.fixture(scope="module")
def four_episodes(tmp_path_factory, cpg_fmu_path, robot_fmu_path):
    out = tmp_path_factory.mktemp("train")
    return train(short_learning(), episodes=4, workers=1, out_dir=out), out


def test_a_seeded_training_is_reproducible(four_episodes, tmp_path):
    first, _ = four_episodes
    again = train(short_learning(), episodes=4, workers=1, out_dir=tmp_path)
    assert _curve(again.episodes) == _curve(first.episodes) and first.updates == again.updates > 0
    for name, value in _weights(first.final_checkpoint).items():
        assert torch.equal(value, _weights(again.final_checkpoint)[name]), name


def test_resume_continues_exactly_like_an_uninterrupted_run(four_episodes, tmp_path):
    first, out = four_episodes
    resumed = train(None, episodes=4, out_dir=tmp_path, resume=out / "checkpoint-2.safetensors")
    assert _curve(resumed.episodes) == _curve(first.episodes)
    for name, value in _weights(first.final_checkpoint).items():
        assert torch.equal(value, _weights(resumed.final_checkpoint)[name]), name


def test_two_workers_train_and_are_reproducible(tmp_path, cpg_fmu_path, robot_fmu_path):
    scenario = short_learning({"learning.ddpg.updates_per_step": 10})   # 200 updates: logged ones (every 100th)
    runs = [train(scenario, episodes=4, workers=2, out_dir=tmp_path / str(i)) for i in range(2)]
    assert {e["worker"] for e in runs[0].episodes} == {0, 1}
    assert _curve(runs[0].episodes) == _curve(runs[1].episodes)
    from learning.training_log import read_training_log

    updates = read_training_log(tmp_path / "0" / "training.mcap").updates
    # a round makes updates_per_step (10) x workers (2) updates while the workers act on the weights before them
    assert updates and {u["staleness_updates"] for u in updates} == {20}


def test_the_training_log_holds_every_episode(four_episodes):
    from learning.training_log import read_training_log

    result, out = four_episodes
    log = read_training_log(out / "training.mcap")
    metadata, episodes = log.metadata, log.episodes
    assert [e["episode"] for e in episodes] == [1, 2, 3, 4] and metadata["workers"] == "1" and not log.warnings
    assert episodes[-1]["return"] == pytest.approx(result.episodes[-1]["return"])


def test_evaluate_runs_a_checkpoint_and_writes_a_run_log(four_episodes, tmp_path):
    _, out = four_episodes
    summary = tmp_path / "evaluate.json"
    result = hexapod("evaluate", str(out / "final.safetensors"), "--out", str(tmp_path / "eval.mcap"),
                     "--json", str(summary))
    assert result.returncode == 0, result.stderr
    data = json.loads(summary.read_text())
    assert data["simulated_s"] == pytest.approx(8.0) and set(data["mean_action"]) == {"cpg.mu", "cpg.phi_hk"}
    assert data["metrics"]["duration_s"] == pytest.approx(8.0) and (tmp_path / "eval.mcap").stat().st_size > 10_000
    analyzed = hexapod("analyze", str(tmp_path / "eval.mcap"), "--json", "--out", str(tmp_path / "plots"))
    assert json.loads(analyzed.stdout)["logs"][0]["metrics"] == data["metrics"]


def test_analyze_draws_the_learning_curve_of_a_training_log(four_episodes, tmp_path):
    _, out = four_episodes
    result = hexapod("analyze", str(out / "training.mcap"), "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "learning_curve.png").stat().st_size > 10_000 and "episodes" in result.stdout


def test_sweep_on_a_2_by_2_grid(tmp_path, cpg_fmu_path, robot_fmu_path):
    report = tmp_path / "sweep.json"
    result = hexapod("sweep", str(LEARN_FLAT), "--mu", "1:2:2", "--phase=-90:90:2", "--stop-time", "2",
                     "--out", str(tmp_path), "--json", str(report))
    assert result.returncode == 0, result.stderr
    data = json.loads(report.read_text())
    assert len(data["points"]) == 4 and (tmp_path / "sweep_velocity.png").exists()
    velocity = {(p["action"]["cpg.mu"], round(np.degrees(p["action"]["cpg.phi_hk"]))): p["forward_velocity_cm_per_s"]
                for p in data["points"]}
    # the phase runs the stroke backwards at -90 deg: v(phi + 180) = -v(phi) (the gait is time-reversed)
    assert velocity[(2.0, 90)] > 1.0 and velocity[(2.0, -90)] == pytest.approx(-velocity[(2.0, 90)], rel=0.05)
    assert data["best"]["action"] == {"cpg.mu": 2.0, "cpg.phi_hk": pytest.approx(np.pi / 2)}


@pytest.mark.parametrize("stop_signal, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["ctrl-c", "sigterm"])
def test_a_stopped_sweep_ends_and_leaves_no_unpacked_fmus(tmp_path, cpg_fmu_path, robot_fmu_path, stop_signal, code):
    """A sweep's pool stopped by Ctrl-C or SIGTERM: the command ends (a worker that kept its signal to itself hung
    the pool's shutdown) with 130 or 143, and neither it nor its workers leave an unpacked FMU behind."""
    import subprocess
    import sys
    import time

    temp = tmp_path / "tmp"
    temp.mkdir()
    process = subprocess.Popen([sys.executable, "-m", "hexapod_cli", "sweep", str(LEARN_FLAT), "--mu", "1:2:2",
                                "--phase=-90:90:2", "--stop-time", "3600", "--workers", "2", "--out",
                                str(tmp_path / "sweep")], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, preexec_fn=interruptible, env={**os.environ, "TMPDIR": str(temp)})
    deadline = time.time() + 120                   # until the workers have unpacked their FMUs and run
    while len(list(temp.rglob("fmu-*"))) < 2 and time.time() < deadline:         # in the sweep's scratch folder
        time.sleep(0.1)
    time.sleep(2.0)
    assert process.poll() is None, process.communicate()
    os.kill(process.pid, stop_signal)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    assert "Traceback" not in stderr
    assert len(list(temp.rglob("fmu-*"))) == 0 and not [p for p in temp.iterdir() if p.name.startswith(
        ("fmu-", "hexapod-sweep-"))], f"left behind: {list(temp.iterdir())}"


def test_bad_learning_sections_are_named(tmp_path):
    base = load_scenario(LEARN_FLAT)
    actions = [dict(base.learning["actions"][0], input="cpx.mu"), base.learning["actions"][1]]
    for changes, message in (({"learning.episode_steps": 0}, "learning.episode_steps: must be at least 1"),
                             ({"learning.actions": actions}, "learning.actions[0].input: must be"),
                             ({"learning.ddpg.actor_lr": -1.0}, "learning.ddpg.actor_lr: must be a positive"),
                             ({"learning.reward.kv_per_m": REMOVE, "learning.reward.kv_per_n": 10.0},
                              "learning.reward.kv_per_n: unknown key")):
        path = tmp_path / "bad.toml"
        path.write_text(scenario_variant(base, changes).text)
        result = hexapod("train", str(path), "--episodes", "1", "--out", str(tmp_path / "out"))
        assert result.returncode == 1 and message in result.stderr and "Traceback" not in result.stderr, result.stderr


@pytest.mark.slow
def test_our_ddpg_solves_pendulum():
    """Mean return over 10 greedy episodes >= -250 within 20,000 steps (stable-baselines3's tuned DDPG: ~ -150)."""
    from learning.check import PENDULUM_TARGET_RETURN, check_pendulum

    result = check_pendulum(steps=20_000, seed=0)
    assert result["mean_return"] >= PENDULUM_TARGET_RETURN, result["returns"]


@pytest.mark.parametrize("stop_signal, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["ctrl-c", "sigterm"])
def test_a_stopped_training_saves_a_checkpoint_that_resumes(tmp_path, cpg_fmu_path, robot_fmu_path, stop_signal,
                                                           code):
    """`hexapod train` as a user (or a job scheduler) stops it: Ctrl-C or SIGTERM finishes the round, writes
    interrupted.safetensors and exits 130 or 143, leaving no unpacked FMU behind; the checkpoint resumes."""
    import subprocess
    import sys
    import time

    scenario = tmp_path / "short.toml"
    scenario.write_text(short_learning().text)
    out = tmp_path / "run"
    temp = tmp_path / "tmp"
    temp.mkdir()

    process = subprocess.Popen([sys.executable, "-m", "hexapod_cli", "train", str(scenario), "--episodes", "100000",
                                "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, preexec_fn=interruptible, env={**os.environ, "TMPDIR": str(temp)})
    deadline = time.time() + 120
    while not list(out.glob("checkpoint-*.safetensors")) and time.time() < deadline and process.poll() is None:
        time.sleep(0.1)
    assert process.poll() is None, process.communicate()
    os.kill(process.pid, stop_signal)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == code, stdout + stderr
    assert (out / "interrupted.safetensors").exists() and "Traceback" not in stderr
    assert not [p for p in temp.iterdir() if p.name.startswith("fmu-")], "unpacked FMU folders left behind"
    done = Checkpoint.load(out / "interrupted.safetensors").episodes
    result = hexapod("train", str(scenario), "--resume", str(out / "interrupted.safetensors"),
                     "--episodes", str(len(done) + 1),
                     "--out", str(tmp_path / "resumed"))
    assert result.returncode == 0, result.stdout + result.stderr
    # issue 19 row 10: another (or a missing) scenario and another worker count were ignored with exit 0
    crlf = tmp_path / "crlf.toml"                      # the same scenario with Windows line ends: the same data
    crlf.write_bytes(scenario.read_bytes().replace(b"\n", b"\r\n"))
    again = hexapod("train", str(crlf), "--resume", str(out / "interrupted.safetensors"), "--episodes",
                    str(len(done) + 1), "--out", str(tmp_path / "crlf-resumed"))
    assert again.returncode == 0, again.stderr
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for extra, said in (((str(LEARN_FLAT),), "is not the scenario"), ((str(tmp_path / "gone.toml"),), "no such file"),
                        ((str(fifo),), "not a regular file"),
                        ((str(scenario), "--workers", "2"), "leave --workers out"),
                        ((str(scenario), "--episodes", "1"), "episodes already")):
        refused = hexapod("train", "--resume", str(out / "interrupted.safetensors"), "--episodes", str(len(done) + 1),
                          "--out", str(tmp_path / "refused"), *extra)
        assert refused.returncode == 1 and said in refused.stderr, refused.stderr


def test_evaluate_ends_on_a_failed_step_like_the_env(four_episodes, tmp_path):
    """`hexapod evaluate --scenario`: the policy on a scenario whose physics fails at the first touchdown; the
    episode ends as an instability (as the env's does), the run is logged, the exit is 0."""
    _, out = four_episodes
    scenario = tmp_path / "failing.toml"
    scenario.write_text(short_learning({"components.robot.parameters.max_penetration": 0.00001,
                                        "experiment.max_step_halvings": 1}).text)
    summary = tmp_path / "evaluate.json"
    result = hexapod("evaluate", str(out / "final.safetensors"), "--scenario", str(scenario), "--out",
                     str(tmp_path / "eval.mcap"), "--json", str(summary))
    assert result.returncode == 0, result.stderr
    data = json.loads(summary.read_text())
    assert data["termination"].startswith("instability: ") and "penetrates" in data["termination"]
    assert data["simulated_s"] < 1.0 and data["events"][-1]["kind"] == "error"


def test_evaluate_and_the_greedy_evaluator_run_the_same_episode(four_episodes):
    """The two users of learning/period.py: `hexapod evaluate`'s controller inside run_scenario and the training's
    greedy evaluator stepping the env give the same actions from the same start."""
    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.evaluate import GreedyEvaluator, evaluate_checkpoint

    result, out = four_episodes
    _, run, mean_action, termination = evaluate_checkpoint(out / "final.safetensors", log=False)
    scenario = short_learning()
    evaluator = GreedyEvaluator(resolve(scenario), parse_learning(scenario))
    try:
        greedy = evaluator(result.learner)
    finally:
        evaluator.close()
    assert termination == greedy["termination"] and run.simulated_s == pytest.approx(greedy["steps"] * 1.0)
    for name, value in mean_action.items():
        assert value == pytest.approx(greedy["mean_action"][name], rel=1e-12, abs=1e-12), name
    assert run.main_metrics.forward_velocity_cm_per_s == pytest.approx(greedy["forward_velocity_cm_per_s"],
                                                                       rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("stop, message", [("nan", "must be finite"), ("inf", "must be finite"),
                                           ("1e-300", "less than two communication steps")])
def test_a_sweep_stop_time_out_of_bounds_is_refused(tmp_path, stop, message):
    """Issue 19 row 6: before, nan and inf were internal errors and 1e-300 reported 4e302 cm/s with exit 0."""
    result = hexapod("sweep", str(LEARN_FLAT), "--mu", "1:2:2", "--phase=0:90:2", f"--stop-time={stop}",
                     "--out", str(tmp_path / "sweep"))
    assert result.returncode == 1 and message in result.stderr and "internal error" not in result.stderr, result.stderr


def test_an_array_or_integer_input_as_an_action_is_named(tmp_path):
    base = load_scenario(LEARN_FLAT)
    for name, said in (("robot.q_ref", "is Float64[18] with causality input"), ("cpg.gait", "is Int32"),
                       ("cpg.no_such_input", "is not a variable of that FMU")):
        actions = [dict(base.learning["actions"][0], input=name), base.learning["actions"][1]]
        path = tmp_path / "bad.toml"
        path.write_text(scenario_variant(base, {"learning.actions": actions}).text)
        for command in (("train", str(path), "--episodes", "1", "--out", str(tmp_path / "out")),
                        ("sweep", str(path), "--mu", "1:2:2", "--phase=0:90:2", "--out", str(tmp_path / "sweep"))):
            result = hexapod(*command)
            assert result.returncode == 1 and "learning.actions[0].input" in result.stderr, result.stderr
            assert said in result.stderr and "internal error" not in result.stderr, result.stderr


def test_a_huge_sweep_grid_is_refused_before_it_starts(tmp_path):
    result = hexapod("sweep", str(LEARN_FLAT), "--mu", "0.5:3:1000", "--phase=-180:180:1000", "--out",
                     str(tmp_path / "sweep"))
    assert result.returncode == 1 and "1000 x 1000 = 1000000 points; at most 10000" in result.stderr, result.stderr
    assert not (tmp_path / "sweep").exists()


@pytest.mark.parametrize("command", ["train", "sweep"])
def test_an_out_that_is_a_file_is_named(tmp_path, command):
    """Issue 19 row 8: sweep --out naming a file was an internal error (FileExistsError)."""
    existing = tmp_path / "afile"
    existing.write_text("kept")
    extra = ("--episodes", "1") if command == "train" else ("--mu", "1:2:2", "--phase=0:90:2", "--stop-time", "0.1")
    result = hexapod(command, str(LEARN_FLAT), *extra, "--out", str(existing))
    assert result.returncode == 1 and "output folder is an existing file" in result.stderr, result.stderr
    assert existing.read_text() == "kept"
