"""Ground contact: the terrain (a course of regions along x), penalty contact with stick-slip friction,
Bekker's plastic sinkage, and granular resistive force theory (RFT). model.cpp implements the same.

**Surface.** A course is a list of regions along x, each with its own slope (rising along +x),
friction coefficient and contact law; the surface height is continuous and passes through the
origin in the first region (whose start is -infinity). A point belongs to the region its x lies in,
and its penetration is measured along that region's normal n = (-sin s, 0, cos s):
delta = n . (o - p) for a point o of the region's plane. One terrain without a course is a course of
one region.

**Penalty contact (laws rigid and bekker)**, at the six feet and the four body corners:

    f_n = max(0, k (delta - d) + c ddelta/dt)                               (no pulling)
    f_t = -k_t (p_t - a) - c_t v_t,  |f_t| <= mu f_n                        (stick-slip)

d is the plastic sinkage (law bekker): the elastic force is capped by Bekker's pressure-sinkage law
f_y = A (k_c / b + k_phi) delta^n (pad width b, area A = b^2); where k (delta - d) would exceed f_y
the ground yields and d grows, so loading work is lost; a foot above the surface finds fresh ground.
Friction: a spring-damper to an anchor a on the surface (stick), capped at mu f_n; when capped the
anchor slides so the spring holds exactly mu f_n (slip). Out of contact the anchor follows the point.

**Resistive force theory (law rft)**, Li, Zhang and Goldman, Science 339 (2013) 1408: the stress
on a small plate element at depth |z| below the surface is alpha(beta, gamma) |z|, with beta the
plate's attack angle and gamma the intrusion angle of its motion in the vertical plane that holds
the plate's normal (`rft_alpha`). The elements are each tibia in RFT_SEGMENTS plates (width 20 mm,
the face across the tibia's axis that the motion pushes), the foot's end cap (a 2 x 2 cm pad facing
along the tibia) and the body's bottom (four quarter plates at its corners, facing down). Only an
element's leading surface takes load. RFT is quasi-static and depends on the direction of motion
only, which is undefined at rest: `rft_contact` makes it the yield law of a plastic contact (an
elastic stick to an anchor in the medium below RFT's resistance, slip at RFT's force above it), so a
standing foot is held without creep and a moving plate meets alpha(beta, gamma) |z| A.

Each evaluation also returns the local stiffness K = -df/dp and damping C = -df/dpdot (3x3), for the
linearly implicit integration. Evaluating is pure: the new anchors and sinkage are returned, and the
caller decides to keep them (once per sub-step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Contact laws of a region.
RIGID, BEKKER, RFT = 0, 1, 2
LAWS: tuple[str, ...] = ("rigid", "bekker", "rft")
#: The most regions a course may have (the FMU's parameter arrays).
MAX_REGIONS = 8
#: RFT elements per tibia.
RFT_SEGMENTS = 4
#: Li et al. (2013), supplementary Table S2, the generic form's Fourier coefficients (dimensionless: they
#: sum to alpha_z = 1 for a horizontal plate pushed straight down; the medium's scale zeta carries N/m^3).
RFT_COEFFICIENTS = {"A00": 0.206, "A10": 0.169, "B11": 0.212, "B01": 0.358, "B-11": 0.055,
                    "C11": -0.124, "C01": 0.253, "C-11": 0.007, "D10": 0.088}


@dataclass(frozen=True)
class TerrainParameters:
    """Contact and terrain parameters (SI units); a course's regions override slope, friction and law."""

    friction: float = 0.5
    normal_stiffness_n_per_m: float = 2.0e4
    normal_damping_n_s_per_m: float = 20.0
    tangential_stiffness_n_per_m: float = 2.0e4
    tangential_damping_n_s_per_m: float = 20.0
    slope_rad: float = 0.0
    law: int = RIGID                    #: RIGID, BEKKER or RFT
    #: Bekker pressure-sinkage parameters: k_c in N/m^(n+1), k_phi in N/m^(n+2), exponent n.
    bekker_kc: float = 0.0
    bekker_kphi: float = 0.0
    bekker_n: float = 1.0
    foot_pad_width_m: float = 0.02
    rft_zeta_n_per_m3: float = 0.0     #: the medium's RFT scale: alpha_z of a horizontal plate pushed down
    rft_yield_displacement_m: float = 5e-3   #: elastic travel of an RFT plate before it yields (alpha of it)
    rft_relaxation_time_s: float = 0.02      #: an RFT plate's damping over its stiffness (overdamped: no rebound)

    def normal(self) -> np.ndarray:
        """Unit normal of the terrain plane, shape (3,)."""
        return np.array([-math.sin(self.slope_rad), 0.0, math.cos(self.slope_rad)])

    def sinkage_coefficient(self) -> float:
        """A (k_c / b + k_phi): the yield force at one metre of sinkage (N/m^n)."""
        b = self.foot_pad_width_m
        return b * b * (self.bekker_kc / b + self.bekker_kphi)


