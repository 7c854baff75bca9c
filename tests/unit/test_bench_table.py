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
