"""Closed-form leg kinematics of the paper: eq. (4) and eq. (6), printed and corrected.

All functions take one leg's joint angles theta = (theta_1, theta_2, theta_3) in rad and the hip
direction phi (rad) in the body frame; eq. (4)/(6) depend on phi + theta_1 only.
"""

from __future__ import annotations

import numpy as np

from components.leg_geometry import LINK_LENGTHS_M
from components.leg_geometry import foot_position_eq4 as foot_position_eq4


def jacobian_eq6_corrected(phi_rad: float, theta: np.ndarray,
                           lengths_m: tuple[float, float, float] = LINK_LENGTHS_M) -> np.ndarray:
    """d(eq. 4)/d(theta), shape (3, 3): eq. (6) with its parentheses put right (DESIGN.md)."""
    l1, l2, l3 = lengths_m
    t1, t2, t3 = theta
    s1, c1 = np.sin(phi_rad + t1), np.cos(phi_rad + t1)
    reach = l1 + l2 * np.cos(t2) + l3 * np.cos(t2 + t3)
    lift = l2 * np.sin(t2) + l3 * np.sin(t2 + t3)
    return np.array([[-s1 * reach, -c1 * lift, -c1 * l3 * np.sin(t2 + t3)],
                     [c1 * reach, -s1 * lift, -s1 * l3 * np.sin(t2 + t3)],
                     [0.0, l2 * np.cos(t2) + l3 * np.cos(t2 + t3), l3 * np.cos(t2 + t3)]])


def jacobian_eq6_printed(phi_rad: float, theta: np.ndarray,
                         lengths_m: tuple[float, float, float] = LINK_LENGTHS_M) -> np.ndarray:
    """Eq. (6) exactly as printed: the sin/cos of theta_1 sit inside the last term's parentheses."""
    l1, l2, l3 = lengths_m
    t1, t2, t3 = theta
    s1, c1 = np.sin(phi_rad + t1), np.cos(phi_rad + t1)
    c2, s2, c23, s23 = np.cos(t2), np.sin(t2), np.cos(t2 + t3), np.sin(t2 + t3)
    return np.array([[-(l1 + l2 * c2 + l3 * c23 * s1), -(l2 * s2 + l3 * s23 * c1), -l3 * s23 * c1],
                     [(l1 + l2 * c2 + l3 * c23 * c1), -(l2 * s2 + l3 * s23 * s1), -l3 * s23 * s1],
                     [0.0, l2 * c2 + l3 * c23, l3 * c23]])


def foot_transform_eq3(hip_xy_m: tuple[float, float], phi_rad: float, theta: np.ndarray,
                       lengths_m: tuple[float, float, float] = LINK_LENGTHS_M) -> np.ndarray:
    """Eq. (3): the foot frame {O_i3} (DH axes: z_3 along the last joint axis) in the body frame, (4, 4)."""
    _, t2, t3 = theta
    psi = phi_rad + theta[0]
    c1, s1, c23, s23 = np.cos(psi), np.sin(psi), np.cos(t2 + t3), np.sin(t2 + t3)
    transform = np.eye(4)
    transform[:3, :3] = [[c1 * c23, -c1 * s23, s1], [s1 * c23, -s1 * s23, -c1], [s23, c23, 0.0]]
    transform[:3, 3] = foot_position_eq4(hip_xy_m, phi_rad, theta, lengths_m)
    return transform
