/* One sub-step: assembly, the contact passes, the solve, the integration (reference.py's step).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "servo.hpp"
#include "contact_points.hpp"
#include "clearance.hpp"
#include "block_solve.hpp"

namespace {

bool finite_state(const ModelInternal &s, double max_speed, std::string &why) {
    for (int i = 0; i < ROBOT_NQ; i++) {
        if (!std::isfinite(s.q[i])) { why = "q[" + std::to_string(i) + "] is not finite"; return false; }
    }
    for (int i = 0; i < ROBOT_NV; i++) {
        if (!std::isfinite(s.v[i])) { why = "v[" + std::to_string(i) + "] is not finite"; return false; }
        if (std::fabs(s.v[i]) > max_speed) {
            why = "v[" + std::to_string(i) + "] = " + std::to_string(s.v[i]) + " exceeds max_speed (exploding state)";
            return false;
        }
    }
    return true;
}

struct StepTotals {
    double abs_work = 0.0, torque_squared = 0.0;
};

void restart_window(const ModelVariables &var, ModelInternal &s) {
    s.window_id = var.monitor_window;
    for (int j = 0; j < N_JOINTS; j++) s.peak_abs_qdot[j] = s.peak_abs_tau[j] = 0.0;
    s.peak_tilt[0] = s.peak_tilt[1] = 0.0;
    s.min_leg_clearance = 1e9;
    s.peak_friction_ratio = 0.0;
    s.fallen_in_window = 0;
}

/* ------------------------------------------------------------------ dynamics */

/* The linear system of one linearly implicit sub-step (reference.py): matrix * a = force. */
struct Assembly {
    MatrixV matrix;
    VectorV force;
    double tau[N_JOINTS];                 /* servo torques at the step's start */
    double servo_stiffness[N_JOINTS], servo_damping[N_JOINTS];
    Contact contacts[N_CONTACTS];         /* penalty contacts (anchors and sinkage after the step) */
    RftResult plates[N_RFT_ELEMENTS];     /* RFT plates (anchors after the step) */
};

/* One point's part of the system on its Jacobian's columns: J^T (f - h K v) and J^T (h C + h^2 K) J. */
struct PointBlock {
    Eigen::Matrix<double, CONTACT_COLUMNS, 1> generalized;
    Eigen::Matrix<double, CONTACT_COLUMNS, CONTACT_COLUMNS> block;
};

/* A point's block (coefficient-wise products: at these fixed sizes Eigen's default product would go through its
 * blocked GEMM path). */
PointBlock point_block(const Point &point, const Vector3 &force, const Matrix3 &stiffness, const Matrix3 &damping,
                       double h) {
    const CompactJacobian &jc = point.jacobian;
    const Vector3 applied = force - h * stiffness.lazyProduct(point.velocity);
    const Matrix3 coupling = h * damping + h * h * stiffness;
    const Eigen::Matrix<double, 3, CONTACT_COLUMNS> coupled = coupling.lazyProduct(jc);
    return {jc.transpose().lazyProduct(applied), jc.transpose().lazyProduct(coupled)};
}

/* Adds a point's block to the system. */
void add_block(const Point &point, const PointBlock &part, MatrixV &matrix, VectorV &generalized_force) {
    for (int i = 0; i < CONTACT_COLUMNS; i++) {
        generalized_force[point.columns[i]] += part.generalized[i];
        for (int k = 0; k < CONTACT_COLUMNS; k++) matrix(point.columns[i], point.columns[k]) += part.block(i, k);
    }
}

/* Adds a point's block straight to the system (what point_block and add_block do, without keeping the block). */
void add_point(const Point &point, const Vector3 &force, const Matrix3 &stiffness, const Matrix3 &damping, double h,
               MatrixV &matrix, VectorV &generalized_force) {
    add_block(point, point_block(point, force, stiffness, damping, h), matrix, generalized_force);
}

/* M(q) (CRBA, which also leaves the joint Jacobians for the contacts), -h(q, v) and the servo terms (torque, and
 * its stiffness and damping folded into the matrix); the contact points and plates. */
