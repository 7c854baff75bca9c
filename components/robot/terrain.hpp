/* The terrain as a course of regions along x: surfaces, walls, granular depth (terrain.py).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "robot_common.hpp"

namespace {

/* ------------------------------------------------------------------ the terrain: a course of regions (terrain.py) */

struct Surface {
    Vector3 normal;
    double offset;      /* the region's plane: normal . p = offset */
    double friction;
    int law;            /* LAW_RIGID, LAW_BEKKER, LAW_RFT */
};

/* The regions from the parameters: the course's, or one plane through the origin (slope, friction,
 * granular_model). Heights are continuous at every region's start. Part of the FMU state. */
void set_up_course(const ModelVariables &v, ModelInternal &s) {
    const int n = v.course_regions > 0 ? (int)v.course_regions : 1;
    s.n_regions = n;
    double x = 0.0, height = 0.0;
    for (int i = 0; i < n; i++) {
        const double slope = v.course_regions > 0 ? v.course_slope[i] : v.slope;
        s.region_start[i] = v.course_regions > 0 ? v.course_start[i] : 0.0;
        s.region_friction[i] = v.course_regions > 0 ? v.course_friction[i] : v.friction;
        s.region_law[i] = v.course_regions > 0 ? (int)v.course_law[i] : (int)v.granular_model;
        s.region_normal[i][0] = -std::sin(slope);
        s.region_normal[i][1] = 0.0;
        s.region_normal[i][2] = std::cos(slope);
        if (i > 0) {
            const double previous_slope = v.course_slope[i - 1];
            height += std::tan(previous_slope) * (s.region_start[i] - x);
            x = s.region_start[i];
            s.region_offset[i] = s.region_normal[i][0] * x + s.region_normal[i][2] * height;
        } else {
            s.region_offset[i] = 0.0;
        }
    }
}

Surface surface_at(const ModelInternal &s, double x) {
    int i = 0;
    for (int k = 1; k < s.n_regions; k++) {
        if (x >= s.region_start[k]) i = k;
    }
    return {Vector3(s.region_normal[i][0], s.region_normal[i][1], s.region_normal[i][2]), s.region_offset[i],
            s.region_friction[i], s.region_law[i]};
}

/* Signed distance of p above its region's surface, along the region's normal. */
double height_above(const Surface &surface, const Vector3 &p) { return surface.normal.dot(p) - surface.offset; }

/* The nearest side face of a rigid region's block where it meets an RFT region (terrain.Course.wall): the distance
 * of p inside it, its outward normal and the RFT region beyond it; false in a non-rigid region or with no such
 * neighbour. */
bool wall_at(const ModelInternal &s, const Vector3 &p, double &distance, Vector3 &normal, int &beyond) {
    int i = 0;
    for (int k = 1; k < s.n_regions; k++) {
        if (p[0] >= s.region_start[k]) i = k;
    }
    if (s.region_law[i] != LAW_RIGID) return false;
    bool found = false;
    if (i > 0 && s.region_law[i - 1] == LAW_RFT) {
        distance = p[0] - s.region_start[i];
        normal = Vector3(-1.0, 0.0, 0.0);
        beyond = i - 1;
        found = true;
    }
    if (i + 1 < s.n_regions && s.region_law[i + 1] == LAW_RFT) {
        const double right = s.region_start[i + 1] - p[0];
        if (!found || right < distance) {
            distance = right;
            normal = Vector3(1.0, 0.0, 0.0);
            beyond = i + 1;
        }
        found = true;
    }
    return found;
}

/* Where RFT acts on p (terrain.Course.granular_surface): the sand's normal and p's depth below it (0 if not in
 * sand); inside a floor block's wall layer, the sand beyond the face. */
double granular_depth(const ModelInternal &s, const Vector3 &p, Vector3 &up) {
    const Surface surface = surface_at(s, p[0]);
    const double height = height_above(surface, p);
    up = surface.normal;
    if (surface.law == LAW_RFT) return std::fmax(0.0, -height);
    double distance;
    Vector3 normal;
    int beyond;
    if (height >= 0.0 || !wall_at(s, p, distance, normal, beyond) || distance >= -height) return 0.0;
    up = Vector3(s.region_normal[beyond][0], s.region_normal[beyond][1], s.region_normal[beyond][2]);
    return std::fmax(0.0, s.region_offset[beyond] - up.dot(p));
}

/* Whether any region of the course is RFT sand (then the plates are computed). */
bool has_sand(const ModelInternal &s) {
    for (int i = 0; i < s.n_regions; i++) {
        if (s.region_law[i] == LAW_RFT) return true;
    }
    return false;
}

}  // namespace
