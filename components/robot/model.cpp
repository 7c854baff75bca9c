/* Robot FMU: floating-base hexapod on Pinocchio (header-only), AX-12A servos, penalty contact: the FMI hooks,
 * parameters, initial state and outputs. The physics is in the parts it includes, each named after its Python
 * twin: servo.hpp, terrain.hpp and contact.hpp, rft.hpp, clearance.hpp, contact_points.hpp, dynamics.hpp.
 *
 * The equations are those of reference.py (servo.py, terrain.py); this file must stay in step with
 * them, and the tests compare the two to 1e-12. The URDF is read from the FMU's resources/ with
 * tinyxml2 (shipped in binaries/, see urdf_model.hpp).
 */
#include "servo.hpp"
#include "terrain.hpp"
#include "contact.hpp"
#include "rft.hpp"
#include "clearance.hpp"
#include "contact_points.hpp"
#include "dynamics.hpp"

namespace {

/* Potential energy of the servos (their drive as a spring, saturating at the stall torque) and of the contacts'
 * springs (normal and stick), at the state; for the energy-balance check. */
double stored_energy(const ModelVariables &var, const ModelInternal &s, const Points &points) {
    double energy = 0.0;
    for (int j = 0; j < N_JOINTS; j++) {
        const double error = std::fabs(var.q_ref[j] - s.q[BASE_NQ + j]);
        const double knee = var.stall_torque / var.kp;
        energy += error <= knee ? 0.5 * var.kp * error * error : var.stall_torque * (error - 0.5 * knee);
    }
    for (int c = 0; c < N_CONTACTS; c++) {
        const Point &point = points.contact[c];
        const Contact result = contact(var, s, point.position, Vector3::Zero(), Vector3(s.anchor[c]), s.sinkage[c], false);
        if (!result.active) continue;
        const Vector3 n = result.normal;
        const double elastic = n.dot(result.force);
        energy += 0.5 * elastic * elastic / var.normal_stiffness;
        const Vector3 friction = result.force - elastic * n;
        if (!result.slipping) energy += 0.5 * friction.squaredNorm() / var.tangential_stiffness;
    }
    return energy;
}

/* Outputs at the current state; contact forces are evaluated without changing the state. */
fmi3Status update_outputs(Instance *inst) {
    Context &ctx = *context(inst);
    ModelVariables &var = inst->data.var;
    const ModelInternal &s = inst->data.internal;
    const Eigen::Map<const Eigen::Matrix<double, ROBOT_NQ, 1>> q(s.q);
    const Eigen::Map<const VectorV> v(s.v);
    /* One kinematics pass for the contact points and the energies (placements, velocities, then the Jacobians
     * from those placements), into scratch kept between calls (Points is about 15 kB). */
    pinocchio::forwardKinematics(ctx.model, *ctx.data, q, v);
    pinocchio::computeJointJacobians(ctx.model, *ctx.data);
    thread_local Points points;
    points.clear();
    contact_points(ctx, s, points, true);
    const Eigen::Quaterniond quaternion(s.q[QUATERNION_W], s.q[QUATERNION_X], s.q[QUATERNION_X + 1],
                                        s.q[QUATERNION_X + 2]);
    const Matrix3 rotation = quaternion.normalized().toRotationMatrix();
    const Vector3 rpy = pinocchio::rpy::matrixToRpy(rotation);
    const Vector3 linear = rotation * v.head<3>();
    const Vector3 angular = rotation * v.segment<3>(3);
    for (int i = 0; i < 3; i++) {
        var.base_position[i] = s.q[i];
        var.base_rpy[i] = rpy[i];
        var.base_linear_velocity[i] = linear[i];
        var.base_angular_velocity[i] = angular[i];
    }
    for (int i = 0; i < 4; i++) var.base_quaternion[i] = s.q[QUATERNION_X + i];
    const Vector3 base(s.q[0], s.q[1], s.q[2]);
    var.base_height = height_above(surface_at(s, s.q[0]), base);
    var.mechanical_power = 0.0;
    for (int j = 0; j < N_JOINTS; j++) {
        var.q[j] = s.q[BASE_NQ + j];
        var.qdot[j] = s.v[BASE_NV + j];
        var.tau[j] = s.last_tau[j];
        var.mechanical_power += var.tau[j] * var.qdot[j];
    }
    var.fallen = false;
    for (int c = 0; c < N_CONTACTS; c++) {
        const Point &point = points.contact[c];
        const Contact result = contact(var, s, point.position, point.velocity, Vector3(s.anchor[c]), s.sinkage[c], false);
        const bool below = height_above(surface_at(s, point.position[0]), point.position) < 0.0;
        if (c < N_LEGS) {
            for (int i = 0; i < 3; i++) {
                var.foot_position[3 * c + i] = point.position[i];
                var.foot_force[3 * c + i] = result.force[i];
            }
            Vector3 up;
            const double in_sand = granular_depth(s, point.position, up);
            var.foot_contact[c] = result.active || in_sand > 0.0;
            var.foot_sinkage[c] = in_sand > 0.0 ? in_sand : result.sinkage;
        } else if (below) {
            var.fallen = true;
        }
    }
    for (int leg = 0; leg < N_LEGS; leg++) {     /* the RFT force each leg's plates applied counts as its foot's */
        for (int i = 0; i < 3; i++) var.foot_force[3 * leg + i] += s.last_rft_leg_force[leg][i];
    }
    Vector3 feet[N_LEGS];
    for (int leg = 0; leg < N_LEGS; leg++) feet[leg] = points.contact[leg].position;
    var.leg_clearance = leg_clearance(ctx, feet);
    var.total_torque_squared = s.total_torque_squared;
    for (int j = 0; j < N_JOINTS; j++) {
        var.window_peak_abs_qdot[j] = s.peak_abs_qdot[j];
        var.window_peak_abs_tau[j] = s.peak_abs_tau[j];
    }
    var.window_min_leg_clearance = std::fmin(s.min_leg_clearance, var.leg_clearance);
    var.window_peak_tilt[0] = s.peak_tilt[0];
    var.window_peak_tilt[1] = s.peak_tilt[1];
    var.window_peak_friction_ratio = s.peak_friction_ratio;
    var.window_fallen = s.fallen_in_window != 0 || var.fallen;
    var.kinetic_energy = pinocchio::computeKineticEnergy(ctx.model, *ctx.data);     /* from the pass above */
    var.potential_energy = pinocchio::computePotentialEnergy(ctx.model, *ctx.data);
    var.stored_energy = stored_energy(var, s, points);
    return fmi3OK;
}

fmi3Status check_parameters(Instance *inst, const char *where) {
    const ModelVariables &v = inst->data.var;
    const char *bad = nullptr;
    bool bekker = v.granular_model == LAW_BEKKER, rft = v.granular_model == LAW_RFT;
    bool laws_known = v.granular_model >= LAW_RIGID && v.granular_model <= LAW_RFT;
    const bool regions_fit = v.course_regions >= 0 && v.course_regions <= MAX_REGIONS;
    for (int i = 0; regions_fit && i < v.course_regions; i++) {
        bekker |= v.course_law[i] == LAW_BEKKER;
        rft |= v.course_law[i] == LAW_RFT;
        laws_known &= v.course_law[i] >= LAW_RIGID && v.course_law[i] <= LAW_RFT;
    }
    if (!regions_fit) bad = "course_regions must be 0 to MAX_REGIONS";
    else if (!laws_known) bad = "granular_model and course_law must be 0 (rigid), 1 (Bekker) or 2 (RFT)";
    else if (!(v.sub_step > 0.0)) bad = "sub_step must be positive";
    else if (!(v.stall_torque > 0.0) || !(v.no_load_speed > 0.0)) bad = "stall_torque and no_load_speed must be positive";
    else if (!(v.normal_stiffness > 0.0) || !(v.tangential_stiffness > 0.0)) bad = "contact stiffnesses must be positive";
    else if (bekker && (!(v.foot_pad_width > 0.0) || !(v.bekker_n > 0.0) ||
                        !(v.bekker_kc / v.foot_pad_width + v.bekker_kphi > 0.0))) {
        bad = "the Bekker law needs foot_pad_width > 0, bekker_n > 0 and k_c / b + k_phi > 0";
    } else if (rft && (!(v.rft_zeta > 0.0) || !(v.rft_yield_displacement > 0.0))) {
        bad = "the RFT law needs rft_zeta > 0 and rft_yield_displacement > 0";
    } else {
        for (int i = 2; i < v.course_regions; i++) {
            if (!(v.course_start[i] > v.course_start[i - 1])) bad = "course_start must increase from region to region";
        }
    }
    if (bad) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: %s", where, bad);
        return fmi3Error;
    }
    return fmi3OK;
}

