"""Gait tables: body-layer phases, coupling topology and duty factor of each gait.

Table 4 of the paper gives, for the tripod and quadruped gaits, the phase of each hip oscillator
(the theta_i1 column) and the matrix theta_mn^ij = 360 * M[i][m] of phase differences used in the
coupling. Both are stored here as printed; `table4_consistency` checks that they agree
(theta_mn^ij = theta_m1 - theta_i1, DESIGN.md) wherever the matrix has an entry.

Coupling topology "paper": an edge i-m wherever Table 4's matrix entry is non-zero. The tripod
matrix proves that a zero means "not coupled": its entry (1, 4) is 0 although legs 1 and 4 are in
antiphase. So the tripod couples a ring of neighbours 1-2-3-4-5-6-1 and the quadruped every pair but
1-4 and 2-5. Topology "all": every pair coupled (offered because the ring has stable twisted states).

The five-leg-support ("wave") gait is named but not tabulated in the paper. Ours: one leg in swing
at a time, a back-to-front wave on each side, the two sides half a cycle apart:
order of swing RR(3), MR(2), FR(1), RL(4), ML(5), FL(6), each 60 deg after the previous; its
"paper" topology is the same neighbour ring as the tripod.

Phase convention: oscillator x = r cos(psi), psi = omega t + theta; a larger theta leads
(swings earlier). Duty factor beta = share of the cycle a foot is on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

F = Fraction


@dataclass(frozen=True)
class Gait:
    """One gait: hip phases (deg), Table 4-style matrix (fractions of 360, or None) and duty factor."""

    name: str
    index: int
    hip_phase_deg: tuple[float, ...]
    matrix_turns: tuple[tuple[Fraction, ...], ...] | None
    duty_factor: float
    source: str

    def hip_phase_rad(self) -> np.ndarray:
        """Shape (6,)."""
        return np.deg2rad(np.array(self.hip_phase_deg, dtype=float))

    def adjacency(self, topology: str) -> np.ndarray:
        """Shape (6, 6), 1.0 where hips i and m are coupled."""
        if topology == "all":
            return np.ones((6, 6)) - np.eye(6)
        if topology != "paper":
            raise ValueError(f"unknown topology '{topology}' (expected 'paper' or 'all')")
        if self.matrix_turns is None:
            return ring_adjacency()
        return np.array([[1.0 if entry != 0 else 0.0 for entry in row] for row in self.matrix_turns])


def ring_adjacency() -> np.ndarray:
    """Shape (6, 6): neighbours around the body, 1-2-3-4-5-6-1."""
    adjacency = np.zeros((6, 6))
    for i in range(6):
        adjacency[i, (i + 1) % 6] = adjacency[(i + 1) % 6, i] = 1.0
    return adjacency


TRIPOD = Gait(
    name="tripod", index=0,
    hip_phase_deg=(0, 180, 0, 180, 0, 180),
    matrix_turns=(
        (F(0), F(1, 2), F(0), F(0), F(0), F(1, 2)),
        (F(-1, 2), F(0), F(-1, 2), F(0), F(0), F(0)),
        (F(0), F(1, 2), F(0), F(1, 2), F(0), F(0)),
        (F(0), F(0), F(-1, 2), F(0), F(-1, 2), F(0)),
        (F(0), F(0), F(0), F(1, 2), F(0), F(1, 2)),
        (F(-1, 2), F(0), F(0), F(0), F(-1, 2), F(0)),
    ),
    duty_factor=0.5,
    source="Table 4 (tripod column and matrix), Fig. 4A: sets {1,3,5} and {2,4,6}",
)

QUADRUPED = Gait(
    name="quadruped", index=1,
    hip_phase_deg=(0, 180, 90, 0, 180, 270),
    matrix_turns=(
        (F(0), F(2, 4), F(1, 4), F(0), F(2, 4), F(3, 4)),
        (F(-2, 4), F(0), F(-1, 4), F(-2, 4), F(0), F(1, 4)),
        (F(-1, 4), F(1, 4), F(0), F(-1, 4), F(1, 4), F(2, 4)),
        (F(0), F(2, 4), F(1, 4), F(0), F(2, 4), F(3, 4)),
        (F(-2, 4), F(0), F(-1, 4), F(-2, 4), F(0), F(1, 4)),
        (F(-3, 4), F(-1, 4), F(-2, 4), F(-3, 4), F(-1, 4), F(0)),
    ),
    duty_factor=0.75,
    source="Table 4 (quadruped column and matrix), Fig. 4B: sets {3}, {1,4}, {6}, {2,5} in turn",
)

WAVE = Gait(
    name="wave", index=2,
    hip_phase_deg=(0, 60, 120, 300, 240, 180),
    matrix_turns=None,
    duty_factor=5.0 / 6.0,
    source="ours (the paper names the five-leg-support gait, Sec. 3, but gives no table)",
)

#: Table 4's quadruped has no mirror image that is a time shift of itself, so it crabs (the stroke-and-gaits
#: issue: 30 cm and -27 deg in 20 s on flat ground). Ours: four phases whose left/right mirror (legs 1<->6, 2<->5,
#: 3<->4) is the same pattern half a cycle later, a back-to-front wave on each side (RR, MR, FR; ML, FL, RL).
MIRROR_QUADRUPED = Gait(
    name="mirror_quadruped", index=3,
    hip_phase_deg=(90, 180, 0, 180, 0, 270),
    matrix_turns=None,
    duty_factor=0.75,
    source="ours (a mirror-symmetric four-phase pattern beside Table 4's): sets {3,5}, {6}, {2,4}, {1} in turn",
)

GAITS: tuple[Gait, ...] = (TRIPOD, QUADRUPED, WAVE, MIRROR_QUADRUPED)
GAIT_BY_NAME: dict[str, Gait] = {g.name: g for g in GAITS}
TOPOLOGIES: tuple[str, ...] = ("paper", "all")


def table4_consistency(gait: Gait) -> float:
    """Largest |theta_mn^ij - (theta_m1 - theta_i1)| in deg (mod 360) over the matrix's entries."""
    if gait.matrix_turns is None:
        return 0.0
    worst = 0.0
    for i, row in enumerate(gait.matrix_turns):
        for m, turns in enumerate(row):
            if turns == 0:
                continue
            expected = gait.hip_phase_deg[m] - gait.hip_phase_deg[i]
            difference = (float(turns) * 360.0 - expected + 180.0) % 360.0 - 180.0
            worst = max(worst, abs(difference))
    return worst


def swing_sets(gait: Gait) -> list[list[int]]:
    """Legs (1..6) grouped by equal hip phase, in cyclic swing order (a larger phase leads)."""
    phases = sorted({p % 360 for p in gait.hip_phase_deg}, reverse=True)
    return [[i + 1 for i, p in enumerate(gait.hip_phase_deg) if p % 360 == phase] for phase in phases]
