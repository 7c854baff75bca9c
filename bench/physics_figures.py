"""Benchmark groups of the robot's physics: the FMU's sub-step against bare Pinocchio in C++ and the Python
reference, and MuJoCo on the same robot driven by the same references."""

from __future__ import annotations

import statistics
import time

from bench.figures import Figure, interleaved


def robot_figures(repeats: int) -> list[Figure]:
    """Robot FMU per sub-step stepped from C (bench/fmu_driver.c) vs bare C++ Pinocchio (ABA + contact, WORLD
    convention), both without Python; what Python adds per doStep; the Python reference step."""
    from bench import robot

    harness = robot.build_harness()
    references = robot.cpg_references(10.0, 0.01)
    from_c, from_python, cpp = interleaved(repeats, lambda: robot.fmu_sub_step_from_c_us(references, 0.01)[0],
                                           lambda: robot.fmu_sub_step_us(references, 0.01),
                                           lambda: robot.cpp_baseline(harness, repeats=1)["aba_contact_us"])
    bare = [robot.cpp_baseline(harness, repeats=1) for _ in range(repeats)]
    dynamics_us = statistics.median(run["crba_us"] + run["nonlinear_effects_us"] for run in bare)
    python = robot.python_bindings()
    references_1ms = robot.cpg_references(2.0, 0.001)
    at_1ms = [robot.fmu_sub_step_us(references_1ms, 0.001) for _ in range(repeats)]
    sub_step, python_sub_step = statistics.median(from_c), statistics.median(from_python)
    return [
        Figure("robot FMU per 1 ms sub-step, stepped from C (fmi3SetFloat64 + fmi3DoStep per 10 ms)", sub_step,
               statistics.median(cpp), "bare C++ ABA + contact", "us", "ratio <= 1.25"),
        Figure("robot FMU per 1 ms sub-step, stepped from Python (FmuInstance.set + do_step_to per 10 ms)",
               python_sub_step, sub_step, "the same stepped from C", "us"),
        Figure("robot FMU per 1 ms sub-step vs the Python reference", sub_step, python["reference_sub_step_us"],
               "Python reference step", "us"),
        Figure("robot FMU per step at 1 ms exchange from Python (an FMI set + doStep per physics step)",
               statistics.median(at_1ms), python_sub_step, "one sub-step inside a 10 ms doStep from Python", "us"),
        # the floor of a linearly implicit step on Pinocchio: its mass matrix (CRBA) and bias forces (RNEA, a = 0)
        Figure("real-time factor ceiling at 1 ms physics: Pinocchio's CRBA and nonlinear effects alone, 10 per "
               "10 ms step (no contact, no solve, no CPG, no master)", 1e3 / dynamics_us, 100.0, "target 100", "x"),
    ]


def mujoco_figures(duration_s: float, repeats: int) -> tuple[list[Figure], dict[str, float]]:
    """MuJoCo and the robot FMU driven by the same CPG references at the same 1 ms step, interleaved."""
    import mujoco

    from bench.mujoco_model import mjcf
    from bench.robot import cpg_references
    from components.fmi3.importer import FmuInstance
    from components.robot import fmu as robot_fmu
    from components.robot.reference import standing_joints_rad

    references = {0.01: cpg_references(duration_s, 0.01), 0.001: cpg_references(duration_s, 0.001)}
    models = {cone: mujoco.MjModel.from_xml_string(mjcf(cone=cone)) for cone in ("elliptic", "pyramidal")}
    physics_s = models["elliptic"].opt.timestep
    robot_path = robot_fmu.build().path
    velocities: dict[str, float] = {}

    def run_mujoco(cone: str, exchange_s: float) -> float:
        model = models[cone]
        data = mujoco.MjData(model)
        data.qpos[7:] = standing_joints_rad()
        substeps = round(exchange_s / physics_s)
        x0, start = 0.0, time.perf_counter()
        for n, q_ref in enumerate(references[exchange_s]):
            data.ctrl[:] = q_ref
            mujoco.mj_step(model, data, nstep=substeps)
            if n == round(5.0 / exchange_s) - 1:
                x0 = data.qpos[0]
        wall = time.perf_counter() - start
        velocities[f"mujoco_{cone}_forward_velocity_cm_per_s"] = (data.qpos[0] - x0) / (duration_s - 5.0) * 100
        return wall

    def run_ours(exchange_s: float) -> float:
        with FmuInstance(robot_path, "robot_bench") as robot:
            robot.initialize()
            x0, start = 0.0, time.perf_counter()
            for n, q_ref in enumerate(references[exchange_s]):
                robot.set("q_ref", q_ref)
                robot.do_step_to((n + 1) * exchange_s)
                if n == round(5.0 / exchange_s) - 1:
                    x0 = robot.get("base_position")[0]
            wall = time.perf_counter() - start
            x1 = robot.get("base_position")[0]
        velocities["ours_forward_velocity_cm_per_s"] = (x1 - x0) / (duration_s - 5.0) * 100
        return wall

    ours_10, mujoco_10 = interleaved(repeats, lambda: run_ours(0.01), lambda: run_mujoco("elliptic", 0.01))
    ours_1, mujoco_1 = interleaved(repeats, lambda: run_ours(0.001), lambda: run_mujoco("elliptic", 0.001))
    run_mujoco("pyramidal", 0.01)
    steps = duration_s / physics_s
    rate = {name: steps / statistics.median(walls) for name, walls in
            (("ours_10", ours_10), ("mujoco_10", mujoco_10), ("ours_1", ours_1), ("mujoco_1", mujoco_1))}
    ours_v = velocities["ours_forward_velocity_cm_per_s"]
    return [Figure("physics steps per second, 1 ms, 10 steps per call", rate["ours_10"], rate["mujoco_10"],
                   "MuJoCo, mj_step(nstep=10)", "steps/s", "ratio >= 1"),
            Figure("physics steps per second, one call per 1 ms step", rate["ours_1"], rate["mujoco_1"],
                   "MuJoCo, mj_step each 1 ms", "steps/s"),
            Figure("forward velocity 5-20 s, tripod, same references", ours_v,
                   velocities["mujoco_elliptic_forward_velocity_cm_per_s"], "MuJoCo, elliptic cone (like ours)",
                   "cm/s"),
            Figure("forward velocity 5-20 s, tripod, same references (MuJoCo default cone)", ours_v,
                   velocities["mujoco_pyramidal_forward_velocity_cm_per_s"], "MuJoCo, pyramidal cone", "cm/s")], \
        velocities

