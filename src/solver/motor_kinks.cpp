#include "solver/motor_kinks.hpp"

#include <algorithm>
#include <cmath>

namespace tumble {

namespace {

// Coordinate descent on the box-constrained dual stops when a sweep changes no effort by more
// than this fraction of the largest bound, or after kMotorDualSweeps sweeps (an inexact f still
// gives a descent direction; the line search sees the true energy).
constexpr double kMotorDualTolerance = 1e-12;
constexpr int kMotorDualSweeps = 200;

}  // namespace

bool motor_prox_step(const std::vector<JointMotorTerm>& motors, const Poses& poses,
                     const NewtonSystem& system, CholmodSolver& solver, Eigen::VectorXd& d) {
  const Eigen::Index n = d.size();
  std::vector<Eigen::VectorXd> columns;
  std::vector<double> slips, bounds;
  for (const JointMotorTerm& motor : motors) {
    const double bound = motor.effort_bound();
    if (!(bound > 0.0)) continue;
    const JointScalar q = motor.coordinate.evaluate(poses, motor.data.reference);
    const double y = motor.target_slip(q.value);
    if (std::abs(y) < motor.data.slip) continue;  // within the zone: the exact Hessian
    Eigen::VectorXd a = Eigen::VectorXd::Zero(n);
    const int sides[2] = {motor.coordinate.a.body, motor.coordinate.b.body};
    for (int side = 0; side < 2; ++side) {
      const int block = system.dof_block(sides[side]);
      if (block >= 0) a.segment<6>(6 * block) += q.gradient.segment<6>(6 * side);
    }
    if (a.isZero(0.0)) continue;
    columns.push_back(std::move(a));
    slips.push_back(y);
    bounds.push_back(bound);
  }
  if (columns.empty()) return false;
  const auto k = static_cast<Eigen::Index>(columns.size());
  Eigen::MatrixXd A(n, k), Y(n, k);
  for (Eigen::Index i = 0; i < k; ++i) {
    A.col(i) = columns[static_cast<size_t>(i)];
    Y.col(i) = solver.solve(A.col(i));
  }
  const Eigen::MatrixXd W = A.transpose() * Y;
  Eigen::VectorXd saturated(k), f(k), b(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    const auto s = static_cast<size_t>(i);
    saturated[i] = std::copysign(bounds[s], slips[s]);
    b[i] = slips[s];
  }
  b += A.transpose() * d + W * saturated;
  f = saturated;
  const double largest = *std::max_element(bounds.begin(), bounds.end());
  for (int sweep = 0; sweep < kMotorDualSweeps; ++sweep) {
    double change = 0.0;
    for (Eigen::Index i = 0; i < k; ++i) {
      if (!(W(i, i) > 0.0)) continue;
      const double bound = bounds[static_cast<size_t>(i)];
      const double next = std::clamp(f[i] + (b[i] - W.row(i).dot(f)) / W(i, i), -bound, bound);
      change = std::max(change, std::abs(next - f[i]));
      f[i] = next;
    }
    if (change <= kMotorDualTolerance * largest) break;
  }
  const Eigen::VectorXd step = d + Y * (saturated - f);
  if (!step.allFinite()) return false;
  d = step;
  return true;
}

}  // namespace tumble
