"""`hexapod verify cpg`: the paper's CPG equations against CasADi analysis and the generated FMU."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from components.cpg import analysis, fmu
from components.cpg.equations import (
    COEFFICIENT_OFFSETS,
    N_NETWORK_STATES,
    CpgParameters,
    casadi_functions,
    numeric_coefficients,
    numeric_pattern,
)
from components.cpg.gaits import GAIT_BY_NAME, GAITS, TOPOLOGIES, table4_consistency
from components.fmi3.importer import FmuInstance
from components.verification import Check, CheckGroup, info, run_groups

PHASE_TOLERANCE_DEG = 1.0          # issue #2, check 4
TRAJECTORY_TOLERANCE = 1e-9        # issue #2, check 5
ONE_OSCILLATOR_TOLERANCE = 1e-6    # issue #2, check 2
MULTIPLIER_TOLERANCE = 1e-6        # issue #2, checks 2 and 3
LOCKING_DURATION_S = 400.0         # > 7 time constants of the slowest limb mode (~52 s, Floquet)
BASIN_DURATION_S = 200.0           # > 15 time constants of the body ring's slowest mode (10 s)
BASIN_MATCH_DEG = 5.0
ROTATION_SIGN_DURATION_S = 100.0   # the printed sign leaves Table 4's pattern within about 50 s


def wrap_deg(angle_deg: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(angle_deg) + 180.0) % 360.0 - 180.0


def oscillator_phases_deg(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(18,) phases psi = atan2(y, x) in degrees."""
    return np.degrees(np.arctan2(y, x))


def phase_errors_deg(x: np.ndarray, y: np.ndarray, gait: str, phi_hk_rad: float,
                     phi_ka_rad: float = math.pi) -> dict[str, float]:
    """Largest deviation of hip, hip-knee and knee-ankle phase differences from the pattern."""
    psi = oscillator_phases_deg(x, y)
    hips, knees, ankles = psi[0::3], psi[1::3], psi[2::3]
    table = np.array(GAIT_BY_NAME[gait].hip_phase_deg, dtype=float)
    hip = wrap_deg((hips - hips[0]) - (table - table[0]))
    knee = wrap_deg(knees - hips - math.degrees(phi_hk_rad))
    ankle = wrap_deg(ankles - knees - math.degrees(phi_ka_rad))
    return {"hip": float(np.max(np.abs(hip))), "hip_knee": float(np.max(np.abs(knee))),
            "knee_ankle": float(np.max(np.abs(ankle)))}