@dataclass(frozen=True)
class Region:
    """One part of a course, from start_x_m to the next region's start."""

    start_x_m: float
    slope_rad: float
    friction: float
    law: int

    @property
    def normal(self) -> np.ndarray:
        return np.array([-math.sin(self.slope_rad), 0.0, math.cos(self.slope_rad)])


@dataclass(frozen=True)
class Course:
    """Regions along x (the first from -infinity), continuous surface through the origin."""

    regions: tuple[Region, ...]
    offsets: tuple[float, ...] = field(init=False)      #: region i's plane: n_i . p = offsets[i]

    def __post_init__(self) -> None:
        if not 1 <= len(self.regions) <= MAX_REGIONS:
            raise ValueError(f"a course has 1 to {MAX_REGIONS} regions, got {len(self.regions)}")
        starts = [r.start_x_m for r in self.regions[1:]]
        if any(b <= a for a, b in zip(starts, starts[1:], strict=False)):
            raise ValueError("course regions must start at increasing x")
        offsets, x, height, slope = [0.0], 0.0, 0.0, self.regions[0].slope_rad
        for region in self.regions[1:]:       # the surface is continuous at every region's start
            height += math.tan(slope) * (region.start_x_m - x)
            offsets.append(float(region.normal @ np.array([region.start_x_m, 0.0, height])))
            x, slope = region.start_x_m, region.slope_rad
        object.__setattr__(self, "offsets", tuple(offsets))

    @classmethod
    def single(cls, terrain: TerrainParameters) -> Course:
        return cls((Region(0.0, terrain.slope_rad, terrain.friction, terrain.law),))

    def index(self, x_m: float) -> int:
        """The region that holds x."""
        i = 0
        for k, region in enumerate(self.regions[1:], start=1):
            if x_m >= region.start_x_m:
                i = k
        return i

    def height_above(self, p: np.ndarray) -> tuple[float, int]:
        """(signed distance of p above its region's surface, along the region's normal; the region)."""
        i = self.index(float(p[0]))
        return float(self.regions[i].normal @ p) - self.offsets[i], i

    def wall(self, p: np.ndarray) -> tuple[float, np.ndarray, int] | None:
        """The nearest side face of a rigid region's block where it meets a granular (RFT) one: (distance of p
        inside the face, the face's outward normal (3,), the granular region beyond it); None in a non-rigid
        region or with no such neighbour. A foot sunk in sand that walks back onto the floor meets this wall,
        not the floor's top."""
        i = self.index(float(p[0]))
        if self.regions[i].law != RIGID:
            return None
        faces = []
        if i > 0 and self.regions[i - 1].law == RFT:
            faces.append((float(p[0]) - self.regions[i].start_x_m, np.array([-1.0, 0.0, 0.0]), i - 1))
        if i + 1 < len(self.regions) and self.regions[i + 1].law == RFT:
            faces.append((self.regions[i + 1].start_x_m - float(p[0]), np.array([1.0, 0.0, 0.0]), i + 1))
        return min(faces, key=lambda face: face[0]) if faces else None

    def granular_surface(self, p: np.ndarray) -> tuple[np.ndarray, float]:
        """Where RFT acts on a point: (the sand's surface normal (3,), the point's depth below it, 0 if not in
        sand). In an RFT region, its own surface; inside a floor block's wall layer (nearer the side face than
        the top), the sand beyond the face: a foot pressed against the wall is in that sand."""
        height, i = self.height_above(p)
        if self.regions[i].law == RFT:
            return self.regions[i].normal, max(0.0, -height)
        face = self.wall(p) if height < 0.0 else None
        if face is None or face[0] >= -height:
            return self.regions[i].normal, 0.0
        k = face[2]
        return self.regions[k].normal, max(0.0, self.offsets[k] - float(self.regions[k].normal @ p))

    def surface_height(self, x_m: float) -> float:
        """Height of the surface at x (m)."""
        i = self.index(x_m)
        region = self.regions[i]
        return (self.offsets[i] + math.sin(region.slope_rad) * x_m) / math.cos(region.slope_rad)


