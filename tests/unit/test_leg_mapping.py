"""The leg mapping's equations (stroke-and-gaits issue, item 1): the closed-form inverse of eq. (4) against
Pinocchio's forward kinematics of the URDF (an independent implementation), the Cartesian mapping's defining
property (straight strokes along the body axis, the joint mapping's arcs for contrast), its standing pose and
gains, and the refusal of targets out of reach or beyond the servo's range."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from components.cpg.equations import JointMapping
from components.leg_mapping import equations as legs
from components.robot import parameters as robot
from components.robot.kinematics import foot_position_eq4
from components.robot.urdf import URDF_PATH


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF_PATH), pin.JointModelFreeFlyer())


def _feet(model: pin.Model, q_joints: np.ndarray) -> np.ndarray:
    """Pinocchio's foot positions (6, 3) in the body frame for joint angles (18,), the body at the origin."""
    data = model.createData()
    q = pin.neutral(model)
    q[7:] = q_joints
    pin.framesForwardKinematics(model, data, q)
    return np.array([data.oMf[model.getFrameId(f"leg{leg}_foot")].translation for leg in range(1, 7)])


def _inverse(leg: int, target: np.ndarray) -> tuple[np.ndarray, float]:
    theta, margin = legs.inverse_kinematics(robot.hip_position_m(leg), robot.hip_yaw_outward_rad(leg),
                                            ca.DM(target))
    return np.array(ca.DM(theta)).reshape(3), float(ca.DM(margin))


def test_the_inverse_puts_every_foot_on_its_target_by_pinocchio(model):
    """Random reachable targets (from random angles on the standing branch through eq. 4): the inverse's angles,
    put through Pinocchio's forward kinematics of the URDF, land on the target to 1e-9 m (issue: 1e-9)."""
    rng = np.random.default_rng(7)
    worst, tried = 0.0, 0
    for _ in range(300):
        theta = np.column_stack([rng.uniform(-1.0, 1.0, 6), rng.uniform(-0.6, 1.2, 6), rng.uniform(-2.6, -0.3, 6)])
        targets = np.array([robot.hip_position_m(leg) + (0.0,) for leg in range(1, 7)], dtype=float)
        for leg in range(1, 7):
            targets[leg - 1] = foot_position_eq4(robot.hip_position_m(leg), robot.hip_yaw_outward_rad(leg),
                                                 theta[leg - 1])
        solved, margins = zip(*(_inverse(leg, targets[leg - 1]) for leg in range(1, 7)), strict=True)
        if min(margins) <= 0:             # a random pose folded inside the coxa: not a target the mapping makes
            continue
        tried += 1
        worst = max(worst, np.abs(_feet(model, np.concatenate(solved)) - targets).max())
    assert tried > 100 and worst <= 1e-9