def _fmu_run(fmu_path: Path, parameters: dict[str, object], duration_s: float,
             instance: FmuInstance | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run the FMU for duration_s in 10 s communication steps; (x, y) at the end."""
    own = instance is None
    instance = instance or FmuInstance(fmu_path, "cpg_verify")
    try:
        if not own:
            instance.reset()
        instance.initialize(0.0, parameters)
        steps = int(round(duration_s / 10.0))
        for n in range(1, steps + 1):
            instance.do_step_to(n * 10.0)
        return instance.get("x"), instance.get("y")
    finally:
        if own:
            instance.close()


def _perturbed_pattern(params: CpgParameters, rng: np.random.Generator, phase_sd_deg: float) -> np.ndarray:
    z = numeric_pattern(params)[:N_NETWORK_STATES]
    x, y = z[0::2], z[1::2]
    radius = np.hypot(x, y) * rng.uniform(0.8, 1.2, x.size)
    phase = np.arctan2(y, x) + np.radians(rng.normal(0.0, phase_sd_deg, x.size))
    out = np.empty(N_NETWORK_STATES)
    out[0::2], out[1::2] = radius * np.cos(phase), radius * np.sin(phase)
    return out


# ----------------------------------------------------------------------------- the checks


def check_printed_oscillator() -> Iterator[Check]:
    p = CpgParameters()
    printed = analysis.oscillator_rhs(1.0, p.alpha, p.beta, p.omega_rad_per_s, printed=True)
    corrected = analysis.oscillator_rhs(1.0, p.alpha, p.beta, p.omega_rad_per_s)
    printed_eig = analysis.jacobian_eigenvalues_at_origin(printed)
    corrected_eig = analysis.jacobian_eigenvalues_at_origin(corrected)
    end = analysis.simulate(printed, np.array([0.5, 0.1]), 5.0)[-1]
    speed = float(np.linalg.norm(np.array(printed(end), dtype=float)))
    real = bool(np.all(np.abs(printed_eig.imag) < 1e-12))
    yield Check("eq. (7) as printed: linearisation at origin", _eig(printed_eig),
                "real pair alpha*mu^2 +- omega (no rotation)", "DESIGN.md; paper eq. (7)",
                real and np.allclose(sorted(printed_eig.real), [p.alpha - p.omega_rad_per_s,
                                                                 p.alpha + p.omega_rad_per_s]),
                {"eigenvalues_real": printed_eig.real.tolist(), "eigenvalues_imag": printed_eig.imag.tolist()})
    yield Check("eq. (7) as printed: no limit cycle", f"from (0.5, 0.1) stops at ({end[0]:.4f}, {end[1]:.4f}), "
                f"|f| = {speed:.1e}", "|f| < 1e-6: trajectory ends on an equilibrium",
                "DESIGN.md", speed < 1e-6, {"end_state": end.tolist(), "speed": speed})
    expected = np.array([p.alpha + 1j * p.omega_rad_per_s, p.alpha - 1j * p.omega_rad_per_s])
    error = float(np.max(np.abs(np.sort_complex(corrected_eig) - np.sort_complex(expected))))
    yield Check("eq. (7) corrected: linearisation at origin", _eig(corrected_eig),
                "alpha*mu^2 +- i omega within 1e-9", "Hopf normal form", error < 1e-9,
                {"error": error})


def _eig(values: np.ndarray) -> str:
    return ", ".join(f"{v.real:.4g}{v.imag:+.4g}i" if abs(v.imag) > 1e-12 else f"{v.real:.4g}" for v in values)


def check_one_oscillator() -> Iterator[Check]:
    p = CpgParameters()
    for mu in (p.mu_body, p.mu):
        rhs = analysis.oscillator_rhs(mu, p.alpha, p.beta, p.omega_rad_per_s)
        orbit = analysis.find_periodic_orbit(rhs, np.array([1.3 * mu, 0.0]), 1.9, phase_index=1)
        radius = float(np.hypot(*orbit.state0))
        period_error = abs(orbit.period_s - 2 * math.pi / p.omega_rad_per_s)
        yield Check(f"one oscillator (mu = {mu:g}): amplitude", f"{radius:.12f}",
                    f"mu within {ONE_OSCILLATOR_TOLERANCE:g}",
                    "Hopf limit cycle radius mu", abs(radius - mu) < ONE_OSCILLATOR_TOLERANCE,
                    {"amplitude": radius, "mu": mu})
        yield Check(f"one oscillator (mu = {mu:g}): period", f"{orbit.period_s:.12f} s",
                    f"2 pi / omega = {2 * math.pi / p.omega_rad_per_s:.12f} within {ONE_OSCILLATOR_TOLERANCE:g}",
                    "Hopf limit cycle", period_error < ONE_OSCILLATOR_TOLERANCE,
                    {"period_s": orbit.period_s, "error": period_error})
    soft = analysis.oscillator_rhs(1.0, 1.0, 1.0, p.omega_rad_per_s)
    orbit = analysis.find_periodic_orbit(soft, np.array([1.5, 0.0]), 1.9, phase_index=1)
    expected = math.exp(-2 * 1.0 * 1.0 * 2 * math.pi / p.omega_rad_per_s)
    measured = orbit.largest_other_modulus
    relative = abs(measured - expected) / expected
    yield Check("Floquet multiplier, soft oscillator (alpha = 1, mu = 1)", f"{measured:.10f}",
                f"exp(-2 alpha mu^2 T) = {expected:.10f}, rel. {MULTIPLIER_TOLERANCE:g}",
                "closed form (validates the shooting/monodromy code)", relative < MULTIPLIER_TOLERANCE,
                {"multiplier": measured, "expected": expected, "relative_error": relative})


def check_network_orbits() -> Iterator[Check]:
    for gait in GAITS:
        for topology in TOPOLOGIES:
            params = CpgParameters(gait=gait.name, topology=topology)
            orbit = analysis.network_orbit(params)
            trivial = abs(orbit.trivial_multiplier - 1.0)
            largest = orbit.largest_other_modulus
            body = analysis.body_layer_largest_modulus(orbit)
            yield Check(f"network {gait.name}/{topology}: Floquet multipliers",
                        f"|m0 - 1| = {trivial:.1e}, max |m| others = {largest:.6f} (body layer {body:.6f}), "
                        f"T = {orbit.period_s:.6f} s",
                        f"|m0 - 1| < {MULTIPLIER_TOLERANCE:g}, others < 1", "Floquet theory (36-state shooting)",
                        trivial < MULTIPLIER_TOLERANCE and largest < 1.0,
                        {"trivial_error": trivial, "largest_other": largest, "body_layer_largest": body,
                         "period_s": orbit.period_s,
                         "moduli": np.abs(orbit.multipliers).tolist()})
            hip_radius = float(np.mean(np.hypot(orbit.state0[0::6], orbit.state0[1::6])))
            predicted = phase_reduction_multiplier(params, gait.adjacency(topology), orbit.period_s, hip_radius)
            relative = abs(body - predicted) / predicted
            yield Check(f"network {gait.name}/{topology}: body multiplier vs phase reduction",
                        f"{body:.6f} vs exp(-k lambda2 T / r_hip) = {predicted:.6f}", "rel. 1e-3",
                        "linear phase theory (graph Laplacian), independent of the shooting", relative < 1e-3,
                        {"body_layer": body, "predicted": predicted})


def phase_reduction_multiplier(params: CpgParameters, adjacency: np.ndarray, period_s: float,
                               hip_radius: float) -> float:
    """exp(-k lambda2 T / r_hip): lambda2 the smallest non-zero eigenvalue of the hip graph's Laplacian.

    r_hip is the orbit's hip radius, slightly above mu_body because the coupling pushes outwards.
    """
    laplacian = np.diag(adjacency.sum(axis=1)) - adjacency
    eigenvalues = np.sort(np.linalg.eigvalsh(laplacian))
    lambda2 = eigenvalues[eigenvalues > 1e-9][0]
    return math.exp(-params.k_coupling * lambda2 * period_s / hip_radius)


def check_unstable_cases() -> Iterator[Check]:
    params = CpgParameters(k_coupling=-0.1)
    orbit = analysis.network_orbit(params)
    yield Check("negative coupling (k = -0.1, tripod) is reported unstable",
                f"max |m| others = {orbit.largest_other_modulus:.4f} -> {'stable' if orbit.stable else 'unstable'}",
                "> 1 (the check can fail)", "Floquet theory", not orbit.stable,
                {"largest_other": orbit.largest_other_modulus})
    printed = analysis.oscillator_rhs(1.0, 100.0, 100.0, 3.14, printed=True)
    try:
        analysis.find_periodic_orbit(printed, np.array([1.0, 0.0]), 2.0, phase_index=1)
        found = "periodic orbit found"
    except analysis.NoPeriodicOrbit as reason:
        found = f"no periodic orbit ({reason})"
    yield Check("eq. (7) as printed: shooting finds no orbit", found, "no orbit", "DESIGN.md",
                found.startswith("no periodic orbit"))


def check_table4() -> Iterator[Check]:
    for gait in GAITS:
        if gait.matrix_turns is None:
            continue
        worst = table4_consistency(gait)
        yield Check(f"Table 4 {gait.name}: theta_mn^ij = theta_m1 - theta_i1", f"max mismatch {worst:g} deg",
                    "0 deg", "paper Table 4 (both parts)", worst == 0.0, {"max_mismatch_deg": worst})
    yield from check_rotation_sign()


def mirror_shifts_deg(gait: str) -> np.ndarray:
    """Shape (6,): the left/right mirror image's phase (legs 1<->6, 2<->5, 3<->4) minus each leg's own, 0..360. A
    pattern whose mirror image is itself some time later has all six equal."""
    theta = np.array(GAIT_BY_NAME[gait].hip_phase_deg, dtype=float)
    return (theta[::-1] - theta) % 360.0


def check_mirror_symmetry(fmu_path: Path) -> Iterator[Check]:
    """The stroke-and-gaits issue, item 4: Table 4's quadruped is not its own mirror image at any time shift (so it
    crabs); ours is, half a cycle later, and the FMU's shaped signals show it."""
    ours, table4 = mirror_shifts_deg("mirror_quadruped"), mirror_shifts_deg("quadruped")
    yield Check("mirror quadruped (ours): its mirror image is itself half a cycle later; Table 4's is not",
                f"mirror - own phase: ours {_degrees(ours)} deg; Table 4's quadruped {_degrees(table4)} deg",
                "ours all 180; Table 4's not all equal", "gaits.py; stroke-and-gaits issue, 4",
                bool(np.all(ours == 180.0)) and np.ptp(table4) > 0.0, {"ours": ours.tolist(),
                                                                        "table4": table4.tolist()})
    half = 100                                   # omega = pi: a 2 s cycle, sampled every 10 ms
    with FmuInstance(fmu_path, "cpg_mirror") as cpg:
        cpg.initialize(0.0, {"gait": GAIT_BY_NAME["mirror_quadruped"].index, "omega": math.pi})
        signals = []                             # each leg's hip sweep, knee lift, ankle fold (forward for every leg)
        for n in range(1, 7 * half + 1):         # the first two cycles settle the radii (coupling adds to r^2)
            cpg.do_step_to(n * 0.01)
            signals.append(cpg.get("signals").reshape(6, 3))
    signal = np.array(signals)[4 * half:]        # shape (3 half cycles, 6, 3)
    worst = float(np.max(np.abs(signal[half:] - signal[:2 * half, ::-1])))
    yield Check("mirror quadruped FMU: each leg's signals are its mirror leg's half a cycle earlier (omega = pi)",
                f"max difference {worst:.1e} rad over 2 cycles", "< 1e-6 rad", "gaits.py; the FMU's own pattern",
                worst < 1e-6, {"max_difference_rad": worst})


