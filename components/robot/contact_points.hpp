/* Kinematics of the contact points and RFT plates: positions, velocities, compact Jacobians (reference.py).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "rft.hpp"

namespace {

/* ------------------------------------------------------------------ kinematics of the contact points and RFT plates */

/* A point on the robot with its world-aligned translational Jacobian on the 9 columns it can depend on. */
struct Point {
    Vector3 position = Vector3::Zero(), velocity = Vector3::Zero();
    CompactJacobian jacobian = CompactJacobian::Zero();
    int columns[CONTACT_COLUMNS] = {};
    bool has_jacobian = false;
};

/* The RFT plates: RFT_SEGMENTS per tibia and its foot cap (per leg), and the four body quarters. */
constexpr int N_RFT_ELEMENTS = N_LEGS * (RFT_SEGMENTS + 1) + (N_CONTACTS - N_LEGS);
static_assert(N_RFT_ELEMENTS == N_RFT_PLATES, "the plates of model_internal.h and reference.py");

/* The plates in a fixed order (reference.py): per leg its RFT_SEGMENTS tibia plates and foot cap, then the body's
 * quarters; `live` marks those computed (in an RFT region and below its surface, or a neighbour of one). */
struct Points {
    Point contact[N_CONTACTS];       /* feet, then body corners */
    Point ankle[N_LEGS];             /* the tibia's frame origin */
    Point element[N_RFT_ELEMENTS];
    Vector3 element_axis[N_RFT_ELEMENTS];
    bool element_across[N_RFT_ELEMENTS];
    double element_area[N_RFT_ELEMENTS];
    bool live[N_RFT_ELEMENTS] = {};

    /* Back to "nothing computed": what contact_points() writes only for some points (Jacobians and velocities of
     * the points below a surface, the live plates) is read only where it wrote it, once these are reset. */
    void clear() {
        for (Point &point : contact) { point.has_jacobian = false; point.velocity.setZero(); }
        for (Point &point : ankle) { point.has_jacobian = false; point.velocity.setZero(); }
        for (bool &flag : live) flag = false;
    }
};

/* The leg a plate belongs to, or -1 for the body's. */
constexpr int element_leg(int e) { return e < N_LEGS * (RFT_SEGMENTS + 1) ? e / (RFT_SEGMENTS + 1) : -1; }

