/* The AX-12A servo law (servo.py).
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include "robot_common.hpp"

namespace {

/* ------------------------------------------------------------------ servo and contact laws */

struct Servo {
    double torque, stiffness, damping;
};

Servo servo(const ModelVariables &v, double error, double speed) {
    const double drive = v.kp * error - v.kd * speed;
    const double limit = v.stall_torque;
    const double back_emf = v.stall_torque / v.no_load_speed;
    const bool saturated = std::fabs(drive) >= limit;
    const double clipped = drive > limit ? limit : (drive < -limit ? -limit : drive);
    return {clipped - back_emf * speed, saturated ? 0.0 : v.kp, (saturated ? 0.0 : v.kd) + back_emf};
}

}  // namespace
