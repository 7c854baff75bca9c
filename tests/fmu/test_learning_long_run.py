"""The long run resumes (learning-rigor issue, item 5): a schedule cut after its first checkpoint and run again
continues from that checkpoint to its end, and its file holds every training episode and every greedy one."""

from __future__ import annotations

import dataclasses

from bench import learning_long_run as long_run
from bench.learning_tasks import Task

TINY = {"learning.episode_steps": 3, "learning.ddpg.learning_starts": 3, "learning.ddpg.batch_size": 3,
        "learning.checkpoint_every": 2, "learning.action_period": 0.2}


def test_a_long_run_cut_short_resumes_from_its_newest_checkpoint(monkeypatch, tmp_path, cpg_fmu_path,
                                                                  robot_fmu_path):
    tiny = Task("sand_paper_omega3.14", "learn_tripod_sand_paper", 3.14, changes=TINY)
    monkeypatch.setattr(long_run, "task", lambda name: dataclasses.replace(tiny, name=name))
    monkeypatch.setattr(long_run, "RUNS_DIR", tmp_path)
    monkeypatch.setattr(long_run, "EVALUATE_EVERY", 2)
    first = long_run.train_long("sand_paper_omega3.14", episodes=3, workers=1)     # a checkpoint at 2
    assert [r["episode"] for r in first["training"]] == [1, 2, 3]
    folder = tmp_path / "sand_paper_omega3.14"
    assert long_run.newest_checkpoint(folder).name == "final.safetensors"          # 3 episodes
    (folder / "final.safetensors").unlink()                                         # as if killed after 2
    assert long_run.newest_checkpoint(folder).name == "checkpoint-2.safetensors"
    whole = long_run.train_long("sand_paper_omega3.14", episodes=5, workers=1)     # resumes at checkpoint-2
    assert [r["episode"] for r in whole["training"]] == [1, 2, 3, 4, 5]
    assert whole["training"][:2] == first["training"][:2]          # the checkpoint's history, unchanged
    assert [g["episode"] for g in whole["greedy"]] == [2, 4]
    assert all(g["steps"] == 3 for g in whole["greedy"])
    again = long_run.train_long("sand_paper_omega3.14", episodes=5, workers=1)     # finished: from final
    assert again["training"] == whole["training"] and again["greedy"] == whole["greedy"]
