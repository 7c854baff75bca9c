"""The robot README's gait-by-terrain table (15 runs of 20 s) reproduces its committed reference
(scenarios/reference/gait_terrain.json)."""

from __future__ import annotations

import json

import pytest

from bench import reference_results as ref
from tests.fmu.test_reference_results import numbers_differ


@pytest.mark.slow
def test_every_gait_on_every_terrain_reproduces_its_reference(cpg_fmu_path, robot_fmu_path):
    expected = json.loads(ref.GAIT_TERRAIN.read_text())
    actual = json.loads(json.dumps(ref.gait_terrain(expected["stop_s"])))
    if ref.same_toolchain(actual["toolchain"], expected["toolchain"]):
        differ = numbers_differ(expected["speeds"], actual["speeds"], ref.SAME_BUILD_RTOL)
    else:
        def whole(table: dict) -> dict:
            return {t: {g: (v["whole_cm_per_s"], v["fell"]) for g, v in row.items()} for t, row in table.items()}
        differ = numbers_differ(whole(expected["speeds"]), whole(actual["speeds"]), ref.OTHER_BUILD_RTOL)
    assert differ == [], differ[:5]
