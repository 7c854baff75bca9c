/* Penalty contact on the rigid floor and on Bekker's sand: normal force, stick-slip friction on the exact
 * cone (terrain.py).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "terrain.hpp"

namespace {

/* ------------------------------------------------------------------ penalty contact (rigid, bekker) */

struct Contact {
    Vector3 force = Vector3::Zero();
    Matrix3 stiffness = Matrix3::Zero(), damping = Matrix3::Zero();
    Vector3 anchor = Vector3::Zero();
    Vector3 normal = Vector3::UnitZ();    /* the normal it acts along: the region's or a wall's */
    double sinkage = 0.0, compression = 0.0, penetration = 0.0;
    bool active = false, slipping = false;
};

/* The penalty law (terrain.contact_force). `force_slip`: friction at the cone's limit; `released`: no force (a
 * later pass of a step whose contact would have pulled). A slipping contact's friction is mu times the normal force
 * at the step's end (K and C couple the normal motion into the tangential force). */
Contact contact(const ModelVariables &v, const ModelInternal &s, const Vector3 &p, const Vector3 &pdot,
                const Vector3 &anchor, double sinkage, bool force_slip, bool released = false) {
    Contact c;
    const Surface surface = surface_at(s, p[0]);
    Vector3 n = surface.normal;
    double height = height_above(surface, p);
    double wall_distance;
    Vector3 wall_normal;
    int beyond;
    if (-height > 0.0 && wall_at(s, p, wall_distance, wall_normal, beyond) && wall_distance < -height) {
        n = wall_normal;             /* nearer the block's side face than its top */
        height = -wall_distance;
    }
    c.normal = n;
    const double penetration = -height;
    const double penetration_rate = -n.dot(pdot);
    const Vector3 on_plane = p - height * n;
    c.anchor = on_plane;
    c.penetration = penetration;
    if (penetration <= 0.0 || surface.law == LAW_RFT) return c;
    const bool plastic = surface.law == LAW_BEKKER;
    if (!plastic) sinkage = 0.0;
    c.sinkage = sinkage;
    const double compression = penetration - sinkage;
    c.compression = compression;
    if (compression <= 0.0) return c;
    const double k = v.normal_stiffness;
    double elastic = k * compression;
    double stiffness_n = k;
    if (plastic) {
        const double b = v.foot_pad_width;
        const double yield_force = b * b * (v.bekker_kc / b + v.bekker_kphi) * std::pow(penetration, v.bekker_n);
        if (elastic >= yield_force) {
            c.sinkage = penetration - yield_force / k;
            elastic = yield_force;
            stiffness_n = v.bekker_n * yield_force / penetration;
        }
    }
    const double normal_force = elastic + v.normal_damping * penetration_rate;
    if (normal_force <= 0.0 || released) return c;
    const Vector3 tangential_velocity = pdot - n.dot(pdot) * n;
    const double kt = v.tangential_stiffness, ct = v.tangential_damping;
    Vector3 stretch = on_plane - anchor;
    stretch -= n.dot(stretch) * n;      /* tangential (an anchor from another face has a normal part) */
    const Vector3 trial = -kt * stretch - ct * tangential_velocity;
    const double trial_norm = trial.norm();
    const double limit = surface.friction * normal_force;
    const Matrix3 nn = n * n.transpose();
    const Matrix3 tangent = Matrix3::Identity() - nn;
    Vector3 friction = trial;
    c.anchor = anchor;
    if (trial_norm > limit || (force_slip && trial_norm > 0.0)) {
        const Vector3 direction = trial / trial_norm;
        friction = direction * limit;
        c.anchor = on_plane + (friction + ct * tangential_velocity) / kt;
        const Matrix3 coupling = surface.friction * direction * n.transpose();
        c.stiffness = stiffness_n * (nn + coupling);
        c.damping = v.normal_damping * (nn + coupling);
        c.slipping = true;
    } else {
        c.stiffness = stiffness_n * nn + kt * tangent;
        c.damping = v.normal_damping * nn + ct * tangent;
    }
    c.force = normal_force * n + friction;
    c.active = true;
    return c;
}

/* The force a point's law applied over the step: f - h K v+ - C (v+ - v). */
Vector3 applied_force(const Vector3 &force, const Matrix3 &stiffness, const Matrix3 &damping, const Vector3 &velocity,
                      const Vector3 &next_velocity, double h) {
    return force - h * (stiffness * next_velocity) - damping * (next_velocity - velocity);
}

/* |f_t| / (mu f_n) of a force a contact applied, along its normal (huge when it pulls with friction). */
double cone_ratio(const Contact &c, const Vector3 &applied, double friction) {
    const double f_n = c.normal.dot(applied);
    const double f_t = (applied - f_n * c.normal).norm();
    if (f_n <= 0.0) return f_t > 0.0 ? 1e9 : 0.0;
    return f_t / (friction * f_n);
}

/* Whether a sticking contact's applied force leaves the friction cone (terrain.outside_cone). */
bool outside_cone(const Contact &c, const Vector3 &applied, double friction) {
    const double f_n = c.normal.dot(applied);
    const double f_t = (applied - f_n * c.normal).norm();
    return c.active && !c.slipping && f_t > friction * std::fmax(f_n, 0.0) * (1 + 1e-9) + 1e-12;
}

}  // namespace