/* Jacobian of frame `frame` (3 x 9 columns of the base and of leg `leg`'s joints), and the point's velocity. */
void frame_point(Context &ctx, const VectorV &v, pinocchio::FrameIndex frame, int leg, Point &point) {
    Eigen::Matrix<double, 6, ROBOT_NV> jacobian;
    jacobian.setZero();
    pinocchio::getFrameJacobian(ctx.model, *ctx.data, frame, pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
    Eigen::Matrix<double, CONTACT_COLUMNS, 1> v_columns;
    for (int k = 0; k < CONTACT_COLUMNS; k++) {
        const int column = k < BASE_NV ? k : BASE_NV + 3 * leg + (k - BASE_NV);
        point.columns[k] = column;
        point.jacobian.col(k) = jacobian.block<3, 1>(0, column);
        v_columns[k] = v[column];
    }
    point.velocity = point.jacobian * v_columns;
    point.has_jacobian = true;
}

/* Contact points at (q, v) and, where the terrain is granular (rft), the plates. Jacobians only for what is
 * below its region's surface (the rest carries no force). With `kinematics_done` the caller has already run a
 * pass that fills data.oMi and data.J (CRBA in the WORLD convention, or forwardKinematics then
 * computeJointJacobians(model, data)). */
void contact_points(Context &ctx, const ModelInternal &s, Points &points, bool kinematics_done = false) {
    const Eigen::Map<const Eigen::Matrix<double, ROBOT_NQ, 1>> q(s.q);
    const Eigen::Map<const VectorV> v(s.v);
    if (!kinematics_done) pinocchio::computeJointJacobians(ctx.model, *ctx.data, q);
    for (int c = 0; c < N_CONTACTS; c++) {
        Point &point = points.contact[c];
        point.position = pinocchio::updateFramePlacement(ctx.model, *ctx.data, ctx.contact_frames[c]).translation();
        const Surface surface = surface_at(s, point.position[0]);
        if (height_above(surface, point.position) < 0.0) {
            frame_point(ctx, v, ctx.contact_frames[c], c < N_LEGS ? c : 0, point);
        }
    }
    const bool sand = has_sand(s);
    for (int leg = 0; leg < N_LEGS; leg++) {
        Point &ankle = points.ankle[leg];
        ankle.position = pinocchio::updateFramePlacement(ctx.model, *ctx.data, ctx.tibia_frames[leg]).translation();
        const Point &foot = points.contact[leg];
        const Surface at_foot = surface_at(s, foot.position[0]), at_ankle = surface_at(s, ankle.position[0]);
        const bool below = height_above(at_foot, foot.position) < 0.0 || height_above(at_ankle, ankle.position) < 0.0;
        if (!sand || !below) continue;
        frame_point(ctx, v, ctx.tibia_frames[leg], leg, ankle);
        Point foot_point = foot;
        if (!foot_point.has_jacobian) frame_point(ctx, v, ctx.contact_frames[leg], leg, foot_point);
        const Vector3 segment = foot_point.position - ankle.position;
        const double length = segment.norm();
        const Vector3 axis = segment / length;
        const int first = leg * (RFT_SEGMENTS + 1);
        for (int k = 0; k < RFT_SEGMENTS; k++) {
            const double t = (k + 0.5) / RFT_SEGMENTS;
            Point &element = points.element[first + k];
            element.position = ankle.position + t * segment;
            element.jacobian = (1.0 - t) * ankle.jacobian + t * foot_point.jacobian;
            std::memcpy(element.columns, ankle.columns, sizeof(element.columns));
            element.velocity = (1.0 - t) * ankle.velocity + t * foot_point.velocity;
            element.has_jacobian = true;
            points.element_axis[first + k] = axis;
            points.element_across[first + k] = true;
            points.element_area[first + k] = length / RFT_SEGMENTS * TIBIA_WIDTH_M;
            points.live[first + k] = true;
        }
        points.element[first + RFT_SEGMENTS] = foot_point;
        points.element_axis[first + RFT_SEGMENTS] = axis;
        points.element_across[first + RFT_SEGMENTS] = false;
        points.element_area[first + RFT_SEGMENTS] = FOOT_CAP_AREA_M2;
        points.live[first + RFT_SEGMENTS] = true;
    }
    const Vector3 down = ctx.data->oMf[ctx.contact_frames[N_LEGS]].rotation().col(2);
    for (int c = N_LEGS; c < N_CONTACTS; c++) {
        const Point &corner = points.contact[c];
        if (!sand || !corner.has_jacobian) continue;
        const int e = N_LEGS * (RFT_SEGMENTS + 1) + (c - N_LEGS);
        points.element[e] = corner;
        points.element_axis[e] = down;
        points.element_across[e] = false;
        points.element_area[e] = BODY_QUARTER_AREA_M2;
        points.live[e] = true;
    }
}

/* The sand's normal at plate e and its depth below the sand's surface (0 outside sand). */
double element_depth(const ModelInternal &s, const Points &points, int e, Vector3 &up) {
    return granular_depth(s, points.element[e].position, up);
}

/* Plate e's law for one pass: the predictor, or RFT's force for `slip_motion`. */
RftResult element_contact(const ModelVariables &var, const ModelInternal &s, const Points &points, int e,
                          const Vector3 *slip_motion = nullptr) {
    if (!points.live[e]) return RftResult();
    Vector3 up;
    const double depth = element_depth(s, points, e, up);
    const Point &element = points.element[e];
    return rft_contact(var, element.position, element.velocity, points.element_axis[e], points.element_across[e],
                       points.element_area[e], Vector3(s.rft_anchor[e]), s.rft_engaged[e] != 0, up, depth,
                       slip_motion);
}

}  // namespace
