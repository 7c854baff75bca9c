"""The shipped learn_* scenarios train at their terrain's converged sub-step, or at a coarser one only where the
committed learner's-view study (bench/learning_substep.py) says it is good for training."""

from __future__ import annotations

import json

import pytest

from bench import learning_substep as ls


def test_a_learning_scenario_trains_coarser_than_its_default_only_where_the_study_allows_it():
    from cosim.scenario import load_scenario

    study = json.loads(ls.RESULTS.read_text())
    verdicts = {(row["scenario"], round(row["sub_step_s"], 9)): row for row in study["comparisons"]}
    for path in ls.learning_scenarios():
        shipped = ls.shipped_sub_step_s(load_scenario(path))
        assert study["shipped_sub_step_s"][path.stem] == pytest.approx(shipped), \
            f"{path.name}: the study was made before its sub-step changed; run python -m bench.learning_substep"
        default = ls.shipped_sub_step_s(ls.without_own_sub_step(load_scenario(path)))
        if shipped > default:
            row = verdicts.get((path.stem, round(shipped, 9)))
            assert row is not None and row["good_for_training"], f"{path.name} trains at {shipped} s unchecked"
        else:
            assert shipped == pytest.approx(default), f"{path.name}: a sub-step finer than its default"


def test_the_committed_study_was_made_on_these_fmus_scenarios_and_rules():
    study = json.loads(ls.RESULTS.read_text())
    assert study["inputs"] == ls.study_inputs(), \
        "the FMUs, a learning scenario or the study changed since it ran: python -m bench.learning_substep --json " \
        "bench/results/learning_substep.json"
