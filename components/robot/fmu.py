"""The robot FMU: its variable table and its build (C++ on the header-only Pinocchio of the pin wheel)."""

from __future__ import annotations

import functools
import math
import site
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from components.errors import BuildError, PresetError
from components.fmi3.build import BuildResult, ModelSpec, build_fmu
from components.fmi3.model_description import DefaultExperiment
from components.fmi3.variables import Variable
from components.hooks import Preset, StartValue
from components.legs import JOINT_NAMES, N_JOINTS, N_LEGS
from components.robot.clearance import FEMUR_RADIUS_M, TIBIA_RADIUS_M
from components.robot.parameters import STANDING_JOINT_ANGLES_RAD
from components.robot.reference import (
    BODY_QUARTER_AREA_M2,
    CONTACT_FRAMES,
    FOOT_CAP_AREA_M2,
    MAX_CONE_PASSES,
    N_CONTACTS,
    N_RFT_ELEMENTS,
    NQ,
    NV,
    START_CLEARANCE_M,
    TIBIA_WIDTH_M,
    RobotConfig,
    load_model,
    standing_base_height_m,
    standing_joints_rad,
)
from components.robot.terrain import (
    BEKKER,
    CONVERGED_SUB_STEP_S,
    MAX_REGIONS,
    PRESETS,
    RFT,
    RFT_SEGMENTS,
    RIGID,
    TerrainParameters,
)
from components.robot.urdf import URDF_PATH

HERE = Path(__file__).parent
DEFAULTS = RobotConfig()


@functools.cache
def default_base_height_m() -> float:
    """Start height of the base: standing on flat ground plus START_CLEARANCE_M."""
    return standing_base_height_m(load_model(), standing_joints_rad()) + START_CLEARANCE_M


def terrain_parameters(terrain: TerrainParameters) -> dict[str, float | int]:
    """FMU parameter values for a terrain (e.g. a preset of terrain.py)."""
    return {"friction": terrain.friction, "normal_stiffness": terrain.normal_stiffness_n_per_m,
            "normal_damping": terrain.normal_damping_n_s_per_m,
            "tangential_stiffness": terrain.tangential_stiffness_n_per_m,
            "tangential_damping": terrain.tangential_damping_n_s_per_m, "slope": terrain.slope_rad,
            "granular_model": terrain.law, "bekker_kc": terrain.bekker_kc,
            "bekker_kphi": terrain.bekker_kphi, "bekker_n": terrain.bekker_n,
            "foot_pad_width": terrain.foot_pad_width_m, "rft_zeta": terrain.rft_zeta_n_per_m3,
            "rft_yield_displacement": terrain.rft_yield_displacement_m,
            "rft_relaxation_time": terrain.rft_relaxation_time_s}


def start_pose_on(terrain: TerrainParameters) -> dict[str, np.ndarray]:
    """Start pose standing on the terrain plane: base pitched with the slope, at standing height along n."""
    height = default_base_height_m()
    return {"base_position_start": height * terrain.normal(),
            "base_rpy_start": np.array([0.0, -terrain.slope_rad, 0.0])}


def terrain_start_values(name: str) -> dict[str, StartValue]:
    """The contact parameters of terrain preset `name` and a start pose standing on its plane."""
    terrain = PRESETS[name]
    pose = {k: [float(x) for x in v] for k, v in start_pose_on(terrain).items()}
    return {**terrain_parameters(terrain), **pose, "sub_step": CONVERGED_SUB_STEP_S[terrain.law]}


#: The scenario key `terrain = "..."` of a robot component (registry).
TERRAIN_PRESET = Preset("contact parameters and a start pose standing on the terrain plane", tuple(PRESETS),
                        terrain_start_values)
COURSE_KEYS = ("length", "terrain", "slope_deg")


