"""Gait tables against the paper (Table 4, Fig. 4) and the leg naming."""

from __future__ import annotations

import numpy as np
import pytest

from components.cpg.gaits import QUADRUPED, TRIPOD, WAVE, ring_adjacency, swing_sets, table4_consistency
from components.legs import JOINT_NAMES, LEG_POSITIONS, joint_index, joint_name


@pytest.mark.parametrize("gait", [TRIPOD, QUADRUPED])
def test_table4_column_agrees_with_matrix(gait):
    # Table 4: theta_mn^ij = theta_m1 - theta_i1 wherever the matrix has an entry (DESIGN.md)
    assert table4_consistency(gait) == 0.0


def test_table4_consistency_detects_a_wrong_entry():
    from dataclasses import replace
    from fractions import Fraction

    rows = [list(r) for r in QUADRUPED.matrix_turns]
    rows[0][2] = Fraction(3, 4)  # should be 1/4 (leg 3 at 90 deg)
    broken = replace(QUADRUPED, matrix_turns=tuple(tuple(r) for r in rows))
    assert table4_consistency(broken) == pytest.approx(180.0)


def test_tripod_topology_is_the_neighbour_ring():
    np.testing.assert_array_equal(TRIPOD.adjacency("paper"), ring_adjacency())


def test_quadruped_topology_couples_all_pairs_but_1_4_and_2_5():
    adjacency = QUADRUPED.adjacency("paper")
    missing = {(i + 1, m + 1) for i in range(6) for m in range(6) if i != m and adjacency[i, m] == 0}
    assert missing == {(1, 4), (4, 1), (2, 5), (5, 2)}


def test_unknown_topology_is_rejected():
    with pytest.raises(ValueError, match="unknown topology"):
        TRIPOD.adjacency("star")


def test_swing_sets_match_figure_4():
    assert sorted(map(sorted, swing_sets(TRIPOD))) == [[1, 3, 5], [2, 4, 6]]
    order = swing_sets(QUADRUPED)  # Fig. 4B: {3}, {1,4}, {6}, {2,5} in turn (cyclic)
    start = order.index([3])
    assert order[start:] + order[:start] == [[3], [1, 4], [6], [2, 5]]


def test_wave_gait_swings_one_leg_at_a_time():
    assert all(len(group) == 1 for group in swing_sets(WAVE))
    phases = sorted(p % 360 for p in WAVE.hip_phase_deg)
    assert np.diff(phases).tolist() == [60] * 5
    # contralateral pairs (1,6), (2,5), (3,4) are half a cycle apart
    for a, b in ((1, 6), (2, 5), (3, 4)):
        assert (WAVE.hip_phase_deg[a - 1] - WAVE.hip_phase_deg[b - 1]) % 360 == 180


def test_joint_order_is_the_urdf_order_and_leg_1_is_front_right():
    import pinocchio as pin

    from components.robot.urdf import URDF_PATH

    model = pin.buildModelFromUrdf(str(URDF_PATH), pin.JointModelFreeFlyer())
    assert tuple(model.names[2:]) == JOINT_NAMES                        # as Pinocchio reads the URDF
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    hips = {LEG_POSITIONS[leg - 1]: data.oMi[model.getJointId(joint_name(joint_index(leg, 1)))].translation
            for leg in range(1, 7)}
    assert hips["FR"][0] > 0 > hips["FR"][1] and hips["FL"][0] > 0 < hips["FL"][1]      # x forward, y left
    assert hips["RR"][0] < 0 > hips["RR"][1] and abs(hips["MR"][0]) < 1e-12 and hips["ML"][1] > 0
    with pytest.raises(ValueError):
        joint_index(7, 1)