def course_from_parameters(values: dict[str, object]) -> Course:
    """The Course that a robot instance's parameter values describe (fmu.py's names; one region without a course)."""
    n = int(values.get("course_regions", 0) or 0)
    if n == 0:
        return Course((Region(0.0, float(values.get("slope", 0.0)), float(values.get("friction", 0.5)),
                              int(values.get("granular_model", RIGID))),))
    return Course(tuple(Region(float(values["course_start"][i]), float(values["course_slope"][i]),
                               float(values["course_friction"][i]), int(values["course_law"][i])) for i in range(n)))


#: Terrain presets. Sources:
#: - flat: a hard floor (a board) under plastic feet: mu = 0.5, the textbook static coefficient for wood on
#:   wood and metal on wood (kinetic 0.3; e.g. Hill's table of static and kinetic coefficients); nobody
#:   measured the paper's floor. Stiffness 2e4 N/m: 0.3 mm sinking under one of three stance feet
#:   (6.5 N). Damping 20 N.s/m: 0.12 of critical for a sixth of the robot's mass on a foot
#:   (c / (2 sqrt(k m / 6)) = 20 / 164), a restitution of about 0.7 (hard plastic on wood). The
#:   tangential spring-damper (k_t, c_t) acts on a light foot, and c_t / m_foot sets the stiffest mode:
#:   heavier damping (100 N.s/m) changes the 20 s walking speed by < 0.5 % but makes 1 ms sub-steps 36 %
#:   off the converged speed, while at 20 N.s/m they are within 0.1 %.
#: - sand_paper: the same rigid support with an abrasive surface, mu = 1.0: an assumption (twice the
#:   floor's), not a measured value.
#: - soft_sand: dry sand by RFT, zeta chosen so that RFT's pressure under a horizontal plate at 1 cm depth
#:   equals Bekker's for Wong's dry sand below, (k_c / b + k_phi) z^n / z at z = 1 cm, b = 2 cm: 1.00 N/cm^3
#:   (the two presets are the same sand). The 3D-RFT material scaling xi = rho g (894 mu^3 - 386 mu^2 +
#:   89 mu) (Agarwal, Goldman, Kamrin, PNAS 2023) gives 1.14 N/cm^3 for it (rho = 1600 kg/m^3,
#:   mu = tan 28 deg). The fit of the generic form includes the plate-grain friction of the paper's
#:   plates; mu = tan 28 deg (sand on sand) is the body corners' and feet's penalty friction where a
#:   region is rigid.
#: - soft_sand_bekker: the same dry sand by Bekker's law, Wong, Theory of Ground Vehicles (4th ed.,
#:   Table 2.3, "dry sand, Land Locomotion Lab"): n = 1.1, k_c = 0.99 kN/m^(n+1), k_phi = 1528.43
#:   kN/m^(n+2), friction angle 28 deg -> mu = tan 28 deg = 0.53. A 2 x 2 cm foot pad.
#: - up_slope_10deg: the flat floor tilted 10 deg (mu = 0.5 > tan 10 deg = 0.176: it holds).
#: The largest sub-step at which the shipped scenarios of each contact law converge (bench/substep_convergence.py:
#: velocity, energy and foot slip against 0.25 ms; rigid 1 ms, 1.17 % at worst, 2 ms 16 % off; Bekker 2 ms,
#: 0.67 %; RFT 0.5 ms, 1.11 %, 1 ms 3 % off in foot slip). A terrain or course preset sets the robot's sub_step
#: to the smallest of its regions' laws; an explicit `sub_step` parameter overrides it.
CONVERGED_SUB_STEP_S: dict[int, float] = {RIGID: 1e-3, BEKKER: 2e-3, RFT: 0.5e-3}
SAND_FRICTION = math.tan(math.radians(28.0))
WONG_DRY_SAND = {"bekker_kc": 0.99e3, "bekker_kphi": 1528.43e3, "bekker_n": 1.1}
#: Bekker's pressure at 1 cm under the 2 cm pad, per metre of depth: 0.9956 N/cm^3.
SAND_RFT_ZETA_N_PER_M3 = ((WONG_DRY_SAND["bekker_kc"] / 0.02 + WONG_DRY_SAND["bekker_kphi"])
                          * 0.01 ** WONG_DRY_SAND["bekker_n"] / 0.01)
