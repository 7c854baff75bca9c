"""A run's log size is estimated before its first step (issue 19 row 7: nothing warned that a run would write
146-610 kB per simulated second), and a run past its bound is refused with nothing left behind."""

from __future__ import annotations

import pytest

from components.errors import LogError
from cosim.run import run_scenario
from cosim.scenario import load_scenario, scenario_variant
from cosim.system import resolve
from tests.helpers import ROOT


@pytest.mark.parametrize("name, compression", [("tripod_flat", "lz4"), ("hill_course_supervised", "zstd"),
                                               ("tripod_soft_sand", "none")])
def test_the_estimate_is_within_a_quarter_of_the_log_written(tmp_path, cpg_fmu_path, robot_fmu_path, name,
                                                             compression):
    system = resolve(scenario_variant(load_scenario(ROOT / "scenarios" / f"{name}.toml"),
                                      {"logging.compression": compression}))
    heard: list[float] = []
    result = run_scenario(system, 6.0, tmp_path / "log.mcap", on_log_size=heard.append)
    actual = result.log_path.stat().st_size
    assert len(heard) == 1 and 0.75 < heard[0] / actual < 1.25, (heard, actual)


def test_a_run_past_its_log_bound_is_refused_and_leaves_no_file(tmp_path, cpg_fmu_path, robot_fmu_path):
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    with pytest.raises(LogError, match=r"the log would be about 3.\d* MB, more than the 1 MB a run may log"):
        run_scenario(system, 20.0, tmp_path / "log.mcap", max_log_bytes=1e6)
    assert not (tmp_path / "log.mcap").exists()
    assert run_scenario(system, 0.1, tmp_path / "small.mcap", max_log_bytes=1e6).log_path.exists()


def test_reading_a_log_holds_about_its_size_not_five_times_it(tmp_path, cpg_fmu_path, robot_fmu_path):
    """Issue 19 row 7: analyze held about 5x the log (each message decoded whole). Measured on a 200 s log of
    tripod_flat: peak 4.4x the file before, 1.3x with SeriesBuilder's columns (tracemalloc, numpy included)."""
    import tracemalloc

    from cosim.log_reader import read_log

    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    log_path = run_scenario(system, 30.0, tmp_path / "log.mcap").log_path
    tracemalloc.start()
    try:
        log = read_log(log_path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert log.series["/robot/base"].times_s[-1] == pytest.approx(30.0)
    assert peak < 2.5 * log_path.stat().st_size, peak / log_path.stat().st_size
