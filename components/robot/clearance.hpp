/* Leg-leg clearance: the smallest distance between two legs' segments (clearance.py).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "robot_common.hpp"

namespace {

/* ------------------------------------------------------------------ leg-leg clearance (clearance.py) */

/* Smallest distance between segments p1-q1 and p2-q2 (closest points, Ericson 2005, sec. 5.1.9). */
double segment_distance(const Vector3 &p1, const Vector3 &q1, const Vector3 &p2, const Vector3 &q2) {
    const Vector3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
    const double a = d1.dot(d1), e = d2.dot(d2), f = d2.dot(r);
    auto clamp01 = [](double x) { return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x); };
    double s = 0.0, t = 0.0;
    if (a <= 1e-18 && e <= 1e-18) return r.norm();
    if (a <= 1e-18) {
        t = clamp01(f / e);
    } else {
        const double c = d1.dot(r);
        if (e <= 1e-18) {
            s = clamp01(-c / a);
        } else {
            const double b = d1.dot(d2), denominator = a * e - b * b;
            s = denominator > 1e-18 ? clamp01((b * f - c * e) / denominator) : 0.0;
            t = (b * s + f) / e;
            if (t < 0.0) { s = clamp01(-c / a); t = 0.0; }
            else if (t > 1.0) { s = clamp01((b - c) / a); t = 1.0; }
        }
    }
    return (p1 + d1 * s - (p2 + d2 * t)).norm();
}

/* Smallest clearance between adjacent legs' femur and tibia capsules; needs data.oMi and the feet. */
double leg_clearance(const Context &ctx, const Vector3 *feet) {
    const double radius[2] = {FEMUR_RADIUS_M, TIBIA_RADIUS_M};
    double worst = 1e9;
    for (int i = 0; i < N_LEGS; i++) {
        const int j = (i + 1) % N_LEGS;
        const Vector3 a[3] = {ctx.data->oMi[ctx.knee_joints[i]].translation(),
                              ctx.data->oMi[ctx.ankle_joints[i]].translation(), feet[i]};
        const Vector3 b[3] = {ctx.data->oMi[ctx.knee_joints[j]].translation(),
                              ctx.data->oMi[ctx.ankle_joints[j]].translation(), feet[j]};
        for (int u = 0; u < 2; u++) {
            for (int w = 0; w < 2; w++) {
                const double d = segment_distance(a[u], a[u + 1], b[w], b[w + 1]) - radius[u] - radius[w];
                if (d < worst) worst = d;
            }
        }
    }
    return worst;
}

/* |roll| and |pitch - terrain pitch| of the base (the start pose pitches the base by -slope), over the region under it. */
void tilt(const ModelInternal &s, double out[2]) {
    const Eigen::Quaterniond quaternion(s.q[QUATERNION_W], s.q[QUATERNION_X], s.q[QUATERNION_X + 1],
                                        s.q[QUATERNION_X + 2]);
    const Vector3 rpy = pinocchio::rpy::matrixToRpy(quaternion.normalized().toRotationMatrix());
    const Surface surface = surface_at(s, s.q[0]);
    const double slope = std::atan2(-surface.normal[0], surface.normal[2]);
    out[0] = std::fabs(rpy[0]);
    out[1] = std::fabs(rpy[1] + slope);
}

}  // namespace