PRESETS: dict[str, TerrainParameters] = {
    "flat": TerrainParameters(),
    "sand_paper": TerrainParameters(friction=1.0),
    "soft_sand": TerrainParameters(friction=SAND_FRICTION, law=RFT, rft_zeta_n_per_m3=SAND_RFT_ZETA_N_PER_M3,
                                   **WONG_DRY_SAND),
    "soft_sand_bekker": TerrainParameters(friction=SAND_FRICTION, law=BEKKER, **WONG_DRY_SAND),
    "up_slope_10deg": TerrainParameters(slope_rad=math.radians(10.0)),
}

#: Where each preset's numbers come from (the long form is the comment above PRESETS), for the README's table.
PRESET_SOURCES: dict[str, str] = {
    "flat": "a floor board under plastic feet: mu = 0.5 is the textbook static value for wood on wood and metal on "
            "wood (kinetic 0.3); no measurement of the paper's floor exists",
    "sand_paper": "the same support with an abrasive surface: an assumption (twice the floor's), not a measured value",
    "soft_sand": "RFT with Li et al.'s generic coefficients; zeta from Bekker's pressure of the same sand at 1 cm "
                 "under the 2 cm pad; mu = tan 28 deg on the rigid parts of a course",
    "soft_sand_bekker": "Wong, *Theory of Ground Vehicles*, Table 2.3, dry sand (LLL): n = 1.1, k_c = 0.99 "
                        "kN/m^(n+1), k_phi = 1528.43 kN/m^(n+2), 2 x 2 cm pad; mu = tan 28 deg, its friction angle",
    "up_slope_10deg": "the flat floor tilted; mu > tan 10 deg = 0.176",
}
LAW_NAMES = {RIGID: "rigid", BEKKER: "Bekker", RFT: "RFT"}


