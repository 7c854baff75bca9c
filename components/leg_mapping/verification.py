"""`hexapod verify leg_mapping`: the FMU's references put through Pinocchio's forward kinematics of the URDF (an
implementation independent of eq. 4 and its inverse) land on the FMU's own foot targets; the Cartesian strokes are
straight; the joint mapping is offset + gain * signal; targets out of reach and bad parameters are refused."""

from __future__ import annotations

import functools
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from components.fmi3.importer import FmuInstance
from components.leg_geometry import JointMapping
from components.leg_mapping.fmu import MAPPINGS
from components.legs import N_JOINTS
from components.verification import Check, CheckGroup, run_groups

DT_S = 0.01


def random_signals(n: int, seed: int = 5) -> np.ndarray:
    """(n, 18) signals in the CPG's ranges: hip sweep within +-mu_body (up to 1.2), knee lift and ankle fold
    0..mu (up to 2.5), the knee lifted only where the hip is mid-sweep (as in a gait: lift peaks mid-swing)."""
    rng = np.random.default_rng(seed)
    signals = np.zeros((n, N_JOINTS))
    hip = rng.uniform(-1.2, 1.2, (n, 6))
    signals[:, 0::3] = hip
    signals[:, 1::3] = rng.uniform(0.0, 2.5, (n, 6)) * np.clip(1 - np.abs(hip) / 1.2, 0, 1)
    signals[:, 2::3] = signals[:, 1::3]
    return signals


def fmu_outputs(fmu_path: Path, signals: np.ndarray, start: dict | None = None) -> tuple[np.ndarray, ...]:
    """q_ref (n, 18), foot_target (n, 18), reach_margin (n, 6) for each row of signals, one step each."""
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    with FmuInstance(fmu_path, "leg_mapping_check") as fmu:
        fmu.initialize(0.0, start or {})
        for n, row in enumerate(signals, start=1):
            fmu.set("signals", row)
            fmu.do_step_to(n * DT_S)
            rows.append((np.array(fmu.get("q_ref")), np.array(fmu.get("foot_target")),
                         np.array(fmu.get("reach_margin"))))
    return tuple(np.array(column) for column in zip(*rows, strict=True))


def robot_urdf(robot_fmu_path: Path) -> str:
    """The robot's URDF, as its FMU ships it (resources/hexapod.urdf)."""
    with zipfile.ZipFile(robot_fmu_path) as archive:
        return archive.read("resources/hexapod.urdf").decode()


@functools.cache
def _pinocchio_model(urdf: str) -> object:
    import pinocchio as pin

    return pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())


def pinocchio_feet(urdf: str, q: np.ndarray) -> np.ndarray:
    """Foot positions (n, 18) by Pinocchio for joint angles (n, 18), the body at the origin; `urdf` the robot's."""
    import pinocchio as pin

    model = _pinocchio_model(urdf)
    data, frames = model.createData(), [model.getFrameId(f"leg{leg}_foot") for leg in range(1, 7)]
    feet = []
    for row in q:
        configuration = pin.neutral(model)
        configuration[7:] = row
        pin.framesForwardKinematics(model, data, configuration)
        feet.append(np.concatenate([data.oMf[f].translation for f in frames]))
    return np.array(feet)


def check_against_pinocchio(fmu_path: Path, urdf: str) -> Iterator[Check]:
    signals = random_signals(200)
    for mapping, name in enumerate(MAPPINGS):
        q, targets, margins = fmu_outputs(fmu_path, signals, {"mapping": mapping})
        worst = float(np.abs(pinocchio_feet(urdf, q) - targets).max())
        yield Check(f"{name} mapping, 200 random signals: Pinocchio's feet at the FMU's q_ref vs its foot_target",
                    f"{worst:.1e} m (smallest reach margin {margins.min() * 1000:.1f} mm)", "<= 1e-9 m",
                    "the URDF's kinematics (Pinocchio) against eq. 4 and its inverse", worst <= 1e-9,
                    {"max_m": worst})
    q, _, _ = fmu_outputs(fmu_path, signals, {"mapping": 0})
    mapping = JointMapping()
    worst = float(np.abs(q - (np.array(mapping.offset_rad) + np.array(mapping.gain_rad) * signals)).max())
    yield Check("joint mapping: q_ref = offset + gain * signal (the CPG's own mapping)", f"{worst:.1e} rad",
                "<= 1e-15 rad", "eqs. 8-9 as the CPG implements them", worst <= 1e-15, {"max_rad": worst})


