"""run_scenario's controller: a controller with `step_failed` ends a run at a failed step as a regular, logged
end (the learner's episodes do); without it the failure is raised, the log closed either way."""

from __future__ import annotations

import pytest

from components.errors import MasterError
from cosim.log_reader import read_log
from cosim.run import run_scenario
from cosim.scenario import load_scenario, scenario_variant
from cosim.system import resolve
from tests.helpers import ROOT

#: The tripod with a penetration limit it breaks at its first touchdown, one halving allowed.
FAILING = {"components.robot.parameters.max_penetration": 0.00001, "experiment.max_step_halvings": 1,
           "experiment.stop": 1.0}


class Taker:
    """A controller that takes over a failed step."""

    def __init__(self) -> None:
        self.failures: list[MasterError] = []

    def __call__(self, master: object) -> bool:
        return False

    def step_failed(self, master: object, error: MasterError) -> bool:
        self.failures.append(error)
        return True


@pytest.fixture(scope="module")
def failing(cpg_fmu_path, robot_fmu_path):
    return resolve(scenario_variant(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"), FAILING))


def test_a_controller_that_takes_the_failure_ends_the_run_logged(failing, tmp_path):
    taker = Taker()
    result = run_scenario(failing, log_path=tmp_path / "taken.mcap", controller=taker)
    assert len(taker.failures) == 1 and 0 < result.simulated_s < 1.0
    assert [e.kind for e in result.events][-1] == "error" and "penetrates" in result.events[-1].detail
    log = read_log(tmp_path / "taken.mcap")
    assert not log.truncated and log.series["/robot/base"].times_s[-1] == pytest.approx(result.simulated_s)
    assert log.events[-1]["kind"] == "error"


def test_without_step_failed_the_failure_is_raised(failing, tmp_path):
    with pytest.raises(MasterError, match="penetrates"):
        run_scenario(failing, log_path=tmp_path / "raised.mcap", controller=lambda master: False)
    assert not read_log(tmp_path / "raised.mcap").truncated
