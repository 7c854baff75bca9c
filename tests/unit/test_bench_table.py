"""The README's bench table is the rendering of the committed bench report, whose ratios and verdicts follow from
its own numbers (bench/readme_table.py)."""

from __future__ import annotations

import json

import pytest

from bench import readme_table, suite
from bench.figures import Figure
from components import doc_blocks


def _report() -> dict:
    return json.loads(readme_table.REPORT.read_text())


def test_the_readme_table_is_the_committed_report():
    block = doc_blocks.block(readme_table.README, readme_table.KIND, readme_table.MARKER)
    assert block is not None, "README.md has no bench table block"
    assert block.strip() == readme_table.markdown_table(_report()).strip(), \
        "README's bench table differs from bench/results/bench.json: run python -m bench.readme_table"


def test_the_readme_substep_table_is_the_committed_study():
    block = doc_blocks.block(readme_table.README, readme_table.KIND, readme_table.SUBSTEP_MARKER)
    assert block is not None, "README.md has no learning sub-step block"
    study = json.loads(readme_table.SUBSTEP_STUDY.read_text())
    assert block.strip() == readme_table.substep_table(study).strip(), \
        "README's sub-step table differs from bench/results/learning_substep.json: run python -m bench.readme_table"


def test_the_report_is_one_full_run_and_its_verdicts_follow_from_its_numbers():
    """A report edited by hand (a figure changed, its ratio or verdict not) or a partial run fails here."""
    report = _report()
    assert not report["quick"], "the README's table comes from a full run, not --quick"
    assert report["groups"] == [g.name for g in suite.GROUPS], "the README's table comes from every group"
    for saved in report["figures"]:
        figure = Figure(saved["name"], saved["ours"], saved["baseline"], saved["baseline_name"], saved["unit"],
                        saved["target"], tuple(saved["spread"]) if saved["spread"] else None)
        assert figure.ratio == pytest.approx(saved["ratio"], rel=1e-12), saved["name"]
        assert (figure.met, figure.below_noise) == (saved["met"], saved["below_noise"]), saved["name"]


def _figure(report: dict, name_start: str) -> dict:
    return next(f for f in report["figures"] if f["name"].startswith(name_start))


def test_the_readme_argument_against_100x_holds_in_the_committed_report():
    """README: ten bare robot steps take longer than a communication step at 100x (100 us), and the paper's
    schedule at two workers running at the bare step's speed is still above 30 min. A report from a machine where
    either is false fails here, and the README's paragraph must change with it."""
    report = _report()
    bare_us = _figure(report, "robot FMU per 1 ms sub-step, stepped from C")["baseline"]
    assert 10 * bare_us > 100.0, "ten bare steps fit in 100 us on this report's machine: the README's argument fails"
    env_steps = 1400 * 200 + 140 * 200                 # the schedule with a 200-step greedy episode every 10th
    wall_at_bare_speed_min = env_steps * 100 * 10 * bare_us * 1e-6 / 2 / 60     # 1 s = 100 steps of 10 bare steps
    assert wall_at_bare_speed_min > 30.0, "the schedule fits in 30 min at the bare step's speed"