def simulate_hip_phases(p: np.ndarray, z0: np.ndarray, duration_s: float) -> np.ndarray:
    """Hip phases relative to leg 1 (deg, 0..360), shape (6,), after `duration_s` of the CasADi RK4 step at 1 ms."""
    steps_per_call = 1000
    advance = casadi_functions()["cpg_step"].mapaccum("advance", steps_per_call)
    z = z0.copy()
    for _ in range(int(round(duration_s / (steps_per_call * fmu.INTEGRATOR_STEP_S)))):
        z = np.array(advance(z, p, fmu.INTEGRATOR_STEP_S))[:, -1]
    psi = oscillator_phases_deg(z[0:N_NETWORK_STATES:2], z[1:N_NETWORK_STATES:2])[0::3]
    return np.asarray(wrap_deg(psi - psi[0]) % 360.0)


def check_rotation_sign() -> Iterator[Check]:
    """Both signs of eq. (9)'s rotation started on Table 4's quadruped pattern (1 deg phase noise, 20 % radius
    noise): only one keeps it."""
    quadruped = CpgParameters(gait="quadruped")
    start = numeric_pattern(quadruped)
    start[:N_NETWORK_STATES] = _perturbed_pattern(quadruped, np.random.default_rng(4), phase_sd_deg=1.0)
    table = np.array(GAIT_BY_NAME["quadruped"].hip_phase_deg, dtype=float) % 360.0
    ours_p = numeric_coefficients(quadruped)
    printed_p = ours_p.copy()
    begin, size = COEFFICIENT_OFFSETS["body_sin"]
    printed_p[begin:begin + size] *= -1.0       # R(+theta_mn^ij) as printed in eq. (9), instead of R(-theta_mn^ij)
    ours = simulate_hip_phases(ours_p, start, ROTATION_SIGN_DURATION_S)
    printed = simulate_hip_phases(printed_p, start, ROTATION_SIGN_DURATION_S)
    ours_error = float(np.max(np.abs(wrap_deg(ours - table))))
    printed_error = float(np.max(np.abs(wrap_deg(printed - table))))
    yield Check("rotation sign: started on Table 4's quadruped pattern, R(-theta) keeps it, R(+theta) leaves it",
                f"after {ROTATION_SIGN_DURATION_S:.0f} s: R(-theta) legs 1-6 at {_degrees(ours)} "
                f"({ours_error:.2f} deg off); R(+theta) at {_degrees(printed)} ({printed_error:.0f} deg off)",
                f"ours <= {PHASE_TOLERANCE_DEG:g} deg, printed > 10 deg", "Table 4 column; eq. (9); DESIGN.md",
                ours_error <= PHASE_TOLERANCE_DEG and printed_error > 10.0,
                {"ours_deg": ours.tolist(), "printed_deg": printed.tolist()})