/* The initial state: base pose and joints from the start parameters, at rest, anchors under the contacts. */
fmi3Status initialize_state(Instance *inst) {
    ModelVariables &v = inst->data.var;
    ModelInternal &s = inst->data.internal;
    Context &ctx = *context(inst);
    ctx.model.gravity.linear(Vector3(0.0, 0.0, -v.gravity));
    set_up_course(v, s);
    const Eigen::Quaterniond quaternion(
        pinocchio::rpy::rpyToMatrix(v.base_rpy_start[0], v.base_rpy_start[1], v.base_rpy_start[2]));
    for (int i = 0; i < 3; i++) s.q[i] = v.base_position_start[i];
    s.q[QUATERNION_X] = quaternion.x();
    s.q[QUATERNION_X + 1] = quaternion.y();
    s.q[QUATERNION_X + 2] = quaternion.z();
    s.q[QUATERNION_W] = quaternion.w();
    for (int j = 0; j < N_JOINTS; j++) s.q[BASE_NQ + j] = v.q_start[j];
    for (int i = 0; i < ROBOT_NV; i++) s.v[i] = 0.0;
    Points points;
    contact_points(ctx, s, points);
    for (int c = 0; c < N_CONTACTS; c++) {
        const Vector3 &p = points.contact[c].position;
        const Surface surface = surface_at(s, p[0]);
        const Vector3 on_plane = p - height_above(surface, p) * surface.normal;
        for (int i = 0; i < 3; i++) s.anchor[c][i] = on_plane[i];
        s.sinkage[c] = 0.0;
    }
    for (int e = 0; e < N_RFT_ELEMENTS; e++) s.rft_engaged[e] = 0;
    std::memset(s.last_rft_leg_force, 0, sizeof(s.last_rft_leg_force));
    for (int j = 0; j < N_JOINTS; j++) {
        s.last_tau[j] = servo(v, v.q_ref[j] - s.q[BASE_NQ + j], 0.0).torque;
    }
    v.step_abs_work = 0.0;
    v.step_torque_squared = 0.0;
    v.total_abs_work = 0.0;
    s.total_torque_squared = 0.0;
    restart_window(v, s);
    return update_outputs(inst);
}

}  // namespace

