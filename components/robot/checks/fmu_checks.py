"""FMU checks of `hexapod verify robot`: the built FMU's physics (free fall, standing, Bekker and RFT sand,
the slope, energy balance, the friction cone, walking and sub-step convergence)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from components.fmi3.importer import FmuInstance
from components.robot import fmu as robot_fmu
from components.robot.checks.harness import (
    robot_instance,
    run_for,
    walk,
)
from components.robot.parameters import (
    TOTAL_MASS_KG,
)
from components.robot.reference import ReferenceRobot, RobotConfig, standing_joints_rad
from components.robot.terrain import (
    PRESETS,
    rft_resistance,
)
from components.verification import Check

STANDING_FORCE_TOLERANCE = 0.01   # issue #3, check 6: m g within 1 %


CONVERGENCE_TOLERANCE = 0.03      # issue #3, section 2: < 3 % speed change when the sub-step halves


def check_free_fall(fmu_path: Path, duration_s: float = 0.4) -> Iterator[Check]:
    """Dropped from 1 m with the joints held, the base follows z0 - g t^2 / 2 until touchdown."""
    z0, g = 1.0, 9.81
    h = RobotConfig().sub_step_s
    with robot_instance(fmu_path, extra={"base_position_start": np.array([0.0, 0.0, z0])}) as robot:
        run_for(robot, duration_s)
        z = float(robot.get("base_position")[2])
        contact = bool(robot.get("foot_contact").any())
    n = int(round(duration_s / h))
    discrete = z0 - g * h * h * n * (n + 1) / 2          # semi-implicit Euler's exact answer
    continuous = z0 - g * duration_s**2 / 2
    yield Check("free fall: z(0.4 s) vs semi-implicit Euler z0 - g h^2 n(n+1)/2", f"{abs(z - discrete):.1e} m",
                "<= 1e-9 m", "integrator identity", abs(z - discrete) <= 1e-9 and not contact,
                {"z_m": z, "discrete_m": discrete})
    bias = g * h * duration_s / 2
    yield Check("free fall: z(0.4 s) vs z0 - g t^2/2", f"{abs(z - continuous):.2e} m",
                f"<= g h t / 2 = {bias:.2e} m (first order)", "issue #3 check 6",
                abs(z - continuous) <= bias * (1 + 1e-6), {"z_m": z, "exact_m": continuous})


def check_standing(fmu_path: Path) -> Iterator[Check]:
    """Standing on flat ground: the normal forces carry m g; the standing height."""
    with robot_instance(fmu_path) as robot:
        run_for(robot, 3.0)
        normal = float(robot.get("foot_force").reshape(6, 3)[:, 2].sum())
        height = float(robot.get("base_height"))
        speed = float(np.abs(robot.get("base_linear_velocity")).max())
    weight = TOTAL_MASS_KG * 9.81
    error = abs(normal - weight) / weight
    yield Check("standing: sum of normal forces vs m g", f"{normal:.4f} N vs {weight:.4f} N",
                f"within {STANDING_FORCE_TOLERANCE:.0%}", "issue #3 check 6; Table 1 mass 1.995 kg",
                error <= STANDING_FORCE_TOLERANCE, {"normal_n": normal, "weight_n": weight, "height_m": height,
                                                    "speed_m_per_s": speed})
    yield Check("standing height (base above ground, after 3 s)", f"{height * 1000:.2f} mm", "> 80 mm, at rest",
                "servo compliance and contact stiffness", height > 0.08 and speed < 1e-4, {"height_m": height})


def check_sinkage(fmu_path: Path) -> Iterator[Check]:
    """On Bekker's soft sand each foot sinks until Bekker's law holds: f_n = A (k_c/b + k_phi) z^n."""
    sand = PRESETS["soft_sand_bekker"]
    with robot_instance(fmu_path, sand) as robot:
        run_for(robot, 3.0)
        forces = robot.get("foot_force").reshape(6, 3)[:, 2]
        depth = -robot.get("foot_position").reshape(6, 3)[:, 2]
        sinkage = robot.get("foot_sinkage")
    predicted = (forces / sand.sinkage_coefficient()) ** (1 / sand.bekker_n)
    error = float(np.abs(depth - predicted).max() / predicted.max())
    yield Check("soft sand: foot depth vs Bekker z = (f_n / A(k_c/b + k_phi))^(1/n)",
                f"{depth.mean() * 1000:.2f} mm (Bekker {predicted.mean() * 1000:.2f} mm)", "within 2 %",
                "Wong, Theory of Ground Vehicles, Table 2.3 (dry sand)", error <= 0.02 and bool((sinkage > 0).all()),
                {"depth_m": depth.tolist(), "bekker_m": predicted.tolist(), "plastic_m": sinkage.tolist()})


def check_slope(fmu_path: Path) -> Iterator[Check]:
    """Standing on the 10 deg slope: holds with the preset's mu > tan 10 deg; with mu < tan 10 deg it
    slides down at a = g (sin s - mu cos s)."""
    slope = PRESETS["up_slope_10deg"]
    s, g = slope.slope_rad, 9.81
    along = np.array([math.cos(s), 0.0, math.sin(s)])
    with robot_instance(fmu_path, slope) as robot:
        run_for(robot, 2.0)
        start = robot.get("base_position").copy()
        run_for(robot, 3.0)
        held = float((robot.get("base_position") - start) @ along)
    yield Check(f"10 deg slope, mu = {slope.friction} > tan 10 deg = {math.tan(s):.3f}: displacement in 3 s",
                f"{held * 1000:+.4f} mm", "|dx| < 0.1 mm (stick)", "issue #3 check 6; stick-slip friction",
                abs(held) < 1e-4, {"dx_m": held})
    friction = 0.1
    with robot_instance(fmu_path, replace(slope, friction=friction)) as robot:
        run_for(robot, 2.0)
        v0 = float(robot.get("base_linear_velocity") @ along)
        run_for(robot, 1.0)
        v1 = float(robot.get("base_linear_velocity") @ along)
    expected = -g * (math.sin(s) - friction * math.cos(s))
    yield Check(f"10 deg slope, mu = {friction} < tan 10 deg: sliding acceleration", f"{v1 - v0:.4f} m/s2",
                f"g (sin s - mu cos s) = {expected:.4f} m/s2 within 2 %", "Coulomb's law on an incline",
                abs((v1 - v0) - expected) <= 0.02 * abs(expected), {"acceleration": v1 - v0, "expected": expected})


def sand_capacity(q: np.ndarray, shifts_m: np.ndarray) -> np.ndarray:
    """Vertical RFT resistance (N) of every plate of the robot at pose q (25,) moved down by each shift (m),
    moving straight down: the load the sand holds before it yields, as a function of depth (the plates of
    reference.py, the generic form of terrain.py)."""
    from components.robot.reference import RobotConfig, RobotState

    sand = PRESETS["soft_sand"]
    reference = ReferenceRobot(RobotConfig(terrain=sand))
    state = RobotState(q.copy(), np.zeros(24))
    elements = [element for element, _ in reference.rft_elements(state, reference.contact_points(state))]
    up, down = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    capacity = []
    for shift in shifts_m:
        total = 0.0
        for element in elements:
            depth = shift - float(element.position_m[2])
            if depth > 0.0:
                total += float(rft_resistance(element, down, up, depth, sand.rft_zeta_n_per_m3) @ up)
        capacity.append(total)
    return np.array(capacity)


def check_rft_standing(fmu_path: Path) -> Iterator[Check]:
    """Standing on RFT sand: the robot, released with its feet START_CLEARANCE_M above the sand, sinks until the
    sand holds it, then holds without creep. With F(d) the vertical resistance of all its plates at a sinking d
    (every tibia plate and cap that is under the sand), the final sinking lies between the static one,
    F(d_s) = m g (the springs cannot hold more than the yield), and the energy bound: the plates' force lags its
    yield by at most the elastic travel delta, so the fall m g (h0 + d) pays at least int_0^(d - delta) F."""
    from components.robot.reference import START_CLEARANCE_M

    sand = PRESETS["soft_sand"]
    with robot_instance(fmu_path, sand) as robot:
        run_for(robot, 3.0)
        load = float(robot.get("foot_force").reshape(6, 3)[:, 2].sum())
        q = np.concatenate([robot.get("base_position"), robot.get("base_quaternion"), robot.get("q")])
        feet_z = robot.get("foot_position").reshape(6, 3)[:, 2].copy()
        speed = float(np.abs(robot.get("qdot")).max())
        start_depth = robot.get("foot_sinkage").copy()
        run_for(robot, 2.0)
        creep = float(np.abs(robot.get("foot_sinkage") - start_depth).max())
    depth = float(-feet_z.mean())
    lifted = q.copy()
    lifted[2] += depth                       # the same pose with the mean foot on the surface
    shifts = np.linspace(0.0, 0.05, 2001)
    capacity = sand_capacity(lifted, shifts)
    static = float(np.interp(load, capacity, shifts))
    work = np.concatenate([[0.0], np.cumsum((capacity[1:] + capacity[:-1]) / 2 * np.diff(shifts))])
    delta = sand.rft_yield_displacement_m
    room = work - load * (START_CLEARANCE_M + delta + shifts)         # >= 0 beyond the bound
    bound = float(shifts[np.argmax(room >= 0.0)]) + delta
    yield Check("RFT sand, standing after release: mean foot depth between the static depth and the energy bound",
                f"{depth * 1000:.2f} mm (static {static * 1000:.2f}, bound {bound * 1000:.2f}, all plates); at rest "
                f"({speed:.1e} rad/s), creep {creep * 1e6:.1f} um in 2 s", "static <= depth <= bound, creep < 10 um",
                "Li et al. (2013) generic form; yield and energy of a release",
                static <= depth <= bound and creep < 10e-6,
                {"depth_m": depth, "static_m": static, "bound_m": bound, "creep_m": creep})


def energy_over_drop(fmu_path: Path, sub_step_s: float, duration_s: float = 1.5) -> tuple[float, float]:
    """(largest rise of total energy, the drop's energy m g h) for a 3 cm drop onto the floor, references fixed."""

    start = np.array([0.0, 0.0, robot_fmu.default_base_height_m() + 0.03])
    with robot_instance(fmu_path, PRESETS["flat"], {"sub_step": sub_step_s, "base_position_start": start}) as robot:
        robot.set("q_ref", standing_joints_rad())
        totals = []
        for n in range(1, int(round(duration_s / 1e-3)) + 1):
            robot.do_step_to(n * 1e-3)
            totals.append(robot.get("kinetic_energy") + robot.get("potential_energy") + robot.get("stored_energy"))
    totals = np.array(totals)
    rise = float(np.max(totals - np.minimum.accumulate(totals)))
    return rise, 1.995 * 9.81 * 0.03


def check_energy_balance(fmu_path: Path) -> Iterator[Check]:
    """Total energy (kinetic, potential, servo and contact springs) over a drop and a standing settle never rises
    but by a touchdown term that shrinks with the sub-step."""
    rise_1, drop = energy_over_drop(fmu_path, 1e-3)
    rise_half, _ = energy_over_drop(fmu_path, 5e-4)
    yield Check("FMU energy balance: 3 cm drop and settle, largest rise of KE + PE + springs",
                f"{rise_1 * 1000:.2f} mJ at 1 ms, {rise_half * 1000:.2f} mJ at 0.5 ms (drop {drop * 1000:.0f} mJ)",
                "< 5 % of the drop, smaller at 0.5 ms", "energy conservation of the step (terrain issue, 3)",
                rise_1 < 0.05 * drop and rise_half < rise_1, {"rise_1ms_j": rise_1, "rise_half_ms_j": rise_half})


def check_friction_cone(cpg_path: Path, fmu_path: Path) -> Iterator[Check]:
    """10 s of tripod walking on every rigid terrain: the applied friction never leaves the cone by > 1 %."""

    ratios = {}
    for name in ("flat", "sand_paper", "up_slope_10deg"):
        with FmuInstance(cpg_path, "cpg_cone") as cpg, robot_instance(fmu_path, PRESETS[name]) as robot:
            cpg.initialize(0.0, {"gait": 1 if name == "up_slope_10deg" else 0})
            for n in range(1, 1001):
                cpg.do_step_to(n * 0.01)
                robot.set("q_ref", cpg.get("q_ref"))
                robot.do_step_to(n * 0.01)
            ratios[name] = float(robot.get("window_peak_friction_ratio"))
    worst = max(ratios.values())
    yield Check("friction cone: largest |f_t| / (mu f_n) applied in any sub-step, 10 s walking",
                ", ".join(f"{k} {v:.4f}" for k, v in ratios.items()), "<= 1.01", "terrain issue, 3 (was 1.56)",
                worst <= 1.01, {"ratio": ratios})


def check_walking(cpg_path: Path, robot_path: Path, duration_s: float = 20.0) -> Iterator[Check]:
    """Tripod on flat ground moves forward, and halving the sub-step changes its speed by < 3 %."""
    sub_step = RobotConfig().sub_step_s
    default = walk(cpg_path, robot_path, duration_s)
    halved = walk(cpg_path, robot_path, duration_s, robot_extra={"sub_step": sub_step / 2})
    speed, speed_half = default.speed_m_per_s(), halved.speed_m_per_s()
    change = abs(speed - speed_half) / abs(speed_half)
    yield Check("tripod on flat ground, CPG defaults: forward speed (5-20 s)", f"{speed * 100:.2f} cm/s",
                "> 1 cm/s, not fallen", "issue #3 'done when'; Table 8 (22.27 cm/s, after DDPG) for scale",
                speed > 0.01 and not default.fallen, {"speed_m_per_s": speed})
    yield Check(f"sub-step convergence: speed at {sub_step * 1e3:g} ms vs {sub_step * 500:g} ms",
                f"{change:.2%} ({speed * 100:.3f} vs {speed_half * 100:.3f} cm/s)", f"< {CONVERGENCE_TOLERANCE:.0%}",
                "issue #3 section 2", change < CONVERGENCE_TOLERANCE, {"change": change})