def _course_region(item: object, i: int, last: bool) -> tuple[float, TerrainParameters, float]:
    """(length, terrain, slope) of one course entry { length = m, terrain = "preset", slope_deg = deg }."""
    if not isinstance(item, dict):
        raise PresetError(f"[{i}]", 'expected a table { length = 1.0, terrain = "flat", slope_deg = 0.0 }')
    unknown = sorted(set(item) - set(COURSE_KEYS))
    if unknown:
        raise PresetError(f"[{i}].{unknown[0]}", f"unknown key; a region has {', '.join(COURSE_KEYS)}")
    length = item.get("length", math.inf if last else None)
    if length is None:
        raise PresetError(f"[{i}].length", "is missing (every region but the last needs a length in m)")
    if isinstance(length, bool) or not isinstance(length, int | float) or not length > 0 or math.isnan(length):
        raise PresetError(f"[{i}].length", f"must be a positive number of metres, got {length!r}")
    name = item.get("terrain", "flat")
    if name not in PRESETS:
        raise PresetError(f"[{i}].terrain", f"unknown terrain {name!r}; known: {', '.join(PRESETS)}")
    slope = item.get("slope_deg", math.degrees(PRESETS[name].slope_rad))
    if isinstance(slope, bool) or not isinstance(slope, int | float) or not abs(slope) <= 45:
        raise PresetError(f"[{i}].slope_deg", f"must be a number of degrees within +-45, got {slope!r}")
    return float(length), PRESETS[name], math.radians(slope)


def course_start_values(value: object) -> dict[str, StartValue]:
    """FMU parameters of a course: a list of regions along x from the start line (x = 0)."""
    if not isinstance(value, list) or not 1 <= len(value) <= MAX_REGIONS:
        raise PresetError("", f"expected a list of 1 to {MAX_REGIONS} regions "
                              '({ length = 1.0, terrain = "flat", slope_deg = 0.0 })')
    regions = [_course_region(item, i, i == len(value) - 1) for i, item in enumerate(value)]
    starts, x = [], 0.0
    for length, _, _ in regions:
        starts.append(x)
        x += length
    granular = next((t for _, t, _ in regions if t.law != RIGID), regions[0][1])
    first = regions[0][1]
    values: dict[str, StartValue] = {**terrain_parameters(replace(granular, friction=first.friction,
                                                                  slope_rad=regions[0][2], law=first.law))}
    pad = MAX_REGIONS - len(regions)
    values.update({
        "course_regions": len(regions),
        "course_start": starts + [starts[-1] + 1.0 + k for k in range(pad)],
        "course_slope": [s for _, _, s in regions] + [0.0] * pad,
        "course_friction": [t.friction for _, t, _ in regions] + [0.5] * pad,
        "course_law": [t.law for _, t, _ in regions] + [RIGID] * pad,
        "sub_step": min(CONVERGED_SUB_STEP_S[t.law] for _, t, _ in regions)})
    pose = start_pose_on(replace(first, slope_rad=regions[0][2]))
    values.update({k: [float(x) for x in v] for k, v in pose.items()})
    return values


#: The scenario key `course = [...]` of a robot component: regions along x, each a terrain preset's contact law
#: and friction with its own slope (docs/scenarios.md).
COURSE_PRESET = Preset("regions along x, each with its terrain's contact law and friction, and a slope", (),
                       course_start_values)


