"""cosim.scenario.scenario_variant, the one way code changes a scenario: values set and removed by key path,
tables made on the way, the base's path kept, and every mistake refused as in a file."""

from __future__ import annotations

import pytest

from components.errors import ScenarioError
from cosim.scenario import REMOVE, load_scenario, parse_scenario, scenario_variant
from tests.helpers import LEARN_FLAT, ROOT

FLAT = ROOT / "scenarios" / "tripod_flat.toml"


def test_values_are_set_tables_made_and_the_path_kept():
    base = load_scenario(FLAT)
    variant = scenario_variant(base, {"experiment.stop": 2.0, "components.robot.parameters.sub_step": 0.002,
                                      "components.cpg.parameters.k": 0.2}, name="short")
    assert variant.experiment.stop_s == 2.0 and variant.name == "short" and variant.path == base.path
    robot, cpg = variant.components[1], variant.components[0]
    assert robot.parameters == {**base.components[1].parameters, "sub_step": 0.002} and cpg.parameters == {"k": 0.2}
    assert variant.connections == base.connections and variant.logging == base.logging
    assert parse_scenario(variant.text, str(base.path)) == variant           # the text is the variant itself
    assert variant.text.startswith(f"# variant of {base.path}: experiment.stop = 2.0")


def test_a_key_is_removed_and_a_missing_one_cannot_be():
    base = load_scenario(LEARN_FLAT)
    variant = scenario_variant(base, {"learning.reward.kv_per_m": REMOVE})
    assert "kv_per_m" not in variant.learning["reward"] and "ke" in variant.learning["reward"]
    with pytest.raises(ScenarioError, match=r"learning\.reward\.nothing: cannot be removed"):
        scenario_variant(base, {"learning.reward.nothing": REMOVE})


@pytest.mark.parametrize("changes, message", [
    ({"experiment.stpo": 2.0}, r"experiment\.stpo: unknown key 'stpo' \(did you mean 'stop'\?\)"),
    ({"experiment.stop": -1.0}, r"experiment\.stop: must be after start"),
    ({"name.first": "x"}, r"name: is not a table; cannot set name\.first"),
    ({"experiment..stop": 1.0}, r"experiment\.\.stop: is not a dotted key path"),
    ({"components.robto.parameters.sub_step": 0.002}, r"components\.robto\.fmu: is missing"),
])
def test_mistakes_are_refused_with_their_key_path(changes, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_variant(load_scenario(FLAT), changes)


def test_the_base_is_not_changed():
    base = load_scenario(LEARN_FLAT)
    actions = base.learning["actions"]
    scenario_variant(base, {"learning.actions": [dict(actions[0], low=1.0)]})
    assert base.learning["actions"] == actions and base.learning["actions"][0]["low"] == 0.5
