"""`hexapod verify robot`: the index of its checks, grouped as model (the paper's equations against Pinocchio and
CasADi, RFT by hand), FMU (the built FMU's physics) and oracle (the FMU against the Python reference).

The checks live in `checks/` (model_checks.py, fmu_checks.py, oracle_checks.py; harness.py is what they share).
The caller hands in the CPG FMU that walks the robot (`fmus["cpg"]`): a robot check builds nothing of another
component.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from components.errors import HexapodError
from components.robot.checks import fmu_checks, model_checks, oracle_checks
from components.verification import Check, CheckGroup, run_groups


def model_groups() -> list[CheckGroup]:
    """The equations, without an FMU."""
    return [("kinematics, eqs. (3), (4), (6)", model_checks.check_kinematics),
            ("Table 2 phi convention", model_checks.check_phi_convention),
            ("eq. (5) identities", model_checks.check_dynamics_identities),
            ("power balance", model_checks.check_power_balance),
            ("one-leg Lagrangian", model_checks.check_lagrangian_leg),
            ("RFT plates", model_checks.check_rft_plates)]


def fmu_groups(fmu_path: Path, cpg_path: Path) -> list[CheckGroup]:
    """The built FMU's physics (the CPG's references walk it in the friction-cone and walking checks)."""
    return [("free fall", lambda: fmu_checks.check_free_fall(fmu_path)),
            ("standing", lambda: fmu_checks.check_standing(fmu_path)),
            ("soft sand (Bekker)", lambda: fmu_checks.check_sinkage(fmu_path)),
            ("RFT standing", lambda: fmu_checks.check_rft_standing(fmu_path)),
            ("slope", lambda: fmu_checks.check_slope(fmu_path)),
            ("energy balance", lambda: fmu_checks.check_energy_balance(fmu_path)),
            ("friction cone", lambda: fmu_checks.check_friction_cone(cpg_path, fmu_path))]


def oracle_groups(fmu_path: Path, cpg_path: Path) -> list[CheckGroup]:
    """The FMU against its Python reference."""
    return [("oracle step", lambda: oracle_checks.check_oracle_step(fmu_path)),
            ("oracle run", lambda: oracle_checks.check_oracle_run(cpg_path, fmu_path))]


def all_checks(fmu_path: Path, fmus: Mapping[str, Path] | None = None,
               progress: Callable[[str], None] | None = None, **_: object) -> list[Check]:
    """Every robot check: model, FMU, oracle, then walking and sub-step convergence. `fmus["cpg"]`: the CPG FMU."""
    cpg_path = (fmus or {}).get("cpg")
    if cpg_path is None:
        raise HexapodError("the robot's checks walk it under the CPG: pass fmus={'cpg': <path of the CPG FMU>}")
    groups = [*model_groups(), *fmu_groups(fmu_path, cpg_path), *oracle_groups(fmu_path, cpg_path),
              ("walking and convergence", lambda: fmu_checks.check_walking(cpg_path, fmu_path))]
    return run_groups(groups, progress)