def _parameters() -> tuple[Variable, ...]:
    s, t, c = DEFAULTS.servo, DEFAULTS.terrain, DEFAULTS
    return (
        Variable("sub_step", "Float64", "parameter", "fixed", "largest internal integration step", unit="s",
                 start=c.sub_step_s, min=0.0),
        Variable("gravity", "Float64", "parameter", "fixed", "gravitational acceleration", unit="m/s2",
                 start=c.gravity_m_per_s2, min=0.0),
        Variable("kp", "Float64", "parameter", "tunable", "servo proportional gain", unit="N.m/rad",
                 start=s.kp_nm_per_rad, min=0.0),
        Variable("kd", "Float64", "parameter", "tunable", "servo derivative gain (the AX-12A has none)",
                 unit="N.m.s/rad", start=s.kd_nm_s_per_rad, min=0.0),
        Variable("stall_torque", "Float64", "parameter", "tunable", "servo stall torque at the supply voltage",
                 unit="N.m", start=s.stall_torque_nm, min=0.0),
        Variable("no_load_speed", "Float64", "parameter", "tunable", "servo no-load speed at the supply voltage",
                 unit="rad/s", start=s.no_load_speed_rad_per_s, min=0.0),
        Variable("friction", "Float64", "parameter", "tunable",
                 "Coulomb friction coefficient without a course (a course's regions have course_friction)",
                 start=t.friction, min=0.0),
        Variable("normal_stiffness", "Float64", "parameter", "tunable", "contact normal stiffness", unit="N/m",
                 start=t.normal_stiffness_n_per_m, min=0.0),
        Variable("normal_damping", "Float64", "parameter", "tunable", "contact normal damping", unit="N.s/m",
                 start=t.normal_damping_n_s_per_m, min=0.0),
        Variable("tangential_stiffness", "Float64", "parameter", "tunable", "stick-slip friction spring",
                 unit="N/m", start=t.tangential_stiffness_n_per_m, min=0.0),
        Variable("tangential_damping", "Float64", "parameter", "tunable", "stick-slip friction damper",
                 unit="N.s/m", start=t.tangential_damping_n_s_per_m, min=0.0),
        Variable("slope", "Float64", "parameter", "fixed", "terrain slope about the lateral axis (rises along +x)",
                 unit="rad", start=t.slope_rad, min=-1.0, max=1.0),
        Variable("granular_model", "Int32", "parameter", "fixed",
                 "contact law without a course: 0 rigid, 1 Bekker plastic sinkage, 2 resistive force theory",
                 start=t.law, min=0, max=2),
        Variable("bekker_kc", "Float64", "parameter", "tunable", "Bekker cohesive modulus k_c in N/m^(n+1)",
                 start=t.bekker_kc, min=0.0),
        Variable("bekker_kphi", "Float64", "parameter", "tunable", "Bekker frictional modulus k_phi in N/m^(n+2)",
                 start=t.bekker_kphi, min=0.0),
        Variable("bekker_n", "Float64", "parameter", "tunable", "Bekker sinkage exponent n",
                 start=t.bekker_n, min=0.0),
        Variable("foot_pad_width", "Float64", "parameter", "tunable", "foot pad width b (area b^2) for Bekker",
                 unit="m", start=t.foot_pad_width_m, min=0.0),
        Variable("rft_zeta", "Float64", "parameter", "tunable",
                 "RFT scale of the medium: alpha_z of a horizontal plate pushed straight down", unit="N/m3",
                 start=t.rft_zeta_n_per_m3, min=0.0),
        Variable("rft_yield_displacement", "Float64", "parameter", "tunable",
                 "elastic travel of an RFT plate before it yields (its stiffness zeta A |z| / this)", unit="m",
                 start=t.rft_yield_displacement_m, min=0.0),
        Variable("rft_relaxation_time", "Float64", "parameter", "tunable",
                 "an RFT plate's damping over its stiffness before it yields", unit="s",
                 start=t.rft_relaxation_time_s, min=0.0),
        Variable("course_regions", "Int32", "parameter", "fixed",
                 "regions of the course along x (0: one plane from slope, friction and granular_model)", start=0,
                 min=0, max=MAX_REGIONS),
        Variable("course_start", "Float64", "parameter", "fixed", "x where each region starts (the first: -inf)",
                 unit="m", start=tuple([0.0] * MAX_REGIONS), shape=(MAX_REGIONS,)),
        Variable("course_slope", "Float64", "parameter", "fixed", "each region's slope (rises along +x)", unit="rad",
                 start=tuple([0.0] * MAX_REGIONS), shape=(MAX_REGIONS,), min=-1.0, max=1.0),
        Variable("course_friction", "Float64", "parameter", "fixed", "each region's friction coefficient",
                 start=tuple([0.5] * MAX_REGIONS), shape=(MAX_REGIONS,), min=0.0),
        Variable("course_law", "Int32", "parameter", "fixed", "each region's contact law (as granular_model)",
                 start=tuple([0] * MAX_REGIONS), shape=(MAX_REGIONS,), min=0, max=2),
        Variable("max_penetration", "Float64", "parameter", "tunable",
                 "elastic penetration beyond which a step is discarded", unit="m", start=c.max_penetration_m,
                 min=0.0),
        Variable("max_speed", "Float64", "parameter", "tunable",
                 "largest generalized speed (m/s, rad/s) before a step is discarded", start=c.max_speed, min=0.0),
        Variable("base_position_start", "Float64", "parameter", "fixed", "initial base position", unit="m",
                 start=(0.0, 0.0, default_base_height_m()), shape=(3,)),
        Variable("base_rpy_start", "Float64", "parameter", "fixed", "initial base roll, pitch, yaw", unit="rad",
                 start=(0.0, 0.0, 0.0), shape=(3,)),
        Variable("q_start", "Float64", "parameter", "fixed", "initial joint angles (the standing configuration)",
                 unit="rad", start=tuple(standing_joints_rad()), shape=(N_JOINTS,)),
    )