def test_the_inverse_recovers_the_angles_themselves():
    """Not only the foot: the angles on the standing branch, theta_1 wrapped into (-pi, pi] (the left legs' hips
    point near +-180 deg, where an unwrapped atan2 difference is off by 2 pi)."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        for leg in range(1, 7):
            theta = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-0.4, 1.0), rng.uniform(-2.4, -0.5)])
            target = foot_position_eq4(robot.hip_position_m(leg), robot.hip_yaw_outward_rad(leg), theta)
            solved, margin = _inverse(leg, target)
            if margin > 0:
                assert solved == pytest.approx(theta, abs=1e-9), (leg, theta)


def test_a_rising_hip_signal_moves_every_foot_forward_under_both_mappings(model):
    """The stroke's direction per leg: for each leg alone, a rising hip signal moves its foot forward (+x) with
    the joint mapping (signed gains, README) and with the Cartesian one, by Pinocchio."""
    for leg in range(1, 7):
        moved = {}
        for s in (-0.3, 0.3):
            signals = np.zeros(18)
            signals[3 * (leg - 1)] = s
            joint = np.array(JointMapping().offset_rad) + np.array(JointMapping().gain_rad) * signals
            moved[s] = (_feet(model, joint)[leg - 1], _feet(model, legs.numeric_cartesian(signals))[leg - 1])
        assert moved[0.3][0][0] > moved[-0.3][0][0] and moved[0.3][1][0] > moved[-0.3][1][0], leg


def test_the_standing_pose_is_the_zero_signal_and_the_gains_are_the_joint_mappings():
    assert legs.numeric_cartesian(np.zeros(18)) == pytest.approx(np.tile(robot.STANDING_JOINT_ANGLES_RAD, 6),
                                                                abs=1e-12)
    stroke = legs.CartesianStroke.like_joint_mapping()
    # the joint mapping's middle right foot under a unit hip signal moves forward by the same half stroke
    joint = np.array(JointMapping().offset_rad) + np.array(JointMapping().gain_rad) * np.eye(18)[3]
    moved = foot_position_eq4(robot.hip_position_m(2), robot.hip_yaw_outward_rad(2), joint[3:6])
    assert moved[0] - legs.standing_foot_m(2)[0] == pytest.approx(stroke.half_stroke_m, rel=1e-12)
    assert 0.04 < stroke.half_stroke_m < 0.06 and 0.01 < stroke.lift_m < 0.02       # 4.9 cm, 1.4 cm


@pytest.mark.parametrize("mu_body", [0.5, 1.0, 1.5])
def test_cartesian_strokes_are_straight_along_the_body_axis_and_the_joint_mappings_are_arcs(model, mu_body):
    """A stance sweep (hip signal -mu_body..mu_body, no lift): every foot by Pinocchio moves along x only, by the
    same distance for corner and middle legs; under the joint mapping the corner feet swing sideways."""
    sweep = np.linspace(-mu_body, mu_body, 21)
    stroke = legs.CartesianStroke.like_joint_mapping()
    cartesian, joint = [], []
    for s in sweep:
        signals = np.zeros(18)
        signals[0::3] = s
        cartesian.append(_feet(model, legs.numeric_cartesian(signals)))
        joint.append(_feet(model, np.array(JointMapping().offset_rad) + np.array(JointMapping().gain_rad) * signals))
    cartesian, joint = np.array(cartesian), np.array(joint)                           # (21, 6, 3)
    assert np.ptp(cartesian[:, :, 1:], axis=0).max() <= 1e-9                          # y and z fixed
    travel = np.ptp(cartesian[:, :, 0], axis=0)
    assert travel == pytest.approx(2 * mu_body * stroke.half_stroke_m, rel=1e-9)      # every leg the same
    assert np.ptp(joint[:, [0, 2, 3, 5], 1], axis=0).min() > 0.2 * mu_body * stroke.half_stroke_m   # corner arcs


def test_a_target_out_of_reach_or_past_the_servo_range_is_refused_by_name():
    signals = np.zeros(18)
    signals[3] = 4.0                                   # leg 2's foot 19.7 cm forward of its standing point
    with pytest.raises(legs.OutOfReachError, match="leg 2: foot target out of reach by"):
        legs.numeric_cartesian(signals)
    signals = np.zeros(18)
    signals[6::3], signals[7::3] = 1.5, 3.0           # rear legs far forward and lifted: the ankle past 2.618
    with pytest.raises(legs.OutOfReachError, match="leg3_ankle: the foot target needs -2.6"):
        legs.numeric_cartesian(signals)


def test_the_inverse_reports_each_way_out_of_reach():
    """The margin is negative too far from the knee, too near it, and inside the coxa (nearer the hip than l1)."""
    hip, phi = robot.hip_position_m(2), robot.hip_yaw_outward_rad(2)
    l1, l2, l3 = robot.LINK_LENGTHS_M
    outward = np.array([math.cos(phi), math.sin(phi)])
    for horizontal, z in ((l1 + l2 + l3 + 0.01, 0.0), (l1 + 0.01, -0.03), (l1 - 0.01, -0.2)):
        target = np.array([*(np.array(hip) + horizontal * outward), z])
        assert _inverse(2, target)[1] < 0, (horizontal, z)
    assert _inverse(2, legs.standing_foot_m(2))[1] > 0