extern "C" {

fmi3Status model_instantiate(Instance *inst) {
    inst->model_context = nullptr;
    std::string path = inst->resource_path ? inst->resource_path : "";
    if (!path.empty() && path.back() != '/') path += '/';
    path += URDF_FILE;
    try {
        auto ctx = std::make_unique<Context>();
        urdf_model::UrdfBuilder builder(ctx->model);
        std::string error = builder.build(path);
        if (error.empty()) error = check_layout(*ctx);
        for (int c = 0; error.empty() && c < N_CONTACTS; c++) {
            if (!ctx->model.existFrame(CONTACT_FRAMES[c], pinocchio::BODY)) {
                error = std::string("the URDF has no link '") + CONTACT_FRAMES[c] + "'";
            } else {
                ctx->contact_frames.push_back(ctx->model.getFrameId(CONTACT_FRAMES[c], pinocchio::BODY));
            }
        }
        if (!error.empty()) {
            shell_log(inst, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: %s (%s)", error.c_str(), path.c_str());
            return fmi3Error;
        }
        for (int leg = 0; leg < N_LEGS; leg++) {
            ctx->knee_joints[leg] = ctx->model.getJointId(JOINT_NAMES[3 * leg + 1]);
            ctx->ankle_joints[leg] = ctx->model.getJointId(JOINT_NAMES[3 * leg + 2]);
            const std::string tibia = "leg" + std::to_string(leg + 1) + "_tibia";
            if (!ctx->model.existFrame(tibia, pinocchio::BODY)) {
                shell_log(inst, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: the URDF has no link '%s' (%s)",
                          tibia.c_str(), path.c_str());
                return fmi3Error;
            }
            ctx->tibia_frames[leg] = ctx->model.getFrameId(tibia, pinocchio::BODY);
        }
        ctx->data = std::make_unique<pinocchio::Data>(ctx->model);
        inst->model_context = ctx.release();
    } catch (const std::exception &e) {
        shell_log(inst, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: loading %s: %s", path.c_str(), e.what());
        return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status model_update_outputs(Instance *inst) {
    try {
        return update_outputs(inst);
    } catch (const std::exception &e) {
        shell_log(inst, fmi3Error, "logStatusError", "computing the outputs: %s", e.what());
        return fmi3Error;
    }
}

fmi3Status model_exit_initialization(Instance *inst) {
    if (check_parameters(inst, "fmi3ExitInitializationMode") != fmi3OK) return fmi3Error;
    try {  /* no exception may cross extern "C" */
        return initialize_state(inst);
    } catch (const std::exception &e) {
        shell_log(inst, fmi3Error, "logStatusError", "fmi3ExitInitializationMode: %s", e.what());
        return fmi3Error;
    }
}

void model_free_instance(Instance *inst) {
    delete context(inst);
    inst->model_context = nullptr;
}


fmi3Status model_do_step(Instance *inst, double step_s) {
    ModelVariables &v = inst->data.var;
    if (check_parameters(inst, "fmi3DoStep") != fmi3OK) return fmi3Error;
    /* the model is shared by all saved states of this instance: gravity comes from the state */
    context(inst)->model.gravity.linear(Vector3(0.0, 0.0, -v.gravity));
    if (v.course_regions == 0) inst->data.internal.region_friction[0] = v.friction;   /* tunable */
    long n_sub = (long)std::ceil(step_s / v.sub_step - 1e-9);
    if (n_sub < 1) n_sub = 1;
    const double h = step_s / (double)n_sub;
    StepTotals totals;
    if (v.monitor_window != inst->data.internal.window_id) restart_window(v, inst->data.internal);
    try {
        for (long i = 0; i < n_sub; i++) {
            const fmi3Status status = sub_step(inst, h, inst->data.time + (double)(i + 1) * h, totals, i == n_sub - 1);
            if (status != fmi3OK) return status;
        }
        v.step_abs_work = totals.abs_work;
        v.step_torque_squared = totals.torque_squared;
        v.total_abs_work += totals.abs_work;
        inst->data.internal.total_torque_squared += totals.torque_squared;
    } catch (const std::exception &e) {
        shell_log(inst, fmi3Error, "logStatusError", "fmi3DoStep: %s", e.what());
        return fmi3Error;
    }
    return fmi3OK;
}

}  // extern "C"