def _outputs() -> tuple[Variable, ...]:
    def out(name: str, description: str, unit: str | None = None, shape: tuple[int, ...] = (),
            kind: str = "Float64") -> Variable:
        return Variable(name, kind, "output", "continuous" if kind == "Float64" else "discrete", description,
                        unit=unit, shape=shape)

    return (
        out("base_position", "base (body centre) position, world frame", "m", (3,)),
        out("base_quaternion", "base orientation quaternion (x, y, z, w), world frame", shape=(4,)),
        out("base_rpy", "base roll, pitch, yaw (Z-Y-X)", "rad", (3,)),
        out("base_linear_velocity", "base velocity, world frame", "m/s", (3,)),
        out("base_angular_velocity", "base angular velocity, world frame", "rad/s", (3,)),
        out("base_height", "base height above the terrain surface under it", "m"),
        out("q", "joint angles", "rad", (N_JOINTS,)),
        out("qdot", "joint speeds", "rad/s", (N_JOINTS,)),
        out("tau", "servo torques applied in the last sub-step", "N.m", (N_JOINTS,)),
        out("foot_position", "foot positions (6 x 3), world frame", "m", (N_LEGS, 3)),
        out("foot_force", "ground force on each foot (6 x 3), world frame", "N", (N_LEGS, 3)),
        out("foot_contact", "foot touches the ground", shape=(N_LEGS,), kind="Boolean"),
        out("foot_sinkage", "plastic sinkage under each foot", "m", (N_LEGS,)),
        out("fallen", "the body touches the ground (Table 7's fall)", kind="Boolean"),
        out("mechanical_power", "tau . qdot", "W"),
        out("step_abs_work", "integral of |tau . qdot| over the last communication step (eq. 23)", "J"),
        out("step_torque_squared", "integral of sum tau^2 over the last communication step (eq. 23)", "N2.m2.s"),
        out("total_abs_work", "integral of |tau . qdot| since the start (differences give any interval's)", "J"),
        out("total_torque_squared", "integral of sum tau^2 since the start (eq. 23)", "N2.m2.s"),
        out("stored_energy", "potential energy of the servos' drive and of the contacts' springs", "J"),
        out("kinetic_energy", "kinetic energy", "J"),
        out("potential_energy", "gravitational potential energy", "J"),
        out("leg_clearance", "smallest clearance between adjacent legs' femur and tibia capsules (< 0: overlap)",
            "m"),
        out("window_peak_abs_qdot", "largest |qdot| per joint since monitor_window changed", "rad/s", (N_JOINTS,)),
        out("window_peak_abs_tau", "largest |tau| per joint since monitor_window changed", "N.m", (N_JOINTS,)),
        out("window_min_leg_clearance", "smallest leg_clearance since monitor_window changed (measured once per "
                                        "communication step)", "m"),
        out("window_peak_tilt", "largest |roll| and |pitch - terrain pitch| since monitor_window changed", "rad",
            (2,)),
        out("window_peak_friction_ratio",
            "largest |f_t| / (mu f_n) of the force a contact applied in a sub-step since monitor_window changed"),
        out("window_fallen", "a body corner touched the ground since monitor_window changed", kind="Boolean"),
    )


def variables() -> tuple[Variable, ...]:
    """The robot FMU's variables, in value-reference order."""
    q_ref = Variable("q_ref", "Float64", "input", "continuous", "joint position references", unit="rad",
                     start=tuple(standing_joints_rad()), shape=(N_JOINTS,))
    window = Variable("monitor_window", "Int32", "input", "discrete",
                      "a change restarts the window_* statistics (e.g. at each action of a learner)", start=0)
    return (q_ref, window, *_parameters(), *_outputs())


