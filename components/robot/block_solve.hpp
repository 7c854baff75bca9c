/* The sub-step's linear system solved by its block structure (an arrowhead matrix): the legs never couple
 * through the mass matrix (each is its own branch of the floating base), and a contact point couples the base
 * with one leg only, so
 *
 *     [ A_bb  A_b1  ...  A_b6 ] [x_b]   [f_b]
 *     [ A_1b  A_11           ] [x_1] = [f_1]
 *     [  ...        ...       ] [...]   [...]
 *     [ A_6b            A_66 ] [x_6]   [f_6]
 *
 * with 6 x 6 A_bb and 3 x 3 A_ii. Eliminating the legs leaves the base's 6 x 6 Schur complement
 * S = A_bb - sum_i A_bi A_ii^-1 A_ib: one 6 x 6 and six 3 x 3 factorizations instead of a dense 24 x 24 one.
 * Exact for the unsymmetric case too (a slipping contact's friction follows its normal force): a leg's 3 x 3 block
 * (its mass matrix plus servo and contact terms: well conditioned) is inverted in closed form, the Schur complement
 * factorized by LU with partial pivoting. Eigen only, so tests can compile it alone (tests/fmu/test_block_solve.py).
 */
#pragma once

#include <Eigen/Dense>

namespace block_solve {

constexpr int BASE = 6;      /* the floating base's velocity coordinates */
constexpr int LEGS = 6;
constexpr int LEG = 3;       /* joints per leg */
constexpr int N = BASE + LEGS * LEG;

using Matrix = Eigen::Matrix<double, N, N>;
using Vector = Eigen::Matrix<double, N, 1>;

/* x (N) solving a x = b for an arrowhead a (N x N; the leg-leg blocks off the diagonal are ignored: zero). */
inline Vector solve(const Matrix &a, const Vector &b) {
    Eigen::Matrix<double, BASE, BASE> schur = a.topLeftCorner<BASE, BASE>();
    Eigen::Matrix<double, BASE, 1> rhs = b.head<BASE>();
    Eigen::Matrix<double, LEG, BASE> coupling[LEGS];     /* A_ii^-1 A_ib */
    Eigen::Matrix<double, LEG, 1> own[LEGS];             /* A_ii^-1 f_i */
    for (int i = 0; i < LEGS; i++) {
        const int r = BASE + LEG * i;
        const Eigen::Matrix<double, LEG, LEG> inverse = a.block<LEG, LEG>(r, r).inverse();   /* cofactors */
        coupling[i] = inverse.lazyProduct(a.block<LEG, BASE>(r, 0));
        own[i] = inverse.lazyProduct(b.segment<LEG>(r));
        schur.noalias() -= a.block<BASE, LEG>(0, r).lazyProduct(coupling[i]);
        rhs.noalias() -= a.block<BASE, LEG>(0, r).lazyProduct(own[i]);
    }
    Vector x;
    x.head<BASE>() = schur.partialPivLu().solve(rhs);
    for (int i = 0; i < LEGS; i++) {
        x.segment<LEG>(BASE + LEG * i) = own[i] - coupling[i].lazyProduct(x.head<BASE>());
    }
    return x;
}

/* The largest magnitude of a's leg-leg blocks off the diagonal (zero for a matrix of the sub-step's structure). */
inline double off_structure(const Matrix &a) {
    double largest = 0.0;
    for (int i = 0; i < LEGS; i++) {
        for (int j = 0; j < LEGS; j++) {
            if (i != j) largest = std::fmax(largest, a.block<LEG, LEG>(BASE + LEG * i, BASE + LEG * j).cwiseAbs().maxCoeff());
        }
    }
    return largest;
}

}  // namespace block_solve
