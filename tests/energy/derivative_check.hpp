// Shared by the energy-term derivative tests: random poses (at w = 0 or at random w) and the
// central finite-difference check of a term's gradient (from its value) and exact Hessian (from
// its gradient) over the six DOFs (δx, w) of each body it touches.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdint>
#include <random>
#include <string>

#include "tumble/energy/term_derivatives.hpp"
#include "tumble/so3.hpp"

namespace tumble::testing {

// The generator of the running test, seeded from its full name (FNV-1a): each test draws the
// same cases whatever ran before it (--gtest_filter, shuffling, other files).
inline std::mt19937& rng() {
  static std::mt19937 generator;
  static std::string seeded_for = "(none)";
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name =
      info != nullptr ? std::string(info->test_suite_name()) + "." + info->name() : "";
  if (name != seeded_for) {
    std::uint32_t hash = 2166136261u;
    for (const char c : name) hash = (hash ^ static_cast<unsigned char>(c)) * 16777619u;
    generator.seed(hash);
    seeded_for = name;
  }
  return generator;
}

inline double uniform(double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng());
}
inline Eigen::Vector3d random_vector(double scale) {
  return Eigen::Vector3d(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)) * scale;
}
inline Eigen::Matrix3d random_rotation() {
  return so3::exp(random_vector(2.0));
}

inline Poses random_poses(int count, bool at_identity) {
  Poses poses(static_cast<size_t>(count));
  for (BodyPose& pose : poses) {
    pose.x = random_vector(1.0);
    pose.R0 = random_rotation();
    pose.omega = at_identity ? Eigen::Vector3d::Zero() : random_vector(1.2);
  }
  return poses;
}

inline void perturb(Poses& poses, int body, int dof, double delta) {
  BodyPose& pose = poses[static_cast<size_t>(body)];
  if (dof < 3)
    pose.x[dof] += delta;
  else
    pose.omega[dof - 3] += delta;
}

// Checks gradient and exact Hessian of `term` against central differences of value / gradient,
// Richardson-extrapolated from steps h and h/2 ((4 D(h/2) - D(h)) / 3: truncation O(h⁴), so the
// comparison is limited by rounding, ~eps |E| / h, not by the step). Returns the largest error
// relative to the gradient's and the Hessian's scales. The default tolerance is about 6 times
// the largest measured over every energy term's test (1.6e-10, the inertia term).
template <class Term>
double check_derivatives(const Term& term, const Poses& poses, double tolerance = 1e-9) {
  const TermDerivatives d = term.derivatives(poses, HessianKind::exact);
  const double h = 1e-5;
  double scale = 1.0;
  for (int s = 0; s < 2; ++s) {
    if (d.bodies[static_cast<size_t>(s)] == kWorld) continue;
    scale = std::max(scale, d.gradient.segment<6>(6 * s).cwiseAbs().maxCoeff());
  }
  double hessian_scale = std::max(1.0, d.hessian.cwiseAbs().maxCoeff());
  EXPECT_LT((d.hessian - d.hessian.transpose()).cwiseAbs().maxCoeff(), 1e-12 * hessian_scale);
  double worst = 0.0;
  for (int s = 0; s < 2; ++s) {
    const int body = d.bodies[static_cast<size_t>(s)];
    if (body == kWorld) continue;
    for (int k = 0; k < 6; ++k) {
      auto differences = [&](double step, double& value_slope,
                             Eigen::Matrix<double, 12, 1>& gradient_slope) {
        Poses plus = poses, minus = poses;
        perturb(plus, body, k, step);
        perturb(minus, body, k, -step);
        value_slope = (term.value(plus) - term.value(minus)) / (2 * step);
        gradient_slope = (term.derivatives(plus, HessianKind::exact).gradient -
                          term.derivatives(minus, HessianKind::exact).gradient) /
                         (2 * step);
      };
      double coarse = 0.0, fine = 0.0;
      Eigen::Matrix<double, 12, 1> coarse_column, fine_column;
      differences(h, coarse, coarse_column);
      differences(0.5 * h, fine, fine_column);
      const double fd_gradient = (4.0 * fine - coarse) / 3.0;
      const Eigen::Matrix<double, 12, 1> fd_column = (4.0 * fine_column - coarse_column) / 3.0;
      EXPECT_NEAR(d.gradient[6 * s + k], fd_gradient, tolerance * scale)
          << "gradient slot " << s << " dof " << k;
      worst = std::max(worst, std::abs(d.gradient[6 * s + k] - fd_gradient) / scale);
      for (int r = 0; r < 12; ++r) {
        if (d.bodies[static_cast<size_t>(r / 6)] == kWorld) continue;
        EXPECT_NEAR(d.hessian(r, 6 * s + k), fd_column[r], tolerance * hessian_scale)
            << "hessian row " << r << " column " << 6 * s + k;
        worst = std::max(worst, std::abs(d.hessian(r, 6 * s + k) - fd_column[r]) / hessian_scale);
      }
    }
  }
  // The projected Hessian Newton falls back to is PSD.
  const Eigen::Matrix<double, 12, 12> projected =
      term.derivatives(poses, HessianKind::projected).hessian;
  using Solver = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>>;
  EXPECT_GT(Solver(projected).eigenvalues().minCoeff(),
            -1e-9 * std::max(1.0, projected.cwiseAbs().maxCoeff()));
  return worst;
}

}  // namespace tumble::testing
