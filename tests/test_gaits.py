"""Gait tables against the paper (Table 4, Fig. 4) and the leg naming."""

from __future__ import annotations

import numpy as np
import pytest

from components.cpg.gaits import GAITS, QUADRUPED, TRIPOD, WAVE, ring_adjacency, swing_sets, table4_consistency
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


def test_all_topology_is_complete():
    for gait in GAITS:
        assert gait.adjacency("all").sum() == 30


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
    assert WAVE.duty_factor == pytest.approx(5 / 6)
    phases = sorted(p % 360 for p in WAVE.hip_phase_deg)
    assert np.diff(phases).tolist() == [60] * 5
    # contralateral pairs (1,6), (2,5), (3,4) are half a cycle apart
    for a, b in ((1, 6), (2, 5), (3, 4)):
        assert (WAVE.hip_phase_deg[a - 1] - WAVE.hip_phase_deg[b - 1]) % 360 == 180


def test_duty_factors_give_the_named_support():
    # legs on the ground at any time = 6 * duty factor: tripod 3, quadruped 4.5 (4 or 5), wave 5
    assert [round(6 * g.duty_factor, 2) for g in GAITS] == [3.0, 4.5, 5.0]


def test_joint_naming_is_leg_major():
    assert JOINT_NAMES[:4] == ("leg1_hip", "leg1_knee", "leg1_ankle", "leg2_hip")
    assert joint_index(6, 3) == 17 and joint_name(17) == "leg6_ankle"
    assert LEG_POSITIONS[0] == "FR" and LEG_POSITIONS[5] == "FL"
    with pytest.raises(ValueError):
        joint_index(7, 1)
