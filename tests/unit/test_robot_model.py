"""The robot's single model (URDF from Tables 1-3) against the paper and eqs. (4) and (6).

First part of the robot issue: geometry and kinematics; the dynamics FMU follows."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from components.robot import parameters as robot
from components.robot.kinematics import foot_position_eq4, jacobian_eq6_corrected, jacobian_eq6_printed
from components.robot.urdf import URDF_PATH, urdf_text


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF_PATH), pin.JointModelFreeFlyer())


def test_committed_urdf_is_generated_from_the_parameters():
    assert URDF_PATH.read_text() == urdf_text()


def test_masses_match_table_1(model):
    masses = {model.names[i]: model.inertias[i].mass for i in range(1, model.njoints)}
    for leg in range(1, 7):
        # the link after joint j carries Table 1's link i_j mass: 18.6 g, 128 g, 56.3 g
        assert masses[f"leg{leg}_hip"] == pytest.approx(0.0186)
        assert masses[f"leg{leg}_knee"] == pytest.approx(0.128)
        assert masses[f"leg{leg}_ankle"] == pytest.approx(0.0563)
    # every inertial of the URDF as Pinocchio reads it adds up to Table 1's total weight (a link lost or doubled
    # in the URDF writer would show here; the body's share itself is defined as the rest)
    assert pin.computeTotalMass(model) == pytest.approx(1.995, abs=1e-12)


def test_link_lengths_match_table_1(model):
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for leg in range(1, 7):
        hip = data.oMi[model.getJointId(f"leg{leg}_hip")].translation
        knee = data.oMi[model.getJointId(f"leg{leg}_knee")].translation
        ankle = data.oMi[model.getJointId(f"leg{leg}_ankle")].translation
        foot = data.oMf[model.getFrameId(f"leg{leg}_foot")].translation
        lengths = [np.linalg.norm(knee - hip), np.linalg.norm(ankle - knee), np.linalg.norm(foot - ankle)]
        np.testing.assert_allclose(lengths, [0.045, 0.075, 0.135], atol=1e-15)  # Table 1: 4.5, 7.5, 13.5 cm


def test_hips_on_the_table_2_hexagon():
    positions = np.array([robot.hip_position_m(leg) for leg in range(1, 7)])
    np.testing.assert_allclose(np.hypot(*positions.T), 0.067, atol=1e-3)  # radius 67 mm (Table 2)
    assert positions[1, 0] == 0 and positions[4, 0] == 0                  # legs 2, 5: middle legs
    assert positions[0, 0] > 0 and positions[5, 0] > 0                    # legs 1, 6: front (DESIGN.md)
    assert positions[0, 1] < 0 and positions[5, 1] > 0                    # leg 1 right, leg 6 left


def test_table2_phi_literal_reading_turns_four_legs_away_from_outward():
    offsets = [math.degrees((robot.table2_phi_literal_rad(leg) - robot.hip_yaw_outward_rad(leg) + math.pi)
                            % (2 * math.pi) - math.pi) for leg in range(1, 7)]
    # DESIGN.md; Table 2's (33.5, 58) mm lies at 59.99 deg, not exactly 60, hence 0.02 deg
    np.testing.assert_allclose(np.abs(offsets), [120, 0, 120, 120, 0, 120], atol=0.02)


def test_joint_axes_follow_table_3(model):
    # joint 1 about z (yaw); joints 2 and 3 parallel to each other and horizontal (alpha_1 = pi/2)
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    for leg in range(1, 7):
        axes = []
        for kind in ("hip", "knee", "ankle"):
            joint = model.getJointId(f"leg{leg}_{kind}")
            column = model.joints[joint].idx_v
            axes.append(pin.getJointJacobian(model, data, joint, pin.WORLD)[3:, column])
        np.testing.assert_allclose(np.abs(axes[0]), [0, 0, 1], atol=1e-15)
        np.testing.assert_allclose(axes[1], axes[2], atol=1e-15)
        assert abs(axes[1][2]) < 1e-15 and abs(np.dot(axes[1], axes[0])) < 1e-15


def _random_legs(model: pin.Model, n: int, seed: int):
    data = model.createData()
    rng = np.random.default_rng(seed)
    q = pin.neutral(model)
    for _ in range(n):
        q[7:] = rng.uniform(-math.pi, math.pi, 18)
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        for leg in range(1, 7):
            frame = model.getFrameId(f"leg{leg}_foot")
            theta = q[7 + 3 * (leg - 1):7 + 3 * leg]
            columns = slice(6 + 3 * (leg - 1), 6 + 3 * leg)
            jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, columns]
            yield leg, theta, data.oMf[frame].translation.copy(), jacobian


def test_eq4_matches_pinocchio(model):
    # 1000 random configurations per leg (issue: <= 1e-12 m)
    worst = max(np.max(np.abs(position - foot_position_eq4(robot.hip_position_m(leg), robot.hip_yaw_outward_rad(leg),
                                                              theta)))
                for leg, theta, position, _ in _random_legs(model, 1000, seed=4))
    assert worst <= 1e-12


def test_corrected_eq6_matches_pinocchio_and_the_printed_one_does_not(model):
    corrected, printed = 0.0, 0.0
    for leg, theta, _, jacobian in _random_legs(model, 300, seed=6):
        phi = robot.hip_yaw_outward_rad(leg)
        corrected = max(corrected, np.max(np.abs(jacobian - jacobian_eq6_corrected(phi, theta))))
        printed = max(printed, np.max(np.abs(jacobian - jacobian_eq6_printed(phi, theta))))
    assert corrected <= 1e-10
    assert printed > 0.05  # the misplaced parentheses of eq. (6) are not a rounding matter


def test_link_transforms_compose_to_pinocchio_placements():
    """The log's /tf tree (world -> body -> ... -> foot), composed, gives every link's placement."""
    from components.robot.frames import WORLD_FRAME, LinkFrames

    frames = LinkFrames()
    data = frames.model.createData()
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = pin.randomConfiguration(frames.model, -np.ones(25), np.ones(25))
        q[:3] = rng.normal(size=3)
        pin.framesForwardKinematics(frames.model, data, q)
        world = {WORLD_FRAME: pin.SE3.Identity()}
        for t in frames.transforms(q):
            rotation = pin.Quaternion(t.quaternion[3], *t.quaternion[:3]).toRotationMatrix()
            world[t.child] = world[t.parent] * pin.SE3(rotation, t.translation)
        assert len(world) == 30                      # world + body + 18 joint links + 6 feet + 4 corners
        for name, placement in world.items():
            if name != WORLD_FRAME:
                expected = data.oMf[frames.model.getFrameId(name)]
                np.testing.assert_allclose(placement.homogeneous, expected.homogeneous, atol=1e-14)
