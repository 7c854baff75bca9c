"""Bad input gets a clear message; the master frees what it made; logs match their schemas and lose nothing."""

from __future__ import annotations

import os
import re
import signal
import tempfile
import zipfile
from pathlib import Path

import pytest

from components.errors import HexapodError, ScenarioError
from cosim import mcap_log
from cosim.log_reader import read_log
from cosim.master import Master
from cosim.run import default_log_path, open_log, run_scenario
from cosim.scenario import parse_scenario, scenario_variant
from cosim.system import resolve
from tests.fmus.discard_probe import spec as probe
from tests.helpers import MINIMAL_SCENARIO

BASE = MINIMAL_SCENARIO


def _edit(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


def test_an_fmi2_fmu_is_named_at_its_key(tmp_path, cpg_fmu_path):
    fmu = probe.build(tmp_path)
    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(old, "w") as target:
        for name in source.namelist():
            data = source.read(name)
            target.writestr(name, data.replace(b'fmiVersion="3.0"', b'fmiVersion="2.0"')
                            if name == "modelDescription.xml" else data)
    text = f'[experiment]\nstop = 1.0\n[components.probe]\nfmu = "{old}"\n'
    with pytest.raises(ScenarioError, match=r"components\.probe\.fmu: .*an FMI 2\.0 FMU"):
        resolve(parse_scenario(text, "old.toml"))


def _unpacked_fmus() -> set[str]:
    return {p.name for p in Path(tempfile.gettempdir()).glob("fmu-*")}


def test_a_failure_in_construction_frees_every_instance(cpg_fmu_path, robot_fmu_path):
    before = _unpacked_fmus()
    system = resolve(parse_scenario(_edit('fmu = "cpg"', 'fmu = "cpg"\nparameters = { integrator_step = 0.01 }'),
                                    "bad.toml"))
    with pytest.raises(ScenarioError, match="integrator_step"):
        Master(system)
    assert _unpacked_fmus() == before


def test_unknown_algorithm_is_refused(cpg_fmu_path, robot_fmu_path):
    system = resolve(parse_scenario(BASE, "ok.toml"))
    with pytest.raises(HexapodError, match="unknown master algorithm 'euler'"):
        Master(system, algorithm="euler")


def _probe_variant(tmp_path: Path, name: str, **capabilities: str) -> Path:
    fmu = probe.build(tmp_path / name)
    out = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(out, "w") as target:
        for item in source.namelist():
            data = source.read(item)
            if item == "modelDescription.xml":
                for attribute, value in capabilities.items():
                    data = re.sub(rf'{attribute}="\w+"'.encode(), f'{attribute}="{value}"'.encode(), data)
            target.writestr(item, data)
    return out


def _probe_system(fmu: Path) -> object:
    return resolve(parse_scenario(f'[experiment]\nstop = 1.0\n[components.probe]\nfmu = "{fmu}"\n'
                                  'parameters = {{ max_step = 1.0 }}\n'.replace("{{", "{").replace("}}", "}"),
                                  "probe.toml"))


def test_no_set_state_prior_is_passed_truthfully(tmp_path, monkeypatch):
    from components.fmi3 import raw

    seen = []
    real = raw.RawFunctions.do_step
    monkeypatch.setattr(raw.RawFunctions, "do_step",
                        lambda self, t, h, flag, out: seen.append(flag) or real(self, t, h, flag, out))
    with Master(_probe_system(_probe_variant(tmp_path, "full"))) as master:      # may roll back: False
        master.step()
    with Master(_probe_system(_probe_variant(tmp_path, "fixed", canGetAndSetFMUState="false"))) as master:
        assert not master.can_roll_back
        master.step()                                                             # never goes back: True
    assert seen == [False, True]


def test_save_state_needs_serialisation_too(tmp_path):
    with Master(_probe_system(_probe_variant(tmp_path, "unserial", canSerializeFMUState="false"))) as master:
        assert master.can_roll_back and not master.can_save_state
        with pytest.raises(HexapodError, match="serialize"):
            master.save_state()


def test_default_log_names_never_collide(tmp_path, monkeypatch, cpg_fmu_path, robot_fmu_path):
    system = resolve(scenario_variant(parse_scenario(BASE, "same.toml"), {"logging.directory": str(tmp_path)}))
    with Master(system) as master:
        first, second = open_log(system, master, None), open_log(system, master, None)
        first.close()
        second.close()
    assert first.path != second.path and first.path.exists() and second.path.exists()
    assert default_log_path(system).parent == tmp_path
    with Master(system) as master, pytest.raises(HexapodError, match="never overwritten"):
        open_log(system, master, first.path)


def test_rollback_events_reach_the_log_when_the_run_fails(tmp_path, cpg_fmu_path):
    fmu = probe.build(tmp_path)
    text = (f'[experiment]\nstop = 1.0\nmax_step_halvings = 1\n[components.cpg]\nfmu = "cpg"\n'
            f'[components.probe]\nfmu = "{fmu}"\nparameters = {{ max_step = 0.004 }}\n'
            f'[logging]\ndirectory = "{tmp_path}"\n')
    system = resolve(parse_scenario(text, str(tmp_path / "fails.toml")))
    with pytest.raises(HexapodError) as error:
        run_scenario(system)
    log_path = Path(error.value.__notes__[0].removeprefix("log closed: "))
    kinds = [e["kind"] for e in read_log(log_path).events]
    assert kinds == ["rollback", "error"], kinds


def test_ctrl_c_while_the_log_closes_still_finishes_it(tmp_path, monkeypatch, cpg_fmu_path, robot_fmu_path):
    real_close = mcap_log.McapLog.close

    def interrupted_close(self: mcap_log.McapLog) -> None:
        os.kill(os.getpid(), signal.SIGINT)            # arrives while the file is being finished
        real_close(self)

    monkeypatch.setattr(mcap_log.McapLog, "close", interrupted_close)
    system = resolve(scenario_variant(parse_scenario(BASE, str(tmp_path / "s.toml")), {"experiment.stop": 0.2}))
    with pytest.raises(KeyboardInterrupt):
        run_scenario(system, log_path=tmp_path / "closing.mcap")
    log = read_log(tmp_path / "closing.mcap")
    assert not log.truncated and log.series["/robot/base"].times_s[-1] == pytest.approx(0.2)


def test_live_metrics_equal_the_logs_across_many_batches(tmp_path, monkeypatch, cpg_fmu_path, robot_fmu_path):
    """Live samples are batched into reused rows: with a batch of 7 points a 3 s run (151 points) fills and reuses
    them 21 times and ends on a part batch; the metrics still equal those computed from the log."""
    from cosim import metrics
    from cosim.metrics import log_metrics

    monkeypatch.setattr(metrics, "BATCH_SAMPLES", 7)
    system = resolve(scenario_variant(parse_scenario(Path("scenarios/tripod_flat.toml").read_text(),
                                                     "scenarios/tripod_flat.toml"), {"experiment.stop": 3.0}))
    result = run_scenario(system, log_path=tmp_path / "run.mcap")
    found, _ = log_metrics(read_log(result.log_path))
    assert result.main_metrics.as_dict() == found["robot"].as_dict()
    assert result.main_metrics.distance_m > 0.01
