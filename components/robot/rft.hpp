/* Resistive force theory: Li, Zhang and Goldman's generic form, the yield law, plates (terrain.py).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "contact.hpp"

namespace {

/* ------------------------------------------------------------------ resistive force theory (terrain.py) */

/* The generic form's (alpha_z, alpha_x) per unit zeta (Li, Zhang, Goldman 2013), mirrored outside |gamma| <= pi/2. */
void rft_alpha(double beta, double gamma, double &alpha_z, double &alpha_x) {
    const double pi = 3.14159265358979323846;
    beta = std::fmod(beta + pi / 2, pi);
    if (beta < 0.0) beta += pi;
    beta -= pi / 2;
    gamma = std::fmod(gamma + pi, 2 * pi);
    if (gamma < 0.0) gamma += 2 * pi;
    gamma -= pi;
    double sign = 1.0;
    if (gamma > pi / 2) { beta = -beta; gamma = pi - gamma; sign = -1.0; }
    else if (gamma < -pi / 2) { beta = -beta; gamma = -pi - gamma; sign = -1.0; }
    alpha_z = 0.206 + 0.169 * std::cos(2 * beta) + 0.212 * std::sin(2 * beta + gamma) + 0.358 * std::sin(gamma) +
              0.055 * std::sin(-2 * beta + gamma);
    alpha_x = sign * (-0.124 * std::cos(2 * beta + gamma) + 0.253 * std::cos(gamma) + 0.007 * std::cos(-2 * beta + gamma) +
                      0.088 * std::sin(2 * beta));
}

/* A unit vector across `axis`. */
Vector3 any_normal(const Vector3 &axis) {
    const Vector3 helper = std::fabs(axis[2]) < 0.9 ? Vector3(0.0, 0.0, 1.0) : Vector3(1.0, 0.0, 0.0);
    return axis.cross(helper).normalized();
}

/* RFT's force on a plate (normal or, if `across`, the motion's part across this axis; area) moving in unit direction
 * `motion` at `depth` below a surface whose normal is `up` (terrain.rft_resistance). */
Vector3 rft_resistance(const Vector3 &axis, bool across, double area, const Vector3 &motion, const Vector3 &up,
                       double depth, double zeta) {
    Vector3 n;
    if (across) {
        const Vector3 part = motion - motion.dot(axis) * axis;
        const double norm = part.norm();
        n = norm > 1e-12 ? Vector3(part / norm) : any_normal(axis);
    } else {
        n = axis.dot(motion) >= 0.0 ? axis : Vector3(-axis);
    }
    const double n_up = n.dot(up);
    Vector3 e_h = n - n_up * up;
    double h_norm = e_h.norm();
    if (h_norm > 1e-9) {
        e_h /= h_norm;
    } else {
        e_h = motion - motion.dot(up) * up;
        h_norm = e_h.norm();
        if (h_norm <= 1e-12) {
            e_h = Vector3(up[2], 0.0, -up[0]);
            h_norm = 1.0;
        }
        e_h /= h_norm;
    }
    const double beta = std::atan2(n_up, n.dot(e_h)) + 3.14159265358979323846 / 2;
    const double gamma = -std::atan2(motion.dot(up), motion.dot(e_h));
    double alpha_z, alpha_x;
    rft_alpha(beta, gamma, alpha_z, alpha_x);
    return (alpha_z * up - alpha_x * e_h) * (zeta * depth * area);
}

struct RftResult {
    Vector3 force = Vector3::Zero();
    Matrix3 stiffness = Matrix3::Zero(), damping = Matrix3::Zero();
    Vector3 anchor = Vector3::Zero();
    bool engaged = false, slipping = false;
    Vector3 motion = Vector3::Zero();     /* the direction of motion of a slipping plate */
};

/* A plate's elastic hold on the medium before it yields (terrain.rft_spring): k = zeta A |z| / delta, c = k tau,
 * tau = rft_relaxation_time. */
void rft_spring(const ModelVariables &v, double area, double depth, double &k, double &c) {
    k = v.rft_zeta * area * depth / v.rft_yield_displacement;
    c = k * v.rft_relaxation_time;
}

/* RFT as the yield law of a plastic contact, one pass of a step (terrain.rft_contact): the elastic predictor
 * (a spring-damper to the anchor) or, with `slip_motion`, RFT's force for that direction of motion. */
RftResult rft_contact(const ModelVariables &v, const Vector3 &p, const Vector3 &pdot, const Vector3 &axis, bool across,
                      double area, const Vector3 &anchor_in, bool engaged, const Vector3 &up, double depth,
                      const Vector3 *slip_motion) {
    RftResult r;
    r.anchor = p;
    if (depth <= 0.0) return r;
    r.engaged = true;
    r.anchor = engaged ? anchor_in : p;
    if (slip_motion != nullptr) {
        r.force = rft_resistance(axis, across, area, *slip_motion, up, depth, v.rft_zeta);
        r.slipping = true;
        r.motion = *slip_motion;
        return r;
    }
    double k, c;
    rft_spring(v, area, depth, k, c);
    r.force = -k * (p - r.anchor) - c * pdot;
    r.stiffness = k * Matrix3::Identity();
    r.damping = c * Matrix3::Identity();
    return r;
}

/* Whether a sticking plate yields (terrain.rft_yield_motion): the force its spring applied over the step opposes
 * a motion -applied/|applied|; it slips if that force exceeds RFT's resistance to the motion. */
bool rft_yield_motion(const RftResult &r, const Vector3 &axis, bool across, double area, const Vector3 &applied,
                      const Vector3 &up, double depth, double zeta, Vector3 &motion) {
    if (!r.engaged || r.slipping) return false;
    const double norm = applied.norm();
    if (norm == 0.0) return false;
    motion = -applied / norm;
    const double resistance = rft_resistance(axis, across, area, motion, up, depth, zeta).norm();
    return norm > resistance * (1.0 + 1e-9);
}

/* A slipping plate's anchor after the step (terrain.rft_slip_anchor): the return mapping of the step's actual motion.
 * The spring stretched by the displacement stands for the motion; above RFT's resistance to it the anchor moves so
 * the spring holds that resistance against the motion, else the plate stopped within the step and keeps it. */
Vector3 rft_slip_anchor(const ModelVariables &v, const RftResult &r, const Vector3 &axis, bool across, double area,
                        const Vector3 &up, double depth, const Vector3 &p, const Vector3 &end_velocity, double h) {
    double k, c;
    rft_spring(v, area, depth, k, c);
    const Vector3 end_position = p + h * end_velocity;
    const Vector3 trial = -k * (end_position - r.anchor) - c * end_velocity;
    const double norm = trial.norm();
    if (norm == 0.0) return r.anchor;
    const Vector3 motion = -trial / norm;
    const double resistance = rft_resistance(axis, across, area, motion, up, depth, v.rft_zeta).norm();
    if (norm <= resistance) return r.anchor;
    return end_position + (-resistance * motion + c * end_velocity) / k;
}

}  // namespace
