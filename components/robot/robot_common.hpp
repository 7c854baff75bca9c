/* Shared by the robot FMU's parts: Eigen types of the model's sizes, the layout of q and v, and the
 * Pinocchio context of an instance.
 *
 * Part of model.cpp's one translation unit: its definitions are in the unnamed namespace (internal to the FMU's
 * library), and model.cpp includes every part in this order. */
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/math.hpp>

#include "fmi3_shell.h"
#include "urdf_model.hpp"

namespace {

using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;
using VectorV = Eigen::Matrix<double, ROBOT_NV, 1>;
using MatrixV = Eigen::Matrix<double, ROBOT_NV, ROBOT_NV>;
/* A contact point's translational Jacobian on the only columns that can be non-zero: the base (6)
 * and one leg's three joints (a body corner's leg columns are zero). */
constexpr int CONTACT_COLUMNS = 9;
/* The floating base's share of q (position 3 + quaternion x, y, z, w) and of v (linear + angular):
 * joint j is q[BASE_NQ + j], v[BASE_NV + j]. */
constexpr int BASE_NQ = 7;
constexpr int BASE_NV = 6;
constexpr int QUATERNION_X = 3, QUATERNION_W = 6;
using CompactJacobian = Eigen::Matrix<double, 3, CONTACT_COLUMNS>;

struct Context {
    pinocchio::Model model;
    std::unique_ptr<pinocchio::Data> data;
    std::vector<pinocchio::FrameIndex> contact_frames;
    pinocchio::FrameIndex tibia_frames[N_LEGS];
    pinocchio::JointIndex knee_joints[N_LEGS], ankle_joints[N_LEGS];
};

Context *context(Instance *inst) { return static_cast<Context *>(inst->model_context); }

/* Checks the model against the layout the variables assume (robot_layout.h). */
std::string check_layout(const Context &ctx) {
    const pinocchio::Model &m = ctx.model;
    if (m.nq != ROBOT_NQ || m.nv != ROBOT_NV) {
        return "the URDF gives nq = " + std::to_string(m.nq) + ", nv = " + std::to_string(m.nv) + "; expected " +
               std::to_string(ROBOT_NQ) + ", " + std::to_string(ROBOT_NV);
    }
    for (int j = 0; j < N_JOINTS; j++) {
        if (m.names[j + 2] != JOINT_NAMES[j]) {
            return "joint " + std::to_string(j) + " is '" + m.names[j + 2] + "', expected '" + JOINT_NAMES[j] + "'";
        }
    }
    return "";
}

}  // namespace