def preset_table_markdown() -> str:
    """components/robot/README.md's table of the terrain presets, from PRESETS (a test keeps the README current)."""
    lines = ["| preset | law | mu | k (N/m) | c (N.s/m) | zeta (N/cm^3) | slope | sub-step | source |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, t in PRESETS.items():
        penalty = t.law != RFT
        cells = (name, LAW_NAMES[t.law], f"{t.friction:.2f}", f"{t.normal_stiffness_n_per_m:.0e}" if penalty else "-",
                 f"{t.normal_damping_n_s_per_m:g}" if penalty else "-",
                 f"{t.rft_zeta_n_per_m3 * 1e-6:.4f}" if t.law == RFT else "-", f"{math.degrees(t.slope_rad):g} deg",
                 f"{CONVERGED_SUB_STEP_S[t.law] * 1e3:g} ms", PRESET_SOURCES[name])
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


@dataclass(frozen=True)
class ContactResult:
    """Force on the robot at the point (3,), K and C (3, 3), the updated anchor (3,) and sinkage."""

    force_n: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    anchor_m: np.ndarray
    sinkage_m: float
    active: bool
    slipping: bool = False
    normal: np.ndarray | None = None      #: the surface normal the contact acts along (3,): the region's or a wall's


def contact_force(position_m: np.ndarray, velocity_m_per_s: np.ndarray, anchor_m: np.ndarray, sinkage_m: float,
                  terrain: TerrainParameters, course: Course | None = None,
                  force_slip: bool = False, released: bool = False) -> ContactResult:
    """The penalty law for one point (the region's law rigid or bekker; none under rft); arrays of shape (3,).

    `force_slip`: take the friction at the cone's limit (a later pass of a step that left the cone).
    `released`: no force (a later pass of a step whose contact would have pulled: it leaves the ground).
    A slipping contact's friction is mu times the normal force at the step's end (a K and C coupling the
    normal motion into the tangential force), so the force it applies stays on the cone."""
    course = course or Course.single(terrain)
    height, index = course.height_above(position_m)
    region = course.regions[index]
    n = region.normal
    penetration = -height
    wall = course.wall(position_m) if penetration > 0.0 else None
    if wall is not None and wall[0] < penetration:      # nearer the block's side face than its top
        penetration, n = wall[0], wall[1]
        height = -penetration
    penetration_rate = -float(n @ velocity_m_per_s)
    on_plane = position_m - height * n
    zero = np.zeros((3, 3))
    if penetration <= 0.0 or region.law == RFT:
        return ContactResult(np.zeros(3), zero, zero, on_plane, 0.0, False)
    plastic = region.law == BEKKER
    if not plastic:
        sinkage_m = 0.0
    compression = penetration - sinkage_m
    if compression <= 0.0:
        return ContactResult(np.zeros(3), zero, zero, on_plane, sinkage_m, False)
    k = terrain.normal_stiffness_n_per_m
    elastic = k * compression
    stiffness_n = k
    if plastic:
        yield_force = terrain.sinkage_coefficient() * penetration ** terrain.bekker_n
        if elastic >= yield_force:
            sinkage_m = penetration - yield_force / k
            elastic = yield_force
            stiffness_n = terrain.bekker_n * yield_force / penetration
    normal_force = elastic + terrain.normal_damping_n_s_per_m * penetration_rate
    if normal_force <= 0.0 or released:
        return ContactResult(np.zeros(3), zero, zero, on_plane, sinkage_m, False, normal=n)
    tangential_velocity = velocity_m_per_s - float(n @ velocity_m_per_s) * n
    kt, ct = terrain.tangential_stiffness_n_per_m, terrain.tangential_damping_n_s_per_m
    stretch = on_plane - anchor_m
    stretch = stretch - float(n @ stretch) * n          # tangential (an anchor from another face has a normal part)
    trial = -kt * stretch - ct * tangential_velocity
    trial_norm = float(np.linalg.norm(trial))
    limit = region.friction * normal_force
    nn = np.outer(n, n)
    tangent = np.eye(3) - nn
    slipping = trial_norm > limit or (force_slip and trial_norm > 0.0)
    damping_n = terrain.normal_damping_n_s_per_m
    if not slipping:
        friction, anchor = trial, anchor_m
        stiffness = stiffness_n * nn + kt * tangent
        damping = damping_n * nn + ct * tangent
    else:
        direction = trial / trial_norm
        friction = direction * limit
        anchor = on_plane + (friction + ct * tangential_velocity) / kt
        coupling = region.friction * np.outer(direction, n)     # d(friction) = mu direction d(f_n)
        stiffness = stiffness_n * (nn + coupling)
        damping = damping_n * (nn + coupling)
    return ContactResult(normal_force * n + friction, stiffness, damping, anchor, sinkage_m, True, slipping, n)


def applied_force(result: ContactResult, velocity: np.ndarray, next_velocity: np.ndarray, h: float) -> np.ndarray:
    """The force a contact actually applied over a linearly implicit step: f - h K v+ - C (v+ - v), (3,)."""
    return result.force_n - h * (result.stiffness @ next_velocity) - result.damping @ (next_velocity - velocity)


def outside_cone(result: ContactResult, force: np.ndarray, normal: np.ndarray, friction: float) -> bool:
    """Whether an applied contact force leaves the friction cone |f_t| <= mu f_n (by more than 1e-9 relative)."""
    f_n = float(normal @ force)
    f_t = float(np.linalg.norm(force - f_n * normal))
    return result.active and not result.slipping and f_t > friction * max(f_n, 0.0) * (1 + 1e-9) + 1e-12


# ---------------------------------------------------------------------------- resistive force theory


def rft_alpha(beta_rad: float, gamma_rad: float) -> tuple[float, float]:
    """The generic form's (alpha_z, alpha_x) per unit zeta, for beta, gamma in [-pi, pi] (Li et al. 2013).

    beta: the plate's attack angle (0 horizontal); gamma: the intrusion angle of its velocity (positive
    downward). Outside |gamma| <= pi/2 the fit is mirrored: beta -> -beta, gamma -> +-pi - gamma, alpha_x
    flips sign. beta is taken into [-pi/2, pi/2] (a plate is the same turned by pi)."""
    beta = (beta_rad + math.pi / 2) % math.pi - math.pi / 2
    gamma = (gamma_rad + math.pi) % (2 * math.pi) - math.pi
    sign = 1.0
    if gamma > math.pi / 2:
        beta, gamma, sign = -beta, math.pi - gamma, -1.0
    elif gamma < -math.pi / 2:
        beta, gamma, sign = -beta, -math.pi - gamma, -1.0
    c = RFT_COEFFICIENTS
    alpha_z = (c["A00"] + c["A10"] * math.cos(2 * beta) + c["B11"] * math.sin(2 * beta + gamma)
               + c["B01"] * math.sin(gamma) + c["B-11"] * math.sin(-2 * beta + gamma))
    alpha_x = (c["C11"] * math.cos(2 * beta + gamma) + c["C01"] * math.cos(gamma)
               + c["C-11"] * math.cos(-2 * beta + gamma) + c["D10"] * math.sin(2 * beta))
    return alpha_z, sign * alpha_x


@dataclass(frozen=True)
class RftElement:
    """A plate element: centre (3,), velocity (3,), its plate normal (either face), area (m^2); `across` gives
    the normal from the direction of motion instead (a tibia segment: the face across its axis)."""

    position_m: np.ndarray
    velocity_m_per_s: np.ndarray
    normal: np.ndarray
    area_m2: float
    across: bool = False       #: the plate's normal is the motion's component across `normal` (an axis)


def rft_resistance(element: RftElement, motion: np.ndarray, up: np.ndarray, depth_m: float, zeta: float) -> np.ndarray:
    """RFT's force (3,) on a plate moving in direction `motion` (unit) at `depth_m` below a surface with normal `up`.

    The vertical plane of the analysis holds `up` and the horizontal part of the leading normal (the face
    the motion pushes); e_h is that horizontal direction, z the depth: F = (alpha_z up - alpha_x e_h) zeta |z| A."""
    axis = element.normal
    if element.across:
        across = motion - float(motion @ axis) * axis
        norm = float(np.linalg.norm(across))
        n = across / norm if norm > 1e-12 else any_normal(axis)
    else:
        n = axis if float(axis @ motion) >= 0.0 else -axis          # the leading face
    n_up = float(n @ up)
    horizontal = n - n_up * up
    h_norm = float(np.linalg.norm(horizontal))
    if h_norm > 1e-9:
        e_h = horizontal / h_norm
    else:                                   # a horizontal plate: the plane of its horizontal motion
        m_horizontal = motion - float(motion @ up) * up
        norm = float(np.linalg.norm(m_horizontal))
        if norm <= 1e-12:                   # straight up or down: alpha_x(0, +-pi/2) = 0, any e_h does
            m_horizontal, norm = np.array([up[2], 0.0, -up[0]]), 1.0
        e_h = m_horizontal / norm
    beta = math.atan2(n_up, float(n @ e_h)) + math.pi / 2
    gamma = -math.atan2(float(motion @ up), float(motion @ e_h))
    alpha_z, alpha_x = rft_alpha(beta, gamma)
    return (alpha_z * up - alpha_x * e_h) * (zeta * depth_m * element.area_m2)


def any_normal(axis: np.ndarray) -> np.ndarray:
    """A unit vector across `axis`."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    across = np.cross(axis, helper)
    return across / np.linalg.norm(across)


@dataclass(frozen=True)
class RftResult:
    force_n: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    anchor_m: np.ndarray
    engaged: bool
    slip_motion: np.ndarray | None = None       #: the direction of motion (3,) of a slipping plate

    @property
    def slipping(self) -> bool:
        return self.slip_motion is not None


def rft_spring(element: RftElement, depth_m: float, terrain: TerrainParameters) -> tuple[float, float]:
    """The plate's elastic hold on the medium before it yields: stiffness k = zeta A |z| / delta (N/m) and damping
    c = k tau (N.s/m), delta = rft_yield_displacement_m, tau = rft_relaxation_time_s. A plate yields after
    alpha(beta, gamma) delta of travel at every depth, and the hold is overdamped (sand does not rebound): both
    are a regularisation of rate-independent RFT near zero speed, chosen so that the walking speed does not
    depend on them or on the sub-step (robot README, "RFT regularisation")."""
    k = terrain.rft_zeta_n_per_m3 * element.area_m2 * depth_m / terrain.rft_yield_displacement_m
    return k, k * terrain.rft_relaxation_time_s


def rft_contact(element: RftElement, anchor_m: np.ndarray, engaged: bool, up: np.ndarray, depth_m: float,
                terrain: TerrainParameters, slip_motion: np.ndarray | None = None) -> RftResult:
    """RFT as the yield law of a plastic contact, one pass of a step.

    Stick (slip_motion None): the element is held by a spring-damper to an anchor in the medium (the elastic
    predictor, linearly implicit like every contact); an element entering the medium anchors where it is.
    Slip: the step found the predictor's force above RFT's resistance for the direction it pushes in, so the
    element meets RFT's force alpha(beta, gamma) |z| A for that direction of motion (unit, shape (3,)). The
    anchor after a slip is set by `rft_slip_anchor` once the step is solved."""
    zero = np.zeros((3, 3))
    p, v = element.position_m, element.velocity_m_per_s
    if depth_m <= 0.0:
        return RftResult(np.zeros(3), zero, zero, p.copy(), False)
    anchor = anchor_m if engaged else p.copy()
    if slip_motion is not None:
        return RftResult(rft_resistance(element, slip_motion, up, depth_m, terrain.rft_zeta_n_per_m3), zero, zero,
                         anchor, True, slip_motion)
    k, c = rft_spring(element, depth_m, terrain)
    return RftResult(-k * (p - anchor) - c * v, k * np.eye(3), c * np.eye(3), anchor, True)


def rft_yield_motion(element: RftElement, result: RftResult, applied_n: np.ndarray, up: np.ndarray, depth_m: float,
                     zeta: float) -> np.ndarray | None:
    """The direction of motion (3,) in which a sticking element yields, or None if it holds: the force its
    spring applied over the step, `applied_n` (f - h K v+ - C (v+ - v)), opposes a motion -applied/|applied|,
    and the element slips if that force exceeds RFT's resistance to the motion."""
    if not result.engaged or result.slipping:
        return None
    norm = float(np.linalg.norm(applied_n))
    if norm == 0.0:
        return None
    motion = -applied_n / norm
    resistance = float(np.linalg.norm(rft_resistance(element, motion, up, depth_m, zeta)))
    return motion if norm > resistance * (1.0 + 1e-9) else None


def rft_slip_anchor(element: RftElement, result: RftResult, up: np.ndarray, depth_m: float,
                    end_velocity: np.ndarray, h: float, terrain: TerrainParameters) -> np.ndarray:
    """Where a slipping element's anchor goes (3,): the return mapping of the step's actual motion. The spring
    stretched by the step's displacement, trial = -k (p+ - a) - c v+ (p+ = p + h v+), stands for the motion
    m = -trial/|trial|; if it exceeds RFT's resistance to m, the anchor moves so the spring holds -|F(m)| m at
    the step's end, else the element stopped within the step and keeps its anchor. The direction thus follows
    the displacement over an elastic travel of alpha delta, whatever the sub-step."""
    k, c = rft_spring(element, depth_m, terrain)
    end_position = element.position_m + h * end_velocity
    trial = -k * (end_position - result.anchor_m) - c * end_velocity
    norm = float(np.linalg.norm(trial))
    if norm == 0.0:
        return result.anchor_m
    motion = -trial / norm
    resistance = float(np.linalg.norm(rft_resistance(element, motion, up, depth_m, terrain.rft_zeta_n_per_m3)))
    if norm <= resistance:
        return result.anchor_m
    return end_position + (-resistance * motion + c * end_velocity) / k
