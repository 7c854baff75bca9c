"""docs/scenarios.md's [learning] key table is the one learning/config_docs.py writes from config.py, and it
names exactly the keys parse_learning reads."""

from __future__ import annotations

import dataclasses

import pytest

from components.errors import ScenarioError
from cosim.scenario import load_scenario, scenario_variant
from learning import config_docs
from learning.config import parse_learning
from tests.helpers import LEARN_FLAT


def test_the_documented_table_is_the_generated_one():
    assert config_docs.documented_table() == config_docs.keys_table(), "python -m learning.config_docs"


def test_every_key_read_is_documented_and_every_documented_key_is_read():
    assert set(config_docs.MEANINGS) == set(config_docs.default_keys())
    section: dict[str, object] = {}
    for key, value in config_docs.default_keys().items():     # each key set to its default, in its table
        *tables, leaf = key.split(".")
        target = section
        for table in tables:
            target = target.setdefault(table, {})
        target[leaf] = [dataclasses.asdict(a) for a in value] if key == "actions" else (
            list(value) if isinstance(value, tuple) else value)
    scenario = scenario_variant(load_scenario(LEARN_FLAT), {"learning": section})
    assert parse_learning(scenario) == parse_learning(scenario_variant(scenario, {"learning": {}}))
    with pytest.raises(ScenarioError, match="learning.reward.kv_per_n: unknown key"):
        parse_learning(scenario_variant(scenario, {"learning.reward.kv_per_n": 1.0}))
