"""The robot FMU's block solve (components/robot/block_solve.hpp) against a dense LU solve, on the sub-step's own
systems at random states: Pinocchio's mass matrix, the servos' terms, and contact blocks of the feet and body
corners, sticking (symmetric) and slipping (a friction that follows the normal force: unsymmetric)."""

from __future__ import annotations

import subprocess

import numpy as np
import pinocchio as pin
import pytest

from components.robot import fmu as robot_fmu
from components.robot.reference import load_model
from tests.helpers import ROOT

HERE = ROOT / "tests" / "fmu" / "cpp"
TOLERANCE = 1e-12          # the issue's: exact up to the order of floating-point operations
H_S = 1e-3


@pytest.fixture(scope="module")
def checker(tmp_path_factory):
    include = robot_fmu.cmeel_prefix() / "include"
    binary = tmp_path_factory.mktemp("block") / "block_solve_check"
    subprocess.run(["g++", "-O2", "-std=c++17", "-isystem", str(include / "eigen3"), "-I",
                    str(ROOT / "components" / "robot"), str(HERE / "block_solve_check.cpp"), "-o", str(binary)],
                   check=True, capture_output=True, text=True, timeout=300)
    return binary


def sub_step_system(rng: np.random.Generator, slipping: bool) -> tuple[np.ndarray, np.ndarray]:
    """A (24, 24) and b (24,) as the sub-step assembles them at a random state: M + servo terms, and contact
    blocks J^T (h C + h^2 K) J on the base's and one leg's columns."""
    model = load_model()
    data = model.createData()
    q = pin.randomConfiguration(model, -np.ones(model.nq) * 3, np.ones(model.nq) * 3)
    matrix = pin.crba(model, data, q)
    matrix = np.triu(matrix) + np.triu(matrix, 1).T
    joints = np.arange(6, 24)
    matrix[joints, joints] += H_S * rng.uniform(0, 0.05, 18) + H_S**2 * rng.uniform(1, 6, 18)
    force = rng.normal(size=24)
    for point in range(10):                       # six feet, four body corners (their leg columns are zero)
        leg = point if point < 6 else int(rng.integers(6))
        columns = np.r_[np.arange(6), 6 + 3 * leg + np.arange(3)]
        jacobian = rng.normal(scale=0.1, size=(3, 9))
        if point >= 6:
            jacobian[:, 6:] = 0.0
        stiffness = np.diag(rng.uniform(1e3, 2e4, 3))
        if slipping and rng.uniform() < 0.7:        # the friction's row follows the normal force
            stiffness[0, 2] = stiffness[1, 2] = 0.5 * stiffness[2, 2]
        damping = np.diag(rng.uniform(1, 20, 3))
        matrix[np.ix_(columns, columns)] += jacobian.T @ (H_S * damping + H_S**2 * stiffness) @ jacobian
    return matrix, force


@pytest.mark.parametrize("slipping", [False, True], ids=["sticking", "slipping"])
def test_the_block_solve_is_the_dense_solve(checker, slipping):
    rng = np.random.default_rng(7 if slipping else 3)
    cases = [sub_step_system(rng, slipping) for _ in range(50)]
    assert not slipping or any(not np.allclose(a, a.T) for a, _ in cases)      # the branch is exercised
    text = "\n".join(" ".join(f"{v:.17g}" for v in np.r_[a.ravel(), b]) for a, b in cases)
    result = subprocess.run([str(checker)], input=text, capture_output=True, text=True, check=True, timeout=60)
    rows = np.array([[float(x) for x in line.split()] for line in result.stdout.splitlines()])
    assert rows.shape == (50, 3) and np.all(rows[:, 2] == 0.0)                  # the arrowhead structure holds
    assert rows[:, 0].max() < TOLERANCE and rows[:, 1].max() < TOLERANCE, rows[:, :2].max(axis=0)


def test_the_check_sees_a_matrix_that_is_not_an_arrowhead(checker):
    """The comparison itself: coupling two legs breaks the block solve (so its agreement above is not vacuous)."""
    a, b = sub_step_system(np.random.default_rng(1), False)
    a[6:9, 9:12] += 0.5
    a[9:12, 6:9] += 0.5
    text = " ".join(f"{v:.17g}" for v in np.r_[a.ravel(), b])
    difference, _, off = (float(x) for x in subprocess.run([str(checker)], input=text, capture_output=True,
                                                           text=True, check=True).stdout.split())
    assert off == 0.5 and difference > 1e-3
