"""The long run resumes exactly (learning-rigor issue, item 5): a schedule cut after a checkpoint and run again
continues from it to the same training episodes and greedy episodes as one run straight through; a finished run
run again trains nothing."""

from __future__ import annotations

import dataclasses

from bench import learning_long_run as long_run
from bench.learning_tasks import Task

TINY = {"learning.episode_steps": 3, "learning.ddpg.learning_starts": 3, "learning.ddpg.batch_size": 3,
        "learning.action_period": 0.2}


def _without_clock(run: dict) -> dict:
    return {**run, "wall_s": None, "training": [{k: v for k, v in r.items() if k != "wall_s"}
                                                for r in run["training"]]}


def test_a_long_run_cut_short_resumes_to_the_same_run(monkeypatch, tmp_path, cpg_fmu_path, robot_fmu_path):
    tiny = Task("sand_paper_omega3.14", "learn_tripod_sand_paper", 3.14, changes=TINY)
    monkeypatch.setattr(long_run, "task", lambda name: dataclasses.replace(tiny, name=name))
    monkeypatch.setattr(long_run, "EVALUATE_EVERY", 2)
    monkeypatch.setattr(long_run, "CHECKPOINT_EVERY", 2)
    monkeypatch.setattr(long_run, "RUNS_DIR", tmp_path / "straight")
    straight = long_run.train_long("sand_paper_omega3.14", blocks=6, workers=1)
    assert [g["block"] for g in straight["greedy"]] == [2, 4, 6]
    assert sum(r["steps"] for r in straight["training"]) == 6 * 3

    monkeypatch.setattr(long_run, "RUNS_DIR", tmp_path / "cut")
    long_run.train_long("sand_paper_omega3.14", blocks=5, workers=1)
    folder = tmp_path / "cut" / "sand_paper_omega3.14"
    assert long_run.newest_checkpoint(folder, 3).name == "final.safetensors"          # 5 blocks
    (folder / "final.safetensors").unlink()                                            # as if killed after 4
    assert long_run.newest_checkpoint(folder, 3).name == "checkpoint-4.safetensors"
    resumed = long_run.train_long("sand_paper_omega3.14", blocks=6, workers=1)
    assert _without_clock(resumed) == _without_clock(straight)
    again = long_run.train_long("sand_paper_omega3.14", blocks=6, workers=1)           # finished: from final
    assert _without_clock(again) == _without_clock(straight)