def check_straight_strokes(fmu_path: Path, urdf: str) -> Iterator[Check]:
    sweep = np.zeros((41, N_JOINTS))
    sweep[:, 0::3] = np.linspace(-1.5, 1.5, 41)[:, None]
    for mapping, name in enumerate(MAPPINGS):
        q, _, _ = fmu_outputs(fmu_path, sweep, {"mapping": mapping})
        feet = pinocchio_feet(urdf, q).reshape(-1, 6, 3)
        sideways = float(np.ptp(feet[:, :, 1], axis=0).max())
        travel = np.ptp(feet[:, :, 0], axis=0)
        if name == "cartesian":
            yield Check("cartesian stance sweep (hip signal -1.5..1.5): the feet's largest sideways travel, and "
                        "every leg's travel along x", f"{sideways:.1e} m; x travel {travel.min() * 100:.2f}.."
                        f"{travel.max() * 100:.2f} cm", "<= 1e-9 m; all equal to 1e-9",
                        "the mapping's definition (straight strokes along the body axis)",
                        sideways <= 1e-9 and float(np.ptp(travel)) <= 1e-9, {"sideways_m": sideways})
        else:
            yield Check("joint mapping, the same sweep: the corner feet's sideways travel (arcs about the hips)",
                        f"{sideways * 100:.2f} cm; x travel {travel.min() * 100:.2f}..{travel.max() * 100:.2f} cm",
                        "> 1 cm", "the hip yaw alone makes the stroke (issue: corner legs travel half as far)",
                        sideways > 0.01, {"sideways_m": sideways})


def check_refusals(fmu_path: Path) -> Iterator[Check]:
    far = np.zeros((1, N_JOINTS))
    far[0, 3] = 4.0                                           # leg 2's foot 19.7 cm forward
    past_range = np.zeros((1, N_JOINTS))
    past_range[0, 6::3], past_range[0, 7::3] = 1.5, 3.0        # rear legs forward and lifted: ankle past 2.618 rad
    cases = [(far, {"mapping": 1}), (past_range, {"mapping": 1}), (np.zeros((1, N_JOINTS)), {"mapping": 2}),
             (np.zeros((1, N_JOINTS)), {"mapping": 1, "lift": -0.01}),
             (np.full((1, N_JOINTS), 1.0), {"mapping": 0, "q_gain": tuple([9.0] * N_JOINTS)})]
    refused = []
    for signals, start in cases:
        try:
            fmu_outputs(fmu_path, signals, start)
            refused.append(False)
        except Exception:  # noqa: BLE001 - any refusal counts (an FMU error)
            refused.append(True)
    yield Check("refuses a target out of reach, one past the servo's range, mapping 2, a negative lift, joint "
                "references past the servo's range",
                f"{sum(refused)} of {len(cases)}", f"{len(cases)} of {len(cases)}", "model.c", all(refused), {})


def all_checks(fmu_path: Path, fmus: dict[str, Path], progress: Callable[[str], None] | None = None,
               **_: object) -> list[Check]:
    """Every check; `fmus["robot"]`: the robot FMU, whose URDF Pinocchio reads."""
    urdf = robot_urdf(fmus["robot"])
    groups: list[CheckGroup] = [
        ("Pinocchio", lambda: check_against_pinocchio(fmu_path, urdf)),
        ("strokes", lambda: check_straight_strokes(fmu_path, urdf)),
        ("refusals", lambda: check_refusals(fmu_path)),
    ]
    return run_groups(groups, progress)