def _degrees(values: np.ndarray) -> str:
    return " ".join(f"{v:.0f}" for v in values)


def check_fmu_phase_locking(fmu_path: Path) -> Iterator[Check]:
    rng = np.random.default_rng(2021)
    cases = [("tripod", math.pi / 2), ("quadruped", math.pi / 2), ("wave", math.pi / 2),
             ("mirror_quadruped", math.pi / 2), ("tripod", math.pi / 3)]
    for gait, phi_hk in cases:
        params = CpgParameters(gait=gait, phi_hk_rad=phi_hk)
        start = _perturbed_pattern(params, rng, phase_sd_deg=20.0)
        x, y = _fmu_run(fmu_path, {"gait": GAIT_BY_NAME[gait].index, "phi_hk": phi_hk, "start_on_pattern": False,
                                   "state_start": start, "limb_relock": False}, LOCKING_DURATION_S)
        errors = phase_errors_deg(x, y, gait, phi_hk)
        worst = max(errors.values())
        yield Check(f"FMU phase locking {gait}, phi_hk = {math.degrees(phi_hk):.0f} deg",
                    f"hip {errors['hip']:.3f}, hip-knee {errors['hip_knee']:.3f}, knee-ankle "
                    f"{errors['knee_ankle']:.3f} deg after {LOCKING_DURATION_S:.0f} s (start +-20 deg off)",
                    f"<= {PHASE_TOLERANCE_DEG:g} deg", "Table 4; Sec. 3.2 (180 deg); phi_hk input",
                    worst <= PHASE_TOLERANCE_DEG, errors)