void assemble_dynamics(Context &ctx, const ModelVariables &var, const ModelInternal &s, double h, Points &points,
                       Assembly &a) {
    const Eigen::Map<const Eigen::Matrix<double, ROBOT_NQ, 1>> q(s.q);
    const Eigen::Map<const VectorV> v(s.v);
    pinocchio::crba(ctx.model, *ctx.data, q, pinocchio::Convention::WORLD);
    a.matrix = ctx.data->M;
    a.matrix.triangularView<Eigen::StrictlyLower>() = a.matrix.transpose().triangularView<Eigen::StrictlyLower>();
    a.force = -pinocchio::nonLinearEffects(ctx.model, *ctx.data, q, v);
    for (int j = 0; j < N_JOINTS; j++) {
        const int row = BASE_NV + j;
        const double speed = s.v[BASE_NV + j];
        const Servo servo_j = servo(var, var.q_ref[j] - s.q[BASE_NQ + j], speed);
        a.tau[j] = servo_j.torque;
        a.servo_stiffness[j] = servo_j.stiffness;
        a.servo_damping[j] = servo_j.damping;
        a.force[row] += servo_j.torque - h * servo_j.stiffness * speed;
        a.matrix(row, row) += h * servo_j.damping + h * h * servo_j.stiffness;
    }
    contact_points(ctx, s, points, true);
}

/* Which contacts and plates slip in a pass: a contact in `contact` takes the cone's limit, a plate with
 * `plate[e]` meets RFT's force for the direction `motion[e]`; a contact in `released` has none. `redo_plate`:
 * which plates' guesses changed since the last solve (all before the first): only those plates are evaluated
 * and their blocks built again, the others' kept from the pass before and added in the same order, so the system
 * is the same to the last bit as one built afresh. (Contacts are cheap to evaluate and few: keeping their blocks
 * cost the flat floor's single pass 3 % in memory traffic, so they are built in every pass.) */
struct SlipGuess {
    bool contact[N_CONTACTS] = {};
    bool released[N_CONTACTS] = {};   /* contacts that would pull: no force in the pass */
    bool plate[N_RFT_ELEMENTS] = {};
    Vector3 motion[N_RFT_ELEMENTS];
    bool redo_plate[N_RFT_ELEMENTS];

    SlipGuess() { std::fill(std::begin(redo_plate), std::end(redo_plate), true); }
};

/* The plates' blocks of the last pass (reused where the guess did not change). */
struct PassBlocks {
    PointBlock plate[N_RFT_ELEMENTS];
};

/* The RFT plates (where the course has sand) and penalty contacts added to a copy of the base system and solved,
 * with the slip guess, by the system's block structure (block_solve.hpp: exact, symmetric or not). Discard when a
 * point is deeper than max_penetration. */
fmi3Status solve_with_contacts(Instance *inst, const Points &points, const Assembly &base, const SlipGuess &guess,
                               double h, double t_start, bool sand, Assembly &a, PassBlocks &blocks,
                               VectorV &acceleration) {
    const ModelVariables &var = inst->data.var;
    const ModelInternal &s = inst->data.internal;
    a.matrix = base.matrix;
    a.force = base.force;
    for (int e = 0; sand && e < N_RFT_ELEMENTS; e++) {
        RftResult &plate = a.plates[e];
        if (guess.redo_plate[e]) {
            plate = element_contact(var, s, points, e, guess.plate[e] ? &guess.motion[e] : nullptr);
            if (plate.engaged)
                blocks.plate[e] = point_block(points.element[e], plate.force, plate.stiffness, plate.damping, h);
        }
        if (plate.engaged) add_block(points.element[e], blocks.plate[e], a.matrix, a.force);
    }
    for (int c = 0; c < N_CONTACTS; c++) {
        const Point &point = points.contact[c];
        Contact &result = a.contacts[c];
        result = contact(var, s, point.position, point.velocity, Vector3(s.anchor[c]), s.sinkage[c], guess.contact[c],
                         guess.released[c]);
        if (result.compression > var.max_penetration) {
            shell_log(inst, fmi3Discard, "logStatusDiscard",
                      "fmi3DoStep: %s penetrates the ground by %g m (> max_penetration = %g m) at t = %.6f s",
                      CONTACT_FRAMES[c], result.compression, var.max_penetration, t_start);
            return fmi3Discard;
        }
        if (result.active) add_point(point, result.force, result.stiffness, result.damping, h, a.matrix, a.force);
    }
    acceleration = block_solve::solve(a.matrix, a.force);
    return fmi3OK;
}

/* Velocity of a point at the step's end, from v+ = v + h a on its Jacobian's columns. */
Vector3 next_velocity(const Point &point, const VectorV &v_next) {
    Eigen::Matrix<double, CONTACT_COLUMNS, 1> columns;
    for (int k = 0; k < CONTACT_COLUMNS; k++) columns[k] = v_next[point.columns[k]];
    return point.jacobian * columns;
}

