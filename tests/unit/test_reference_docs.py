"""The docs' scenario tables are written from the committed reference results (scenarios/reference/), and the
references belong to the scenario files as they are now."""

from __future__ import annotations

import hashlib
import json

import pytest

from bench import reference_results as ref


def test_every_shipped_scenario_has_a_reference_of_its_current_file():
    for path in ref.shipped_run_scenarios():
        reference = json.loads(ref.reference_path(path).read_text())
        assert reference["scenario_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest(), (
            f"{path.name} changed since its reference was made: python -m bench.reference_results")
    names = {p.stem for p in ref.shipped_run_scenarios()}
    assert len(names) >= 9 and {p.stem for p in ref.REFERENCE_DIR.glob("*.json")} == names | {"gait_terrain"}


@pytest.mark.parametrize("document, marker", [(d, m) for d, tables in ref.DOCUMENTS.items() for m in tables])
def test_each_documented_table_is_the_one_the_references_give(document, marker):
    assert ref.documented_table(document, marker) == ref.DOCUMENTS[document][marker](), (
        f"{document.name}: the {marker} table differs from scenarios/reference/: "
        "python -m bench.reference_results --tables")


def test_a_references_main_metrics_are_its_robots():
    """`metrics` is the first instance's (the robot's) entry of `components`: the two copies agree in every file."""
    for name, reference in ref.committed_references().items():
        assert reference["metrics"] == next(iter(reference["components"].values())), name


def test_the_table_shows_each_region_of_a_course():
    """A course's row carries every region the robot reached (a change of the renderer that drops them fails)."""
    table = ref.scenario_table(ref.committed_references())
    row = next(line for line in table.splitlines() if line.startswith("| `hill_course` "))
    assert row.count(" from x = ") >= 4
