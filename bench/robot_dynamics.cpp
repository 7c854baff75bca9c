/* Bare Pinocchio costs on the hexapod, in C++ with the robot FMU's flags: the baseline of bench/robot.py.
 * Usage: robot_dynamics URDF ITERATIONS; prints one JSON object of microseconds per call. */
#include <chrono>
#include <cstdio>
#include <algorithm>
#include <cstdlib>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include "urdf_model.hpp"

template <typename F> double microseconds_per_call(long n, F &&f) {
    const auto start = std::chrono::steady_clock::now();
    for (long i = 0; i < n; i++) f();
    const std::chrono::duration<double, std::micro> elapsed = std::chrono::steady_clock::now() - start;
    return elapsed.count() / (double)n;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s URDF ITERATIONS\n", argv[0]);
        return 2;
    }
    pinocchio::Model model;
    const std::string error = urdf_model::UrdfBuilder(model).build(argv[1]);
    if (!error.empty()) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return 1;
    }
    pinocchio::Data data(model);
    const long n = std::atol(argv[2]);
    const Eigen::VectorXd q = pinocchio::neutral(model);
    const Eigen::VectorXd v = Eigen::VectorXd::Constant(model.nv, 0.1), tau = Eigen::VectorXd::Constant(model.nv, 0.2);
    std::vector<pinocchio::FrameIndex> feet;
    for (int leg = 1; leg <= 6; leg++) feet.push_back(model.getFrameId("leg" + std::to_string(leg) + "_foot"));
    Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(6, model.nv);
    volatile double sink = 0.0;
    const double aba = microseconds_per_call(n, [&] {
        sink = pinocchio::aba(model, data, q, v, tau, pinocchio::Convention::WORLD)[0];
    });
    const double crba = microseconds_per_call(n, [&] {
        pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
        data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
        sink = data.M.llt().solve(tau)[0];
    });
    /* what the FMU's linearly implicit step needs of Pinocchio: M(q) by CRBA (the FMU solves its own block
     * structure, so no factorisation here) */
    const double crba_only = microseconds_per_call(n, [&] {
        pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
        sink = data.M(0, 0);
    });
    const double rnea = microseconds_per_call(n, [&] { sink = pinocchio::nonLinearEffects(model, data, q, v)[0]; });
    const double kinematics = microseconds_per_call(n, [&] {
        pinocchio::computeJointJacobians(model, data, q);
        pinocchio::updateFramePlacements(model, data);
        for (auto frame : feet) {
            jacobian.setZero();
            pinocchio::getFrameJacobian(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
            sink = jacobian(0, 0);
        }
    });
    /* The physical limit of this design: one explicit step's dynamics, ABA plus penalty contact at the
     * six feet (kinematics, Jacobians, spring-damper normal force, viscous friction, J^T f). */
    Eigen::VectorXd q_stand = q;
    q_stand[2] = 0.11;
    for (int leg = 0; leg < 6; leg++) { q_stand[7 + 3 * leg + 1] = 0.3; q_stand[7 + 3 * leg + 2] = -1.8; }
    Eigen::VectorXd generalized(model.nv);
    /* computeJointJacobians runs the forward kinematics itself; ABA in the WORLD convention, the faster
     * one for this tree (as the FMU's CRBA). */
    const double aba_contact = microseconds_per_call(n, [&] {
        pinocchio::computeJointJacobians(model, data, q_stand);
        generalized = tau;
        for (auto frame : feet) {
            const Eigen::Vector3d p = pinocchio::updateFramePlacement(model, data, frame).translation();
            if (p[2] >= 0.0) continue;
            jacobian.setZero();
            pinocchio::getFrameJacobian(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
            const Eigen::Vector3d pdot = jacobian.topRows<3>() * v;
            Eigen::Vector3d f(-20.0 * pdot[0], -20.0 * pdot[1], std::max(0.0, -2e4 * p[2] - 20.0 * pdot[2]));
            generalized.noalias() += jacobian.topRows<3>().transpose() * f;
        }
        sink = pinocchio::aba(model, data, q_stand, v, generalized, pinocchio::Convention::WORLD)[0];
    });
    std::printf("{\"aba_us\": %.4f, \"aba_contact_us\": %.4f, \"crba_cholesky_us\": %.4f, \"crba_us\": %.4f, "
                "\"nonlinear_effects_us\": %.4f, \"jacobians_6_feet_us\": %.4f}\n", aba, aba_contact, crba, crba_only,
                rnea, kinematics);
    return 0;
}
