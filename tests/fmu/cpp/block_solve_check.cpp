// Reads cases (a: 24 x 24 row-major, then b: 24) from stdin; prints, per case, the largest difference of the
// block solve from Eigen's dense PartialPivLU solve relative to the largest |x|, and the block solve's residual
// relative to |b|.
#include <cstdio>
#include <iostream>

#include "block_solve.hpp"

int main() {
    using block_solve::Matrix;
    using block_solve::N;
    using block_solve::Vector;
    Matrix a;
    Vector b;
    while (true) {
        for (int i = 0; i < N * N; i++) {
            if (!(std::cin >> a(i / N, i % N))) return 0;
        }
        for (int i = 0; i < N; i++) std::cin >> b[i];
        const Vector dense = a.partialPivLu().solve(b);
        const Vector blocks = block_solve::solve(a, b);
        const double difference = (blocks - dense).cwiseAbs().maxCoeff() / dense.cwiseAbs().maxCoeff();
        const double residual = (a * blocks - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
        std::printf("%.3e %.3e %.3e\n", difference, residual, block_solve::off_structure(a));
    }
}
