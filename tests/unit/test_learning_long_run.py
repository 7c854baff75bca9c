"""The long run's reading (learning-rigor issue, item 5) on a made-up run: first at the level, the stay, the
collapses after it, the torque endings; and its newest checkpoint is the one of the most episodes, not the last
name in text order."""

from __future__ import annotations

from bench import learning_long_run as long_run


def _run(scores: list[float], terminations: list[str]) -> dict:
    greedy = [{"block": 10 * (k + 1), "completed": True, "settled_velocity_cm_per_s": v}
              for k, v in enumerate(scores)]
    return {"task": "t", "seed": 1, "blocks": 10 * len(scores), "block_steps": 200, "workers": 2,
            "evaluate_every_blocks": 10, "wall_s": 7200.0, "greedy": greedy,
            "training": [{"episode": k + 1, "termination": t} for k, t in enumerate(terminations)]}


def test_the_long_run_reading_follows_from_its_greedy_episodes():
    run = _run([1, 9.6, 2, 4, 9.7, 9.8, 9.9], ["joint torque"] * 3 + [""] * 60 + ["fall"])
    s = long_run.summarise(run, reference_cm_per_s=10.0)
    assert s["first_at_level_block"] == 20
    assert s["stays_at_level_from_block"] == 50                 # 9.7, 9.8, 9.9 to the end, at or above 9.5
    assert s["greedy_below_half_after_first_at_level"] == 2       # 2 and 4, both after episode 20
    assert (s["best_greedy_cm_per_s"], s["last_greedy_cm_per_s"]) == (9.9, 9.9)
    assert s["training_episodes_ending_on_torque"] == 3 and s["training_episodes"] == 64
    text = long_run.markdown("t", run, s)
    assert "block 20" in text and "from block 50" in text and "3 of 64" in text


def test_a_long_run_without_a_greedy_episode_is_refused():
    import pytest

    with pytest.raises(ValueError, match="no greedy episode"):
        long_run.summarise(_run([], []), reference_cm_per_s=10.0)


def test_a_run_that_falls_off_at_the_end_never_stays():
    s = long_run.summarise(_run([1, 2, 9.6, 3], [""] * 40), reference_cm_per_s=10.0)
    assert s["first_at_level_block"] == 30 and s["stays_at_level_from_block"] is None
    assert "from never" in long_run.markdown("t", _run([1, 2, 9.6, 3], [""] * 40), s)


def test_the_newest_checkpoint_is_the_one_of_the_most_steps(tmp_path, monkeypatch):
    """By block number for checkpoint-B (not text order, not the policy file beside it); by the steps they hold for
    interrupted and final, which win a tie (an interrupted run saved at a checkpoint's block)."""
    from learning import checkpoint

    for block in (50, 100, 1000, 150):
        (tmp_path / f"checkpoint-{block}.safetensors").write_bytes(b"")
        (tmp_path / f"checkpoint-{block}.policy.safetensors").write_bytes(b"")
    assert long_run.newest_checkpoint(tmp_path).name == "checkpoint-1000.safetensors"
    (tmp_path / "interrupted.safetensors").write_bytes(b"")
    held = {"interrupted.safetensors": 1000 * 200}
    monkeypatch.setattr(checkpoint.Checkpoint, "load",
                        staticmethod(lambda path: type("C", (), {"global_step": held[path.name]})()))
    assert long_run.newest_checkpoint(tmp_path).name == "interrupted.safetensors"      # the tie
    held["interrupted.safetensors"] = 999 * 200
    assert long_run.newest_checkpoint(tmp_path).name == "checkpoint-1000.safetensors"
    assert long_run.newest_checkpoint(tmp_path / "nothing") is None