/* Semi-implicit Euler on the Lie group: v+ = v + h a, q+ = integrate(q, h v+); contact memory kept. */
void integrate(Context &ctx, const Assembly &a, const VectorV &v_next, double h, ModelInternal &s) {
    const Eigen::Map<const Eigen::Matrix<double, ROBOT_NQ, 1>> q(s.q);
    Eigen::Matrix<double, ROBOT_NQ, 1> q_next;
    pinocchio::integrate(ctx.model, q, (h * v_next).eval(), q_next);
    Eigen::Map<Eigen::Matrix<double, ROBOT_NQ, 1>>(s.q) = q_next;
    Eigen::Map<VectorV>(s.v) = v_next;
    for (int c = 0; c < N_CONTACTS; c++) {
        for (int i = 0; i < 3; i++) s.anchor[c][i] = a.contacts[c].anchor[i];
        s.sinkage[c] = a.contacts[c].sinkage;
    }
}

/* The plates after the step: anchors (a slipping plate's from its end velocity), whether each is in the medium, and
 * the force each leg's plates applied. */
void keep_plates(const ModelVariables &var, const Assembly &a, const Points &points, const VectorV &v_next, double h,
                 ModelInternal &s) {
    for (int leg = 0; leg < N_LEGS; leg++) s.last_rft_leg_force[leg][0] = s.last_rft_leg_force[leg][1] =
        s.last_rft_leg_force[leg][2] = 0.0;
    for (int e = 0; e < N_RFT_ELEMENTS; e++) {
        const RftResult &plate = a.plates[e];
        Vector3 anchor = plate.anchor;
        if (plate.engaged) {
            const Point &element = points.element[e];
            const Vector3 end_velocity = next_velocity(element, v_next);
            if (plate.slipping) {
                Vector3 up;
                const double depth = element_depth(s, points, e, up);
                anchor = rft_slip_anchor(var, plate, points.element_axis[e], points.element_across[e],
                                         points.element_area[e], up, depth, element.position, end_velocity, h);
            }
            const int leg = element_leg(e);
            if (leg >= 0) {
                const Vector3 applied = applied_force(plate.force, plate.stiffness, plate.damping, element.velocity,
                                                      end_velocity, h);
                for (int i = 0; i < 3; i++) s.last_rft_leg_force[leg][i] += applied[i];
            }
        }
        for (int i = 0; i < 3; i++) s.rft_anchor[e][i] = anchor[i];
        s.rft_engaged[e] = plate.engaged ? 1 : 0;
    }
}

/* The torques the servos applied over the step (tau - h Ks qdot+ - Ds (qdot+ - qdot)), eq. (23)'s energy terms. */
void applied_torques(const Assembly &a, const VectorV &v, const VectorV &v_next, double h, double *tau,
                     StepTotals &totals) {
    double power = 0.0;
    for (int j = 0; j < N_JOINTS; j++) {
        const double speed = v[BASE_NV + j], next = v_next[BASE_NV + j];
        tau[j] = a.tau[j] - h * a.servo_stiffness[j] * next - a.servo_damping[j] * (next - speed);
        power += tau[j] * next;
        totals.torque_squared += tau[j] * tau[j] * h;
    }
    totals.abs_work += std::fabs(power) * h;
}

/* The window statistics of one sub-step: applied torques, end speeds, the start pose's tilt, body contact and the
 * contacts' friction ratio; the legs' clearance where `clearance` is asked for (once per communication step: the
 * learner's leg-collision event reads it per action period, and it costs 3 % of a sub-step). */
void monitor(Context &ctx, const Points &points, const double *tau, double start_tilt[2], bool body_touches,
             double friction_ratio, bool clearance, ModelInternal &s) {
    for (int j = 0; j < N_JOINTS; j++) {
        s.peak_abs_qdot[j] = std::fmax(s.peak_abs_qdot[j], std::fabs(s.v[BASE_NV + j]));
        s.peak_abs_tau[j] = std::fmax(s.peak_abs_tau[j], std::fabs(tau[j]));
    }
    for (int i = 0; i < 2; i++) s.peak_tilt[i] = std::fmax(s.peak_tilt[i], start_tilt[i]);
    if (clearance) {
        Vector3 feet[N_LEGS];
        for (int leg = 0; leg < N_LEGS; leg++) feet[leg] = points.contact[leg].position;
        s.min_leg_clearance = std::fmin(s.min_leg_clearance, leg_clearance(ctx, feet));
    }
    s.peak_friction_ratio = std::fmax(s.peak_friction_ratio, friction_ratio);
    if (body_touches) s.fallen_in_window = 1;
}

