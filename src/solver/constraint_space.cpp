#include "solver/constraint_space.hpp"

#include <algorithm>
#include <cmath>

namespace tumble {

namespace {

// v = Jᵀ p in the system's DOF layout.
Eigen::VectorXd transpose_product(const std::vector<ConstraintRow>& rows,
                                  const NewtonSystem& system, const Eigen::VectorXd& p) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(6 * system.blocks());
  for (size_t r = 0; r < rows.size(); ++r)
    for (int side = 0; side < 2; ++side) {
      const int block = system.dof_block(rows[r].bodies[static_cast<size_t>(side)]);
      if (block >= 0)
        v.segment<6>(6 * block) +=
            p[static_cast<Eigen::Index>(r)] * rows[r].gradient.segment<6>(6 * side);
    }
  return v;
}

// (J z)_r.
Eigen::VectorXd product(const std::vector<ConstraintRow>& rows, const NewtonSystem& system,
                        const Eigen::VectorXd& z) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(rows.size()));
  for (size_t r = 0; r < rows.size(); ++r)
    for (int side = 0; side < 2; ++side) {
      const int block = system.dof_block(rows[r].bodies[static_cast<size_t>(side)]);
      if (block >= 0)
        out[static_cast<Eigen::Index>(r)] +=
            rows[r].gradient.segment<6>(6 * side).dot(z.segment<6>(6 * block));
    }
  return out;
}

}  // namespace

ConstraintSpaceResult solve_constraint_space(const std::vector<ConstraintRow>& rows,
                                             const NewtonSystem& system, CholmodSolver& solver,
                                             const ConstraintSpaceSettings& settings) {
  const auto n = static_cast<Eigen::Index>(rows.size());
  ConstraintSpaceResult result;
  result.step = Eigen::VectorXd::Zero(n);
  if (n == 0 || system.blocks() == 0) {
    result.ok = true;
    return result;
  }
  Eigen::VectorXd residual(n), stiffness(n), inverse_scale(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    residual[r] = rows[static_cast<size_t>(r)].residual;
    stiffness[r] = rows[static_cast<size_t>(r)].stiffness;
    inverse_scale[r] = 1.0 / rows[static_cast<size_t>(r)].scale;
  }
  auto error = [&](const Eigen::VectorXd& v) {
    return v.cwiseProduct(inverse_scale).lpNorm<Eigen::Infinity>();
  };
  const double target = std::max(settings.relative * error(residual), settings.absolute);
  // Preconditioned conjugate gradients (Saad, Iterative Methods, Alg. 9.1) with M⁻¹ = diag(k).
  Eigen::VectorXd z = stiffness.cwiseProduct(residual);
  Eigen::VectorXd p = z;
  double rz = residual.dot(z);
  while (error(residual) > target) {
    if (result.iterations == settings.max_iterations) break;
    ++result.iterations;
    const Eigen::VectorXd Ap =
        product(rows, system, solver.solve(transpose_product(rows, system, p)));
    const double curvature = p.dot(Ap);
    if (!(curvature > 0.0) || !std::isfinite(curvature)) return result;
    const double alpha = rz / curvature;
    result.step += alpha * p;
    residual -= alpha * Ap;
    z = stiffness.cwiseProduct(residual);
    const double rz_next = residual.dot(z);
    p = z + (rz_next / rz) * p;
    rz = rz_next;
  }
  result.ok = result.step.allFinite();
  return result;
}

}  // namespace tumble