def check_fmu_against_casadi(fmu_path: Path) -> Iterator[Check]:
    params = CpgParameters()
    step, signals = casadi_functions()["cpg_step"], casadi_functions()["cpg_signals"]
    p = numeric_coefficients(params)
    z = numeric_pattern(params)
    worst = 0.0
    with FmuInstance(fmu_path, "cpg_vs_casadi") as instance:
        instance.initialize(0.0, {})
        for n in range(1, 1001):
            instance.do_step_to(n * 0.01)
            for _ in range(10):
                z = np.array(step(z, p, fmu.INTEGRATOR_STEP_S), dtype=float).ravel()
            q_ref = fmu.MAPPING_OFFSET + fmu.MAPPING_GAIN * np.array(signals(z), dtype=float).ravel()
            worst = max(worst, float(np.max(np.abs(instance.get("x") - z[0:N_NETWORK_STATES:2]))),
                        float(np.max(np.abs(instance.get("y") - z[1:N_NETWORK_STATES:2]))),
                        float(np.max(np.abs(instance.get("q_ref") - q_ref))))
    yield Check("FMU (generated C) vs CasADi reference, 10 s (oscillator states and q_ref)", f"max |dz| = {worst:.2e}",
                f"<= {TRAJECTORY_TOLERANCE:g}", "same RK4 step, 1 ms", worst <= TRAJECTORY_TOLERANCE,
                {"max_abs_difference": worst})


