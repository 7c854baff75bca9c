"""Property-based fuzzing of scenario files: every mutant of a shipped scenario either runs for 0.1 s or
fails with the project's own error, naming where (a key path for a scenario mistake).

Mutations: drop, duplicate and retype keys, swap values between keys, non-finite and extreme
numbers, unknown names, and random bytes in the file. CI runs a fixed budget; the `slow` mark a
longer one."""

from __future__ import annotations

import pytest
from hypothesis import given

from tests.fmu.test_fuzz_scenarios import (
    _fuzz,
    check_mutant,
    mutants,
)


@pytest.mark.slow
@_fuzz(1500)
@given(text=mutants())
def test_mutated_scenarios_run_or_fail_with_a_key_path_long(text: bytes, tmp_path, cpg_fmu_path, robot_fmu_path):
    check_mutant(text, tmp_path)
