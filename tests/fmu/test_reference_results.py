"""Every shipped scenario reproduces its committed reference result (scenarios/reference/, made by
`python -m bench.reference_results`): every number to round-off on the reference's own toolchain, the
headline figures to OTHER_BUILD_RTOL on another (bench/reference_results.py says why)."""

from __future__ import annotations

import json
import math

import pytest

from bench import reference_results as ref

SCENARIOS = ref.shipped_run_scenarios()


def numbers_differ(expected: object, actual: object, rtol: float, where: str = "") -> list[str]:
    """Every place where two JSON values differ beyond rtol (numbers) or at all (anything else)."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        if expected.keys() != actual.keys():
            return [f"{where}: keys {sorted(expected)} != {sorted(actual)}"]
        return [d for k in expected for d in numbers_differ(expected[k], actual[k], rtol, f"{where}.{k}")]
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return [f"{where}: {len(expected)} items != {len(actual)}"]
        return [d for i, (e, a) in enumerate(zip(expected, actual, strict=True))
                for d in numbers_differ(e, a, rtol, f"{where}[{i}]")]
    if isinstance(expected, float | int) and isinstance(actual, float | int) and not isinstance(expected, bool):
        close = math.isclose(expected, actual, rel_tol=rtol, abs_tol=1e-12)
        return [] if close else [f"{where}: {expected} -> {actual}"]
    return [] if expected == actual else [f"{where}: {expected!r} -> {actual!r}"]


def headline(summary: dict) -> dict:
    """The figures the README shows: forward velocity (whole run and per region) and falls."""
    metrics = summary["metrics"]
    return {"forward_velocity_cm_per_s": metrics["forward_velocity_cm_per_s"], "fell": metrics["fell"],
            "regions": [r["forward_velocity_cm_per_s"] for r in metrics.get("regions") or []]}


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_a_shipped_scenario_reproduces_its_reference(path, cpg_fmu_path, robot_fmu_path):
    expected = json.loads(ref.reference_path(path).read_text())
    actual = json.loads(json.dumps(ref.run_reference(path)))          # through JSON, as the file was written
    if ref.same_toolchain(actual["toolchain"], expected["toolchain"]):
        keys = ("simulated_s", "metrics", "components", "events")
        differ = numbers_differ({k: expected[k] for k in keys}, {k: actual[k] for k in keys}, ref.SAME_BUILD_RTOL)
    else:
        differ = numbers_differ(headline(expected), headline(actual), ref.OTHER_BUILD_RTOL)
    assert differ == [], f"{path.name} no longer gives its reference result (python -m bench.reference_results " \
                         f"after a change meant to change it): {differ[:5]}"


def test_the_comparison_sees_a_changed_number():
    """The checker itself: a velocity 1e-9 off fails the same-build comparison, 1 % off passes the other."""
    reference = json.loads(ref.reference_path(SCENARIOS[0]).read_text())
    moved = json.loads(json.dumps(reference))
    moved["metrics"]["forward_velocity_cm_per_s"] *= 1 + 1e-9
    assert numbers_differ(reference["metrics"], moved["metrics"], ref.SAME_BUILD_RTOL)
    moved["metrics"]["forward_velocity_cm_per_s"] = reference["metrics"]["forward_velocity_cm_per_s"] * 1.01
    assert not numbers_differ(headline(reference), headline(moved), ref.OTHER_BUILD_RTOL)