def basin_share(fmu_path: Path, gait: str, topology: str, samples: int, seed: int) -> float:
    """Share of random initial states (uniform phases, radii 0.2..1.5 mu) ending on the gait's pattern."""
    rng = np.random.default_rng(seed)
    hits = 0
    with FmuInstance(fmu_path, "cpg_basin") as instance:
        for _ in range(samples):
            phase = rng.uniform(-math.pi, math.pi, N_NETWORK_STATES // 2)
            radius = rng.uniform(0.2, 1.5, N_NETWORK_STATES // 2) * np.tile([1.0, 2.0, 2.0], 6)
            start = np.empty(N_NETWORK_STATES)
            start[0::2], start[1::2] = radius * np.cos(phase), radius * np.sin(phase)
            x, y = _fmu_run(fmu_path, {"gait": GAIT_BY_NAME[gait].index, "topology": TOPOLOGIES.index(topology),
                                       "start_on_pattern": False, "state_start": start, "limb_relock": False},
                            BASIN_DURATION_S,
                            instance=instance)
            hits += phase_errors_deg(x, y, gait, math.pi / 2)["hip"] < BASIN_MATCH_DEG
    return hits / samples


def check_basins(fmu_path: Path, samples: int) -> Iterator[Check]:
    for gait in GAITS:
        for topology in TOPOLOGIES:
            share = basin_share(fmu_path, gait.name, topology, samples, seed=7)
            value, numbers = f"{share:.0%} of {samples} random starts reach the gait", {"share": share,
                                                                                      "samples": samples}
            if topology == "all":
                yield Check(f"basin {gait.name}/{topology}", value, ">= 95 %", "DESIGN.md (init on the pattern)",
                            share >= 0.95, numbers)
            else:   # the ring has stable twisted states: the share is a measurement, not a verdict
                yield info(f"basin {gait.name}/{topology}", value, "reported (a ring has stable twisted states)",
                           "DESIGN.md (init on the pattern)", numbers)


def check_gait_transition(fmu_path: Path) -> Iterator[Check]:
    """Switch tripod -> quadruped (mu 1.5, phi_hk 60 deg) -> wave every 5 s, sampling q_ref each 1 ms."""
    largest_jump, n, step_s = 0.0, 0, 1e-3
    with FmuInstance(fmu_path, "cpg_transition") as instance:
        instance.initialize(0.0, {})
        previous = instance.get("q_ref")
        for gait, mu, phi_hk in ((0, 2.0, math.pi / 2), (1, 1.5, math.pi / 3), (2, 2.0, math.pi / 2)):
            instance.set("gait", gait)
            instance.set("mu", mu)
            instance.set("phi_hk", phi_hk)
            for _ in range(5000):
                n += 1
                instance.do_step_to(n * step_s)
                q_ref = instance.get("q_ref")
                largest_jump = max(largest_jump, float(np.max(np.abs(q_ref - previous))))
                previous = q_ref
        settle_start = instance.time_s
        for m in range(1, int(LOCKING_DURATION_S / 10.0) + 1):
            instance.do_step_to(settle_start + m * 10.0)
        errors = phase_errors_deg(instance.get("x"), instance.get("y"), "wave", math.pi / 2)
    bound = 0.05
    yield Check("gait/mu/phi_hk changes: q_ref continuous", f"largest change per 1 ms: {largest_jump:.4f} rad",
                f"< {bound} rad per ms", "issue #2 (no jumps)", largest_jump < bound,
                {"largest_jump_rad": largest_jump})
    worst = max(errors.values())
    yield Check("tripod -> quadruped -> wave: converges to wave",
                f"max phase error {worst:.3f} deg after {LOCKING_DURATION_S:.0f} s",
                f"<= {PHASE_TOLERANCE_DEG:g} deg", "issue #2", worst <= PHASE_TOLERANCE_DEG, errors)


def transition_times(fmu_path: Path, start: dict | None = None, tolerance_deg: float = 5.0,
                     after_s: float = 15.0) -> dict[str, dict[str, float]]:
    """Every gait change (all ordered pairs) at t = 5 s: the time until the hips' relative phases and the limbs'
    phases are within tolerance of the new pattern (and stay), and the largest q_ref change per 10 ms while the
    transition is under way."""
    results: dict[str, dict[str, float]] = {}
    for a in range(len(GAITS)):
        for b in range(len(GAITS)):
            if a == b:
                continue
            with FmuInstance(fmu_path, "cpg_transition_time") as cpg:
                cpg.initialize(0.0, {"gait": a, **(start or {})})
                previous, locked, jump = cpg.get("q_ref"), None, 0.0
                for n in range(1, int((5.0 + after_s) / 0.01) + 1):
                    if n == 500:
                        cpg.set("gait", b)
                    cpg.do_step_to(n * 0.01)
                    q_ref = cpg.get("q_ref")
                    if n >= 500 and cpg.get("in_transition"):
                        jump = max(jump, float(np.abs(q_ref - previous).max()))
                    previous = q_ref
                    error = math.degrees(max(float(cpg.get("hip_phase_error")), float(cpg.get("limb_phase_error"))))
                    if n >= 500:
                        locked = (locked if locked is not None else n * 0.01 - 5.0) if error < tolerance_deg else None
            results[f"{a}->{b}"] = {"lock_s": locked if locked is not None else math.inf, "largest_step_rad": jump}
    return results


def check_fast_transitions(fmu_path: Path) -> Iterator[Check]:
    """The gait-transition issue: every change locks hips and limbs within 5 deg in under 4 s (two cycles), against
    the bare CPG (transition_time = 0: the targets jump, the coupling stays k)."""
    fast = transition_times(fmu_path)
    bare = transition_times(fmu_path, {"transition_time": 0.0})
    worst = max(r["lock_s"] for r in fast.values())
    yield Check(f"gait transitions: hips and limbs within 5 deg of the new pattern (all {len(fast)} changes)",
                ", ".join(f"{k} {v['lock_s']:.2f} s" for k, v in fast.items()) + "; bare CPG: "
                + ", ".join(f"{k} {v['lock_s']:.1f}" for k, v in bare.items()) + " s",
                "< 4 s (two cycles)", "gait-transition issue, 2", worst < 4.0,
                {"fast": fast, "bare": bare})
    step_bound = fmu.TRANSITION_RATE_LIMIT_RAD_PER_S * 0.01
    largest = max(r["largest_step_rad"] for r in fast.values())
    yield Check("gait transitions: q_ref's largest change per 10 ms while under way", f"{largest:.4f} rad",
                f"<= {step_bound:.4f} rad (transition_rate_limit {fmu.TRANSITION_RATE_LIMIT_RAD_PER_S} rad/s)",
                "stroke-and-gaits issue, 5 (no jump)", largest <= step_bound * (1 + 1e-9),
                {"largest_step_rad": largest})


#: After a transition the rate limit's lag closes within a cycle (the signals turn back): checked this long after.
LAG_CLOSED_S = 2.5


def q_ref_steps(fmu_path: Path, start: dict[str, object], changes: dict[str, object], at_s: float = 3.0,
                duration_s: float = 10.0) -> dict[str, float]:
    """After setting `changes` at `at_s`: q_ref's largest change per 10 ms while a gait transition is under way,
    and after it (rad), by how much a change after it exceeded both the limit and an unlimited twin's change
    (transition_rate_limit 1e9; rad, <= 0 when neither was exceeded), the time it was under way (s), and q_ref's
    largest difference from the twin's from LAG_CLOSED_S after the transition on (rad; 0 once the lag has closed)."""
    steps = {"during": 0.0, "after": 0.0, "under_way_s": 0.0, "lag_after_rad": 0.0, "after_over_rad": 0.0}
    ended_s = None
    bound = fmu.TRANSITION_RATE_LIMIT_RAD_PER_S * 0.01
    with FmuInstance(fmu_path, "cpg_q_ref_rate") as cpg, FmuInstance(fmu_path, "cpg_q_ref_free") as free:
        cpg.initialize(0.0, dict(start))
        free.initialize(0.0, {**start, "transition_rate_limit": 1e9})
        previous, free_previous = cpg.get("q_ref"), free.get("q_ref")
        for n in range(1, round(duration_s / 0.01) + 1):
            if n == round(at_s / 0.01):
                for name, value in changes.items():
                    cpg.set(name, value)
                    free.set(name, value)
            cpg.do_step_to(n * 0.01)
            free.do_step_to(n * 0.01)
            q_ref, free_q_ref = cpg.get("q_ref"), free.get("q_ref")
            if n >= round(at_s / 0.01):
                key = "during" if cpg.get("in_transition") else "after"
                change = np.abs(q_ref - previous)
                steps[key] = max(steps[key], float(change.max()))
                steps["under_way_s"] += 0.01 if key == "during" else 0.0
                if key == "after":          # per joint: no faster than the limit or the unlimited twin
                    allowed = np.maximum(bound, np.abs(free_q_ref - free_previous))
                    steps["after_over_rad"] = max(steps["after_over_rad"], float((change - allowed).max()))
                if key == "after" and steps["under_way_s"] > 0.0:
                    ended_s = n * 0.01 if ended_s is None else ended_s
                    if n * 0.01 >= ended_s + LAG_CLOSED_S:
                        steps["lag_after_rad"] = max(steps["lag_after_rad"],
                                                     float(np.abs(q_ref - free_q_ref).max()))
            previous, free_previous = q_ref, free_q_ref
    return steps


def largest_q_ref_step(fmu_path: Path, start: dict[str, object], changes: dict[str, object],
                       at_s: float = 3.0, duration_s: float = 10.0) -> float:
    """The largest |q_ref| change per 10 ms from `at_s` on, after setting `changes` there (rad)."""
    steps = q_ref_steps(fmu_path, start, changes, at_s, duration_s)
    return max(steps["during"], steps["after"])


def steady_q_ref_step(fmu_path: Path, inputs: dict[str, object]) -> float:
    """q_ref's largest change per 10 ms walking on `inputs`' gait from its pattern, no change (rad)."""
    return largest_q_ref_step(fmu_path, inputs, {}, at_s=1.0, duration_s=5.0)


#: Where the action-range check changes gait (the learner's mu range, every quarter of phi_hk, steer to the
#: supervisor's 0.3; each gait to the next and to the one after, so every gait is left and entered twice).
RATE_CHECK_STARTS = tuple({"mu": mu, "phi_hk": phi, "steer": steer} for mu in (0.5, 3.0) for steer in (0.0, 0.3)
                          for phi in (0.0, math.pi / 2, math.pi, -math.pi / 2))


def check_q_ref_rate_across_the_action_range(fmu_path: Path) -> Iterator[Check]:
    """The stroke-and-gaits issue, item 5: q_ref's change per 10 ms across the action range for every gait change:
    under way, at most transition_rate_limit; after it, at most the new gait's own steady largest change plus
    what closes the lag (the limit again). A step of the action itself (mu 0.5 -> 3) is reported: the limit is a
    transition's, and a learner's actions reach the CPG as the paper's do."""
    n = len(GAITS)
    pairs = [(a, (a + d) % n) for a in range(n) for d in (1, 2)]
    bound = fmu.TRANSITION_RATE_LIMIT_RAD_PER_S * 0.01
    during = over = under_way = lag = after = 0.0
    for start in RATE_CHECK_STARTS:
        for a, b in pairs:
            steps = q_ref_steps(fmu_path, {"gait": a, **start}, {"gait": b}, duration_s=11.0)
            during = max(during, steps["during"])
            after = max(after, steps["after"])
            over = max(over, steps["after_over_rad"])
            under_way = max(under_way, steps["under_way_s"])
            lag = max(lag, steps["lag_after_rad"])
    cases = len(RATE_CHECK_STARTS) * len(pairs)
    yield Check(f"q_ref change per 10 ms in gait changes across the action range ({cases} changes)",
                f"under way at most {during:.4f} rad (the limit binds); after, at most {after:.4f} rad, never more "
                f"than the limit or an unlimited twin's change (by {max(over, 0.0):.1e}); under way at most "
                f"{under_way:.2f} s; {LAG_CLOSED_S:g} s after, {lag:.1e} rad from the twin",
                f"{0.9 * bound:.4f} to {bound:.4f} rad under way (transition_rate_limit x 10 ms); after, within the "
                "larger of the limit and the twin's; 0 from the twin", "stroke-and-gaits issue, 5",
                0.9 * bound <= during <= bound * (1 + 1e-9) and over <= 1e-12 and lag == 0.0,
                {"during_rad": during, "after_rad": after, "after_over_rad": over, "under_way_s": under_way,
                 "lag_after_rad": lag, "cases": cases})
    action_steps = {"mu 0.5 -> 3": largest_q_ref_step(fmu_path, {"mu": 0.5, "phi_hk": 0.0}, {"mu": 3.0}),
                    "phi_hk 90 -> -90 deg": largest_q_ref_step(fmu_path, {"mu": 3.0, "phi_hk": math.pi / 2},
                                                               {"phi_hk": -math.pi / 2})}
    yield info("q_ref change per 10 ms after a step of the action (no gait change: not limited)",
               ", ".join(f"{k} {v:.3f}" for k, v in action_steps.items()) + " rad",
               "reported (the paper's CPG response to its action)", "stroke-and-gaits issue, 5", action_steps)


def limb_relock_time(fmu_path: Path, relock: bool, tolerance_deg: float = 5.0, after_s: float = 200.0) -> dict:
    """phi_hk stepped from 0 to 90 deg at t = 5 s (tripod, on its pattern): the time until the limbs are within
    tolerance of the new phase (and stay), the largest q_ref change per 10 ms, the knees' mean radius after."""
    with FmuInstance(fmu_path, "cpg_limb_relock") as cpg:
        cpg.initialize(0.0, {"phi_hk": 0.0, "limb_relock": relock})
        previous, locked, jump = cpg.get("q_ref"), None, 0.0
        for n in range(1, int((5.0 + after_s) / 0.01) + 1):
            if n == 500:
                cpg.set("phi_hk", math.pi / 2)
            cpg.do_step_to(n * 0.01)
            q_ref = cpg.get("q_ref")
            jump = max(jump, float(np.abs(q_ref - previous).max()))
            previous = q_ref
            if n >= 500:
                error = math.degrees(float(cpg.get("limb_phase_error")))
                locked = (locked if locked is not None else n * 0.01 - 5.0) if error < tolerance_deg else None
            if relock and locked is not None and n * 0.01 > 5.0 + locked + 20.0:
                break                                     # locked and stayed for 20 s
        radius = float(np.hypot(cpg.get("x"), cpg.get("y")).reshape(6, 3)[:, 1].mean())
    return {"lock_s": locked if locked is not None else math.inf, "largest_step_rad": jump, "knee_radius": radius}


def check_limb_relock(fmu_path: Path) -> Iterator[Check]:
    """A new phi_hk reaches the legs in under two cycles (limb_relock), where the bare limb layer (k = 0.1, time
    constant 52 s) takes minutes; q_ref stays continuous and the knees keep their amplitude mu."""
    fast, bare = limb_relock_time(fmu_path, True), limb_relock_time(fmu_path, False)
    p = CpgParameters()
    ok = fast["lock_s"] < 4.0 and fast["largest_step_rad"] < 0.1 and abs(fast["knee_radius"] / p.mu - 1) < 0.01
    yield Check("limb relock: phi_hk 0 -> 90 deg, limbs within 5 deg", f"{fast['lock_s']:.2f} s (bare limb layer: "
                f"{bare['lock_s']:.1f} s); largest q_ref change {fast['largest_step_rad']:.4f} rad per 10 ms; knee "
                f"radius {fast['knee_radius'] / p.mu:.4f} mu", "< 4 s, < 0.1 rad, radius mu within 1 %",
                "learning issue (the CPG's lag); Floquet multiplier 0.9625 per period without", ok,
                {"relock": fast, "bare": bare})


def check_steering(fmu_path: Path) -> Iterator[Check]:
    """steer scales the hips' radii by (1 +- steer), right side up for steer > 0; the limbs keep mu."""
    with FmuInstance(fmu_path, "cpg_steer") as cpg:
        cpg.initialize(0.0, {"steer": 0.2})
        cpg.do_step_to(4.0)
        radii = np.hypot(cpg.get("x"), cpg.get("y")).reshape(6, 3)
    p = CpgParameters()
    right, left = radii[:3, 0].mean(), radii[3:, 0].mean()
    ok = abs(right / left - 1.2 / 0.8) < 0.01 and abs(radii[:, 1:].mean() / p.mu - 1) < 0.01
    yield Check("steer = 0.2: right / left hip radius, limb radius / mu", f"{right / left:.4f}, "
                f"{radii[:, 1:].mean() / p.mu:.4f}", "1.5 and 1 within 1 %", "hip_amplitude (equations.py)", ok,
                {"right": float(right), "left": float(left)})


def all_checks(fmu_path: Path, basin_samples: int = 40,
               progress: Callable[[str], None] | None = None, **_: object) -> list[Check]:
    """Every CPG check, in the order of issue #2."""
    groups: list[CheckGroup] = [
        ("eq. (7) printed vs corrected", check_printed_oscillator),
        ("one oscillator", check_one_oscillator),
        ("network Floquet multipliers", check_network_orbits),
        ("FMU phase locking", lambda: check_fmu_phase_locking(fmu_path)),
        ("FMU vs CasADi", lambda: check_fmu_against_casadi(fmu_path)),
        ("unstable cases", check_unstable_cases),
        ("Table 4 and rotation sign", check_table4),
        ("mirror-symmetric quadruped", lambda: check_mirror_symmetry(fmu_path)),
        ("gait transitions", lambda: check_gait_transition(fmu_path)),
        ("fast gait transitions", lambda: check_fast_transitions(fmu_path)),
        ("limb relock", lambda: check_limb_relock(fmu_path)),
        ("steering", lambda: check_steering(fmu_path)),
        ("q_ref rate across the action range", lambda: check_q_ref_rate_across_the_action_range(fmu_path)),
        ("basins of attraction", lambda: check_basins(fmu_path, basin_samples)),
    ]
    return run_groups(groups, progress)
