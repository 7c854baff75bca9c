"""The robot's one parameter table (paper Tables 1-3), in our frame (x forward, y left, z up).

Table 2 gives hip positions (d_x, d_y) in a frame whose +y is our forward; DESIGN.md: our
x = y_T2, our y = -x_T2. Hip yaw frames point outward (polar angle of the hip). Inertias come
from documented shapes: every link a solid box along its length (`LinkShape`), the body a solid
box of Table 1's size carrying the mass the legs do not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from components.leg_geometry import LINK_LENGTHS_M as LINK_LENGTHS_M
from components.leg_geometry import STANDING_JOINT_ANGLES_RAD as STANDING_JOINT_ANGLES_RAD
from components.leg_geometry import TABLE2_DX_MM as TABLE2_DX_MM
from components.leg_geometry import TABLE2_DY_MM as TABLE2_DY_MM
from components.leg_geometry import TABLE2_PHI_DEG as TABLE2_PHI_DEG
from components.leg_geometry import hip_position_m as hip_position_m
from components.leg_geometry import hip_yaw_outward_rad as hip_yaw_outward_rad
from components.legs import LEG_NUMBERS

TOTAL_MASS_KG = 1.995                       # Table 1
BODY_SIZE_M = (0.24, 0.185, 0.045)          # Table 1: length, width, height
LINK_MASSES_KG = (0.0186, 0.128, 0.0563)    # Table 1: links i1, i2, i3


@dataclass(frozen=True)
class LinkShape:
    """A solid box along the link's x axis: length from the table, cross-section ours (m)."""

    length_m: float
    mass_kg: float
    width_m: float
    height_m: float

    def inertia_kg_m2(self) -> tuple[float, float, float]:
        """Principal inertia (Ixx, Iyy, Izz) about the box's centre."""
        m, a, b, c = self.mass_kg, self.length_m, self.width_m, self.height_m
        return (m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12)


#: Cross-sections: links 1 and 2 carry an AX-12 servo (32 x 50 x 40 mm case, Robotis datasheet),
#: so 32 x 40 mm; the tibia a 20 x 10 mm bracket. These set inertias only, not the kinematics.
LINK_SHAPES: tuple[LinkShape, ...] = (
    LinkShape(LINK_LENGTHS_M[0], LINK_MASSES_KG[0], 0.032, 0.040),
    LinkShape(LINK_LENGTHS_M[1], LINK_MASSES_KG[1], 0.032, 0.040),
    LinkShape(LINK_LENGTHS_M[2], LINK_MASSES_KG[2], 0.020, 0.010),
)
BODY_MASS_KG = TOTAL_MASS_KG - len(LEG_NUMBERS) * sum(LINK_MASSES_KG)


def table2_phi_literal_rad(leg: int) -> float:
    """Table 2's phi_i taken literally, turned into our frame (a -90 deg frame rotation)."""
    return math.radians(TABLE2_PHI_DEG[leg - 1]) - math.pi / 2


def body_inertia_kg_m2() -> tuple[float, float, float]:
    length, width, height = BODY_SIZE_M
    m = BODY_MASS_KG
    return (m * (width**2 + height**2) / 12, m * (length**2 + height**2) / 12, m * (length**2 + width**2) / 12)


#: The body's four bottom corners (our frame), where it can touch the ground; names in URDF order.
BODY_CORNER_NAMES: tuple[str, ...] = ("body_corner_fr", "body_corner_fl", "body_corner_rl", "body_corner_rr")


def body_corner_positions_m() -> tuple[tuple[float, float, float], ...]:
    """Bottom corners of the body box, in BODY_CORNER_NAMES order (m)."""
    half_l, half_w, half_h = (s / 2 for s in BODY_SIZE_M)
    return ((half_l, -half_w, -half_h), (half_l, half_w, -half_h), (-half_l, half_w, -half_h),
            (-half_l, -half_w, -half_h))