/* One sub-step of length h ending at t_end: assemble (dynamics, servos, RFT), contacts, solve; a sticking contact
 * whose applied force left the friction cone slips and the step is solved again; integrate. `clearance`: also
 * measure the legs' clearance (at the sub-step's start) for the window statistics. */
/* A sub-step's scratch: written before it is read in every sub-step (`Points::clear` resets what is read
 * conditionally), so it is made once per thread instead of zero-initialised each time (about 45 kB). */
struct Scratch {
    Assembly base, pass;
    Points points;
    PassBlocks blocks;
};

fmi3Status sub_step(Instance *inst, double h, double t_end, StepTotals &totals, bool clearance) {
    Context &ctx = *context(inst);
    const ModelVariables &var = inst->data.var;
    ModelInternal &s = inst->data.internal;
    thread_local Scratch scratch;
    Assembly &base = scratch.base, &a = scratch.pass;
    Points &points = scratch.points;
    points.clear();
    const bool sand = has_sand(s);
    assemble_dynamics(ctx, var, s, h, points, base);
    const VectorV v = Eigen::Map<const VectorV>(s.v);
    SlipGuess guess;
    VectorV acceleration, v_next;
    double worst_ratio = 0.0;
    for (int pass = 0; pass < MAX_CONE_PASSES; pass++) {
        const fmi3Status status = solve_with_contacts(inst, points, base, guess, h, t_end - h, sand, a,
                                                      scratch.blocks, acceleration);
        if (status != fmi3OK) return status;
        std::fill(std::begin(guess.redo_plate), std::end(guess.redo_plate), false);
        v_next = v + h * acceleration;
        bool changed = false;
        worst_ratio = 0.0;
        for (int c = 0; c < N_CONTACTS; c++) {
            const Contact &result = a.contacts[c];
            if (!result.active) continue;
            const Point &point = points.contact[c];
            const Surface surface = surface_at(s, point.position[0]);
            const Vector3 applied = applied_force(result.force, result.stiffness, result.damping, point.velocity,
                                                  next_velocity(point, v_next), h);
            worst_ratio = std::fmax(worst_ratio, cone_ratio(result, applied, surface.friction));
            if (result.normal.dot(applied) < 0.0) {
                guess.released[c] = true;
                changed = true;
            } else if (outside_cone(result, applied, surface.friction)) {
                guess.contact[c] = true;
                changed = true;
            }
        }
        for (int e = 0; sand && e < N_RFT_ELEMENTS; e++) {
            const RftResult &plate = a.plates[e];
            if (!plate.engaged || plate.slipping) continue;
            const Point &element = points.element[e];
            const Vector3 applied = applied_force(plate.force, plate.stiffness, plate.damping, element.velocity,
                                                  next_velocity(element, v_next), h);
            Vector3 up;
            const double depth = element_depth(s, points, e, up);
            if (rft_yield_motion(plate, points.element_axis[e], points.element_across[e], points.element_area[e],
                                 applied, up, depth, var.rft_zeta, guess.motion[e])) {
                guess.plate[e] = guess.redo_plate[e] = true;
                changed = true;
            }
        }
        if (!changed) break;
    }
    double start_tilt[2];
    tilt(s, start_tilt);
    bool body_touches = false;
    for (int c = N_LEGS; c < N_CONTACTS; c++) {
        body_touches |= height_above(surface_at(s, points.contact[c].position[0]), points.contact[c].position) < 0.0;
    }
    double tau[N_JOINTS];
    applied_torques(base, v, v_next, h, tau, totals);
    std::memcpy(s.last_tau, tau, sizeof(tau));
    integrate(ctx, a, v_next, h, s);
    if (sand) keep_plates(var, a, points, v_next, h, s);    /* without sand every plate stays out of it */
    monitor(ctx, points, tau, start_tilt, body_touches, worst_ratio, clearance, s);
    std::string why;
    if (!finite_state(s, var.max_speed, why)) {
        shell_log(inst, fmi3Discard, "logStatusDiscard", "fmi3DoStep: %s at t = %.6f s", why.c_str(), t_end);
        return fmi3Discard;
    }
    return fmi3OK;
}

}  // namespace
