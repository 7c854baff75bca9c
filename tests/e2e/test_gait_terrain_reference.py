"""The robot README's gait-by-terrain table (15 runs of 20 s per leg mapping) reproduces its committed reference
(scenarios/reference/gait_terrain.json); the Cartesian mapping's claims in the leg-mapping README hold on it."""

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
        def whole(tables: dict) -> dict:
            return {m: {t: {g: (v["whole_cm_per_s"], v["fell"]) for g, v in row.items()} for t, row in table.items()}
                    for m, table in tables.items()}
        differ = numbers_differ(whole(expected["speeds"]), whole(actual["speeds"]), ref.OTHER_BUILD_RTOL)
    assert differ == [], differ[:5]


def test_the_cartesian_mappings_claims_hold_on_the_reference():
    """Stroke-and-gaits issue, done-when 2: the Cartesian tripod up 10 deg at least twice the joint mapping's speed,
    its stance slip on flat ground below 10 mm/s (the committed runs; the test above holds them to the code); and
    the robot README's reading: no run falls, every cell but one gains."""
    speeds = json.loads(ref.GAIT_TERRAIN.read_text())["speeds"]
    joint, cartesian = speeds["joint"], speeds["cartesian"]
    slope = "up_slope_10deg"
    assert cartesian[slope]["tripod"]["whole_cm_per_s"] >= 2 * joint[slope]["tripod"]["whole_cm_per_s"]
    assert cartesian["flat"]["tripod"]["stance_slip_mm_per_s"] < 10.0 < joint["flat"]["tripod"]["stance_slip_mm_per_s"]
    assert not any(row[g]["fell"] for table in speeds.values() for row in table.values() for g in row)
    slower = {(t, g) for t, row in joint.items() for g in row
              if cartesian[t][g]["whole_cm_per_s"] < row[g]["whole_cm_per_s"]}
    assert slower == {("sand_paper", "wave")}        # the robot README: the one cell that does not gain