def layout_header() -> str:
    """Sizes and the names the FMU expects in the URDF (joint order, contact frames)."""
    joints = ", ".join(f'"{n}"' for n in JOINT_NAMES)
    frames = ", ".join(f'"{n}"' for n in CONTACT_FRAMES)
    return "\n".join([
        "/* Generated by components/robot/fmu.py: do not edit. */",
        "#ifndef ROBOT_LAYOUT_H", "#define ROBOT_LAYOUT_H",
        f"#define ROBOT_NQ {NQ}", f"#define ROBOT_NV {NV}", f"#define N_JOINTS {N_JOINTS}",
        f"#define N_LEGS {N_LEGS}", f"#define N_CONTACTS {N_CONTACTS}",
        '#define URDF_FILE "hexapod.urdf"',
        f"static const char *const JOINT_NAMES[N_JOINTS] = {{{joints}}};",
        f"static const char *const CONTACT_FRAMES[N_CONTACTS] = {{{frames}}};",
        f"#define FEMUR_RADIUS_M {FEMUR_RADIUS_M!r}", f"#define TIBIA_RADIUS_M {TIBIA_RADIUS_M!r}",
        f"#define LAW_RIGID {RIGID}", f"#define LAW_BEKKER {BEKKER}", f"#define LAW_RFT {RFT}",
        f"#define MAX_REGIONS {MAX_REGIONS}", f"#define RFT_SEGMENTS {RFT_SEGMENTS}",
        f"#define MAX_CONE_PASSES {MAX_CONE_PASSES}", f"#define TIBIA_WIDTH_M {TIBIA_WIDTH_M!r}",
        f"#define FOOT_CAP_AREA_M2 {FOOT_CAP_AREA_M2!r}", f"#define BODY_QUARTER_AREA_M2 {BODY_QUARTER_AREA_M2!r}",
        f"#define N_RFT_PLATES {N_RFT_ELEMENTS}",
        f"/* Standing angles per leg (hip, knee, ankle): {STANDING_JOINT_ANGLES_RAD} */",
        "#endif", ""])


def cmeel_prefix() -> Path:
    """The pin wheel's C++ prefix (headers of Pinocchio, Eigen, Boost; tinyxml2)."""
    for directory in site.getsitepackages():
        prefix = Path(directory) / "cmeel.prefix"
        if (prefix / "include" / "pinocchio").is_dir():
            return prefix
    raise BuildError("robot", "configure", "no cmeel.prefix with Pinocchio headers in site-packages "
                                            "(pip install pin cmeel-eigen)")


#: The parts of model.cpp's translation unit, in the order it includes them (each named after its Python twin).
MODEL_PARTS = ("robot_common", "servo", "terrain", "contact", "rft", "clearance", "contact_points", "block_solve",
               "dynamics")


def spec() -> ModelSpec:
    prefix = cmeel_prefix()
    include = prefix / "include"
    return ModelSpec(
        identifier="robot",
        description="Hexapod (Ouyang et al. 2021, Tables 1-3): floating-base Pinocchio dynamics, "
                    "AX-12A servos, stick-slip penalty contact with plastic sinkage",
        variables=variables(),
        sources=(HERE / "model.cpp", *(HERE / f"{part}.hpp" for part in MODEL_PARTS), HERE / "model_internal.h",
                 HERE / "urdf_model.hpp"),
        generate=lambda: {"robot_layout.h": layout_header()},
        resources={"hexapod.urdf": URDF_PATH},
        experiment=DefaultExperiment(0.0, 10.0, 0.01),
        compiler="g++",
        compile_flags=("-O3", "-std=c++17", "-fPIC", "-Wall", "-DNDEBUG", "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
                       "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
                       "-isystem", str(include), "-isystem", str(include / "eigen3")),
        link_flags=("-lm",),
        bundled_libraries=(prefix / "lib" / "libtinyxml2.so.11",),
        external_libraries=(
            ("pinocchio", "header-only Pinocchio 4 with Eigen 3 and Boost headers: compile with -isystem "
                          "<site-packages>/cmeel.prefix/include and .../include/eigen3 (pip install pin cmeel-eigen)"),
            ("tinyxml2", "link libtinyxml2.so.11 (cmeel.prefix/lib, shipped in binaries/) with rpath $ORIGIN"),
        ),
    )


def build(force: bool = False, progress: Callable[[str], None] | None = None) -> BuildResult:
    """Build fmus/robot.fmu if its sources changed (or if forced)."""
    return build_fmu(spec(), force=force, progress=progress)
