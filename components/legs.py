"""The one leg order and joint naming used everywhere (CPG, robot, logs, analysis).

Legs are numbered as in the paper (Table 2), 1..6 around the body. In our frame (x forward,
y left, z up; DESIGN.md) leg 1 is front-right and the numbering runs clockwise seen from above:

    leg 1 FR, leg 2 MR, leg 3 RR, leg 4 RL, leg 5 ML, leg 6 FL

Joints per leg follow Table 3: joint 1 hip (yaw), joint 2 knee (pitch), joint 3 ankle (pitch).
Flat index of (leg i, joint j) with i = 1..6, j = 1..3 is 3*(i-1) + (j-1).
"""

from __future__ import annotations

N_LEGS = 6
JOINTS_PER_LEG = 3
N_JOINTS = N_LEGS * JOINTS_PER_LEG

LEG_NUMBERS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
LEG_POSITIONS: tuple[str, ...] = ("FR", "MR", "RR", "RL", "ML", "FL")
JOINT_KINDS: tuple[str, ...] = ("hip", "knee", "ankle")
#: Legs on the right side (y < 0): their hip yaw moves the foot forward for a positive angle.
RIGHT_LEGS: tuple[int, ...] = (1, 2, 3)


def joint_index(leg: int, joint: int) -> int:
    """Flat index of joint `joint` (1..3) of leg `leg` (1..6)."""
    if leg not in LEG_NUMBERS or not 1 <= joint <= JOINTS_PER_LEG:
        raise ValueError(f"no joint {joint} on leg {leg}")
    return JOINTS_PER_LEG * (leg - 1) + (joint - 1)


def joint_name(index: int) -> str:
    """Name of flat joint index `index`, e.g. 0 -> 'leg1_hip'."""
    leg, joint = divmod(index, JOINTS_PER_LEG)
    return f"leg{leg + 1}_{JOINT_KINDS[joint]}"


JOINT_NAMES: tuple[str, ...] = tuple(joint_name(i) for i in range(N_JOINTS))
