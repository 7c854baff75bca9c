"""The servo and contact laws (pure functions shared in meaning with model.cpp)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.robot.servo import ServoParameters, servo_torque
from components.robot.terrain import (
    PRESETS,
    RFT,
    RIGID,
    SAND_FRICTION,
    Course,
    Region,
    TerrainParameters,
    applied_force,
    contact_force,
)

SERVO = ServoParameters()


def test_servo_defaults_are_the_datasheet_scaled_to_7v4():
    # AX-12A e-manual: 1.5 N.m stall, 59 rpm at 12 V; Table 1: 7.4 V; DC motor: both scale with V
    assert SERVO.stall_torque_nm == pytest.approx(1.5 * 7.4 / 12)
    assert SERVO.no_load_speed_rad_per_s == pytest.approx(59 * 2 * math.pi / 60 * 7.4 / 12)
    # full torque 32 steps of 0.29 deg from the goal (default compliance slope)
    assert SERVO.kp_nm_per_rad * 32 * math.radians(0.29) == pytest.approx(SERVO.stall_torque_nm)


def test_servo_saturates_to_the_stall_torque():
    torque, stiffness, damping = servo_torque(np.array([1.0]), np.array([0.0]), SERVO)
    assert torque[0] == pytest.approx(1.5 * 7.4 / 12) and stiffness[0] == 0.0   # datasheet stall at 7.4 V


def test_servo_linear_region_derivatives_match_finite_differences():
    error, speed, eps = np.array([0.05]), np.array([0.3]), 1e-7
    torque, stiffness, damping = servo_torque(error, speed, SERVO)
    assert (servo_torque(error + eps, speed, SERVO)[0] - torque) / eps == pytest.approx(stiffness, rel=1e-6)
    assert -(servo_torque(error, speed + eps, SERVO)[0] - torque) / eps == pytest.approx(damping, rel=1e-6)


def _force(z: float, zdot: float = 0.0, sinkage: float = 0.0, terrain: TerrainParameters = PRESETS["flat"],
           x: float = 0.0, xdot: float = 0.0, anchor_x: float = 0.0):
    return contact_force(np.array([x, 0.0, z]), np.array([xdot, 0.0, zdot]), np.array([anchor_x, 0.0, 0.0]),
                         sinkage, terrain)


def test_normal_force_is_a_spring_damper_that_never_pulls():
    flat = PRESETS["flat"]
    assert _force(-0.001).force_n[2] == pytest.approx(flat.normal_stiffness_n_per_m * 0.001)  # 1 mm deep
    assert _force(-0.001, zdot=-0.1).force_n[2] == pytest.approx(20.0 + flat.normal_damping_n_s_per_m * 0.1)
    assert not _force(0.001).active and _force(0.001).force_n[2] == 0.0                     # 1 mm above
    separating = _force(-0.001, zdot=10.0)          # 1 mm deep, leaving fast: no pulling
    assert separating.force_n[2] == 0.0 and not separating.active


def test_friction_sticks_below_mu_fn_and_slides_at_it():
    flat = PRESETS["flat"]
    small = _force(-0.001, x=1e-6)                  # 1 um stretch: sticks
    assert small.force_n[0] == pytest.approx(-flat.tangential_stiffness_n_per_m * 1e-6)
    assert small.anchor_m[0] == 0.0
    big = _force(-0.001, x=0.01)                    # 1 cm stretch: slides at mu f_n, anchor follows
    fn = big.force_n[2]
    assert big.force_n[0] == pytest.approx(-flat.friction * fn)
    assert big.anchor_m[0] == pytest.approx(0.01 - flat.friction * fn / flat.tangential_stiffness_n_per_m)
    again = _force(-0.001, x=0.01, anchor_x=big.anchor_m[0])   # after the anchor moved: exactly at the cone
    assert again.force_n[0] == pytest.approx(-flat.friction * fn)


def test_soft_sand_yields_by_bekker_and_dissipates_a_load_cycle():
    sand = PRESETS["soft_sand_bekker"]
    depths = np.concatenate([np.linspace(0, 0.01, 200), np.linspace(0.01, 0, 200)])
    sinkage, work, forces = 0.0, 0.0, []
    for n, depth in enumerate(depths):
        result = _force(-depth, sinkage=sinkage, terrain=sand)
        sinkage = result.sinkage_m
        forces.append(result.force_n[2])
        if n:
            work += forces[-1] * (depth - depths[n - 1])       # work done on the sand
    loading = sand.sinkage_coefficient() * 0.01 ** sand.bekker_n
    assert max(forces) == pytest.approx(loading, rel=1e-3)   # capped by Bekker at 1 cm
    assert work > 0.9 * loading * 0.01 / (sand.bekker_n + 1)  # almost all the loading work is lost
    assert sinkage == 0.0                                     # back above the surface: fresh sand


def test_slope_normal_tilts_about_the_lateral_axis():
    slope = PRESETS["up_slope_10deg"]
    np.testing.assert_allclose(slope.normal(), [-math.sin(math.radians(10)), 0, math.cos(math.radians(10))])
    # a point on the plane rising along +x is in contact exactly when below it
    x = 0.1
    height = x * math.tan(slope.slope_rad)
    assert not _force(height + 1e-4, terrain=slope, x=x, anchor_x=x).active
    assert _force(height - 1e-4, terrain=slope, x=x, anchor_x=x).active


def test_slipping_friction_follows_the_normal_force_to_the_steps_end():
    """A slipping contact whose normal force falls within the step applies mu times the end's normal force:
    the applied force f - h K v+ - C (v+ - v) lies on the cone whatever v+ is (the terrain issue's 21x overshoot)."""
    flat = PRESETS["flat"]
    result = _force(-0.001, zdot=0.0, x=0.01)              # 1 cm stretch: slipping
    assert result.slipping
    h, v = 1e-3, np.zeros(3)
    for v_next in (np.array([0.2, 0.0, 0.2]), np.array([-0.1, 0.05, 0.1]), np.array([0.0, 0.0, -0.3])):
        applied = applied_force(result, v, v_next, h)
        assert applied[2] > 0
        assert np.hypot(applied[0], applied[1]) == pytest.approx(flat.friction * applied[2], rel=1e-12)


def test_a_foot_sunk_in_sand_meets_the_floors_side_not_its_top():
    """Course: floor for x < 1 m, RFT sand after. A point 1 mm inside the floor's block and 19 mm below its top
    is pushed back out of the side (k x 1 mm along +x), not up by k x 19 mm; 30 mm from the side, the top acts."""
    course = Course((Region(0.0, 0.0, 0.5, RIGID), Region(1.0, 0.0, SAND_FRICTION, RFT)))
    flat = PRESETS["flat"]
    near = contact_force(np.array([0.999, 0.0, -0.019]), np.zeros(3), np.array([0.999, 0.0, -0.019]), 0.0,
                         flat, course)
    np.testing.assert_allclose(near.force_n, [flat.normal_stiffness_n_per_m * 0.001, 0.0, 0.0], rtol=1e-12)
    far = contact_force(np.array([0.97, 0.0, -0.019]), np.zeros(3), np.array([0.97, 0.0, 0.0]), 0.0, flat, course)
    np.testing.assert_allclose(far.force_n, [0.0, 0.0, flat.normal_stiffness_n_per_m * 0.019], rtol=1e-12)
    assert course.wall(np.array([1.001, 0.0, -0.019])) is None          # in the sand: RFT, no wall
