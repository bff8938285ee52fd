// The SO(3) kernel against exact reference values (tests/data/so3_exp_derivatives.json: 27 cases,
// |w| from 0 to ~2 pi, |v| <= 2, exact to ~1e-25), central finite differences, the symmetries and
// the identities between the vector and matrix forms, the Sec. 4 identity forms, and exp/log.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "tumble/so3.hpp"

namespace {

namespace so3 = tumble::so3;
using so3::Mat3;
using so3::Mat3Array;
using so3::Mat3Grid;
using so3::Vec3;

constexpr double kPi = std::numbers::pi;

const nlohmann::json& reference_cases() {
  static const nlohmann::json cases = [] {
    std::ifstream in(std::string(TUMBLE_TEST_DATA_DIR) + "/so3_exp_derivatives.json");
    return nlohmann::json::parse(in).at("cases");
  }();
  return cases;
}

Vec3 vec3(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  return Vec3(normal(rng), normal(rng), normal(rng)).normalized();
}

Vec3 random_vector(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  return {uniform(rng), uniform(rng), uniform(rng)};
}

// Uniformly distributed rotation, from a normalized 4D Gaussian quaternion.
Mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  const Eigen::Vector4d q(normal(rng), normal(rng), normal(rng), normal(rng));
  return Eigen::Quaterniond(q.normalized()).toRotationMatrix();
}

// Random w with |w| log-uniform in [lo, hi].
Vec3 random_omega(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> exponent(std::log(lo), std::log(hi));
  return std::exp(exponent(rng)) * random_unit(rng);
}

// Worst absolute error of each quantity over the reference cases.
struct ErrorLog {
  double worst = 0;
  std::string where;
  void check(double computed, double exact, const std::string& at) {
    const double error = std::abs(computed - exact);
    if (error > worst) {
      worst = error;
      where = at;
    }
  }
};

// Every reference value is exact to ~1e-25; all cases have |v| <= 2, so every entry must be
// within 2e-15 absolute.
constexpr double kReferenceTolerance = 2e-15;

TEST(So3Reference, AllCasesAllQuantities) {
  const auto& cases = reference_cases();
  ASSERT_EQ(cases.size(), 27u);
  ErrorLog r_log, rotated_log, gradient_log, hessian_log, r_gradient_log, r_hessian_log;
  for (std::size_t n = 0; n < cases.size(); ++n) {
    const auto& c = cases[n];
    const Vec3 w = vec3(c.at("omega"));
    const Vec3 v = vec3(c.at("v"));
    ASSERT_LE(v.norm(), 2.0);
    const std::string at = "case " + std::to_string(n) +
                           " (|w| = " + std::to_string(c.at("theta").get<double>()) + ")";
    const Mat3 r = so3::exp(w);
    const Vec3 rotated = so3::rotate(w, v);
    const Mat3 gradient = so3::rotate_gradient(w, v);
    const Mat3Array hessian = so3::rotate_hessian(w, v);
    const Mat3Array r_gradient = so3::exp_gradient(w);
    const Mat3Grid r_hessian = so3::exp_hessian(w);
    for (int a = 0; a < 3; ++a) {
      rotated_log.check(rotated[a], c["rotated"][a].get<double>(), at);
      for (int b = 0; b < 3; ++b) {
        r_log.check(r(a, b), c["R"][a][b].get<double>(), at);
        gradient_log.check(gradient(a, b), c["rotated_gradient"][a][b].get<double>(), at);
        for (int j = 0; j < 3; ++j) {
          hessian_log.check(hessian[a](b, j), c["rotated_hessian"][a][b][j].get<double>(), at);
          r_gradient_log.check(r_gradient[j](a, b), c["R_gradient"][a][b][j].get<double>(), at);
          for (int k = 0; k < 3; ++k) {
            r_hessian_log.check(r_hessian[j][k](a, b), c["R_hessian"][a][b][j][k].get<double>(),
                                at);
          }
        }
      }
    }
  }
  const std::vector<std::pair<const char*, const ErrorLog*>> logs = {
      {"R", &r_log},
      {"rotated", &rotated_log},
      {"rotated_gradient", &gradient_log},
      {"rotated_hessian", &hessian_log},
      {"R_gradient", &r_gradient_log},
      {"R_hessian", &r_hessian_log}};
  for (const auto& [name, log] : logs) {
    std::printf("[ So3 ] %-16s worst absolute error %.3g at %s\n", name, log->worst,
                log->where.c_str());
    EXPECT_LE(log->worst, kReferenceTolerance) << name << " at " << log->where;
  }
}

// Central differences with step h: truncation ~h^2 |f'''| / 6 ~ 1e-11, rounding ~eps / h ~ 1e-11.
constexpr double kStep = 1e-5;
constexpr double kFdTolerance = 1e-7;

template <class F>
auto central_difference(const F& f, const Vec3& w, int j) {
  const Vec3 step = kStep * Vec3::Unit(j);
  return ((f(w + step) - f(w - step)) / (2 * kStep)).eval();
}

class So3FiniteDifference : public ::testing::Test {
 protected:
  // |w| log-uniform in [1e-9, 3]: every series branch, every switch and the closed forms.
  static std::vector<std::pair<Vec3, Vec3>> samples() {
    std::mt19937_64 rng(20181105);
    std::vector<std::pair<Vec3, Vec3>> out;
    for (int n = 0; n < 200; ++n) {
      out.emplace_back(random_omega(rng, 1e-9, 3.0), random_vector(rng));
    }
    return out;
  }

  void expect_close(double computed, double approximation, const Vec3& w) {
    const double error = std::abs(computed - approximation) / (1.0 + std::abs(computed));
    worst_ = std::max(worst_, error);
    EXPECT_LE(error, kFdTolerance) << "|w| = " << w.norm();
  }

  void TearDown() override {
    std::printf("[ So3 ] worst |analytic - central difference| / (1 + |analytic|): %.3g\n", worst_);
  }

 private:
  double worst_ = 0;
};

TEST_F(So3FiniteDifference, RotateGradient) {
  for (const auto& [w, v] : samples()) {
    const Mat3 g = so3::rotate_gradient(w, v);
    for (int j = 0; j < 3; ++j) {
      const Vec3 fd = central_difference([&](const Vec3& x) { return so3::rotate(x, v); }, w, j);
      for (int a = 0; a < 3; ++a) expect_close(g(a, j), fd[a], w);
    }
  }
}

TEST_F(So3FiniteDifference, RotateHessian) {
  for (const auto& [w, v] : samples()) {
    const Mat3Array h = so3::rotate_hessian(w, v);
    for (int k = 0; k < 3; ++k) {
      const Mat3 fd =
          central_difference([&](const Vec3& x) { return so3::rotate_gradient(x, v); }, w, k);
      for (int a = 0; a < 3; ++a) {
        for (int j = 0; j < 3; ++j) {
          expect_close(h[a](j, k), fd(a, j), w);
        }
      }
    }
  }
}

TEST_F(So3FiniteDifference, ExpGradient) {
  for (const auto& [w, v] : samples()) {
    const Mat3Array g = so3::exp_gradient(w);
    for (int j = 0; j < 3; ++j) {
      const Mat3 fd = central_difference([](const Vec3& x) { return so3::exp(x); }, w, j);
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) expect_close(g[j](a, b), fd(a, b), w);
      }
    }
  }
}

TEST_F(So3FiniteDifference, ExpHessian) {
  for (const auto& [w, v] : samples()) {
    const Mat3Grid h = so3::exp_hessian(w);
    for (int k = 0; k < 3; ++k) {
      const Vec3 step = kStep * Vec3::Unit(k);
      const Mat3Array plus = so3::exp_gradient(w + step);
      const Mat3Array minus = so3::exp_gradient(w - step);
      for (int j = 0; j < 3; ++j) {
        const Mat3 fd = (plus[j] - minus[j]) / (2 * kStep);
        for (int a = 0; a < 3; ++a) {
          for (int b = 0; b < 3; ++b) {
            expect_close(h[j][k](a, b), fd(a, b), w);
          }
        }
      }
    }
  }
}

// The samples for the structural tests: the finite-difference range and beyond, up to 2 pi.
std::vector<std::pair<Vec3, Vec3>> wide_samples() {
  std::mt19937_64 rng(7);
  std::vector<std::pair<Vec3, Vec3>> out = {{Vec3::Zero(), Vec3(0.3, -1.2, 0.7)}};
  for (int n = 0; n < 300; ++n) {
    out.emplace_back(random_omega(rng, 1e-9, 2 * kPi), random_vector(rng));
  }
  return out;
}

TEST(So3Symmetry, HessiansSymmetricInDifferentiationIndices) {
  for (const auto& [w, v] : wide_samples()) {
    const Mat3Array h = so3::rotate_hessian(w, v);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(h[a], h[a].transpose()) << "a = " << a;
    const Mat3Grid hr = so3::exp_hessian(w);
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(hr[j][k], hr[k][j]) << j << ", " << k;
    }
  }
}

// dR/dw_j v = column j of d(Rv)/dw, and d^2R/dw_j dw_k v = (d^2(Rv)_a/dw_j dw_k)_a: the Sec. 5
// formulas and the Sec. 2 formulas are independent derivations of the same tensors. Both sides
// carry rounding errors of a few ulps of the largest term, ~|v| max(1, |w|^2) for the Hessians.
TEST(So3Consistency, MatrixFormsTimesVectorEqualVectorForms) {
  double worst = 0;
  for (const auto& [w, v] : wide_samples()) {
    const Mat3 g = so3::rotate_gradient(w, v);
    const Mat3Array h = so3::rotate_hessian(w, v);
    const Mat3Array gr = so3::exp_gradient(w);
    const Mat3Grid hr = so3::exp_hessian(w);
    const double scale = v.lpNorm<Eigen::Infinity>() * std::max(1.0, w.squaredNorm());
    const auto check = [&](const Vec3& difference) {
      const double relative = difference.lpNorm<Eigen::Infinity>() / scale;
      worst = std::max(worst, relative);
      EXPECT_LE(relative, 2e-15) << "|w| = " << w.norm();
    };
    check(so3::exp(w) * v - so3::rotate(w, v));
    for (int j = 0; j < 3; ++j) {
      check(gr[j] * v - g.col(j));
      for (int k = 0; k < 3; ++k) check(hr[j][k] * v - Vec3(h[0](j, k), h[1](j, k), h[2](j, k)));
    }
  }
  std::printf("[ So3 ] matrix forms * v - vector forms: worst %.3g |v| max(1, |w|^2)\n", worst);
}

TEST(So3Identity, IdentityFormsEqualGeneralFormsAtZero) {
  const Vec3 zero = Vec3::Zero();
  const Vec3 v(0.3, -1.2, 0.7);
  EXPECT_EQ(so3::exp(zero), Mat3::Identity());
  EXPECT_EQ(so3::rotate(zero, v), v);
  EXPECT_EQ(so3::rotate_gradient_at_identity(v), so3::rotate_gradient(zero, v));
  const Mat3Array h0 = so3::rotate_hessian_at_identity(v);
  const Mat3Array h = so3::rotate_hessian(zero, v);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(h0[a], h[a]) << "a = " << a;
  const Mat3Array g0 = so3::exp_gradient_at_identity();
  const Mat3Array g = so3::exp_gradient(zero);
  const Mat3Grid hr0 = so3::exp_hessian_at_identity();
  const Mat3Grid hr = so3::exp_hessian(zero);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(g0[j], g[j]) << "j = " << j;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(hr0[j][k], hr[j][k]) << j << ", " << k;
  }
}

// The Sec. 4 forms written out independently: -[v]x, -(v ⊗ I) + 1/2 e^i ⊗ (e^i ⊗ v + v ⊗ e^i),
// [e_j]x, and d^2R/dw_j dw_k = 1/2 (e_j ⊗ e_k + e_k ⊗ e_j) - δ_jk I.
TEST(So3Identity, IdentityFormsHaveTheNoteValues) {
  const Vec3 v(0.3, -1.2, 0.7);
  Mat3 vx;
  vx << 0, -0.7, -1.2, 0.7, 0, -0.3, 1.2, 0.3, 0;
  EXPECT_EQ(so3::rotate_gradient_at_identity(v), -vx);
  const Mat3Array h = so3::rotate_hessian_at_identity(v);
  const Mat3Array g = so3::exp_gradient_at_identity();
  const Mat3Grid hr = so3::exp_hessian_at_identity();
  for (int a = 0; a < 3; ++a) {
    for (int j = 0; j < 3; ++j) {
      const Vec3 e_j = Vec3::Unit(j);
      EXPECT_EQ(g[j] * v, e_j.cross(v));
      for (int k = 0; k < 3; ++k) {
        const double expected = -v[a] * (j == k) + 0.5 * ((a == j) * v[k] + v[j] * (a == k));
        EXPECT_EQ(h[a](j, k), expected);
        for (int b = 0; b < 3; ++b) {
          const double expected_r = 0.5 * ((a == j) * (b == k) + (a == k) * (b == j)) -
                                    static_cast<double>((a == b) && (j == k));
          EXPECT_EQ(hr[j][k](a, b), expected_r);
        }
      }
    }
  }
}

TEST(So3Exp, RotationMatricesAreOrthonormal) {
  for (const auto& [w, v] : wide_samples()) {
    const Mat3 r = so3::exp(w);
    EXPECT_LE((r.transpose() * r - Mat3::Identity()).lpNorm<Eigen::Infinity>(), 1e-15);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-15);
  }
}

TEST(So3Exp, CrossProductMatrix) {
  const Vec3 v(0.3, -1.2, 0.7);
  const Vec3 u(-2.0, 0.5, 1.5);
  EXPECT_EQ(so3::cross(v) * u, v.cross(u));
  EXPECT_EQ(so3::cross(v).transpose(), -so3::cross(v));
}

TEST(So3Log, LogOfExpIsIdentityBelowPi) {
  std::mt19937_64 rng(11);
  double worst = 0;
  for (int n = 0; n < 2000; ++n) {
    const Vec3 w = random_omega(rng, 1e-12, kPi - 1e-6);
    worst = std::max(worst, (so3::log(so3::exp(w)) - w).norm());
    ASSERT_LE((so3::log(so3::exp(w)) - w).norm(), 2e-15 * std::max(1.0, w.norm())) << w.transpose();
  }
  for (const double t : {0.0, 1e-300, 1e-20, 1e-9, 0.5 * kPi, kPi - 1e-3}) {
    const Vec3 w = t * Vec3(1, 2, -2) / 3.0;
    EXPECT_LE((so3::log(so3::exp(w)) - w).norm(), 2e-15 * std::max(1.0, t)) << t;
  }
  std::printf("[ So3 ] log(exp(w)) - w: worst |error| %.3g over 2000 w with |w| < pi\n", worst);
}

TEST(So3Log, ExpOfLogOfRandomRotations) {
  std::mt19937_64 rng(13);
  for (int n = 0; n < 2000; ++n) {
    const Mat3 r = random_rotation(rng);
    const Vec3 w = so3::log(r);
    EXPECT_LE(w.norm(), kPi + 1e-15);
    EXPECT_LE((so3::exp(w) - r).lpNorm<Eigen::Infinity>(), 2e-15);
  }
}

// Near pi the skew part of R vanishes; the axis must come from the symmetric part.
TEST(So3Log, ExpOfLogNearAndAtPi) {
  std::mt19937_64 rng(17);
  double worst = 0;
  for (int n = 0; n < 500; ++n) {
    const Vec3 axis = random_unit(rng);
    for (const double delta : {1e-9, 1e-10, 1e-12, 1e-15, 1e-16, 0.0, -1e-16, -1e-12, -1e-9}) {
      const Mat3 r = so3::exp((kPi - delta) * axis);
      const Vec3 w = so3::log(r);
      const double error = (so3::exp(w) - r).lpNorm<Eigen::Infinity>();
      worst = std::max(worst, error);
      EXPECT_LE(error, 2e-15) << "delta = " << delta;
      EXPECT_LE(w.norm(), kPi + 1e-15);
      if (delta >= 1e-12) {
        EXPECT_LE((w - (kPi - delta) * axis).norm(), 2e-15) << delta;
      }
    }
    // A rotation by exactly pi, built without exp: R = 2 n ⊗ n - I.
    const Mat3 r = 2.0 * axis * axis.transpose() - Mat3::Identity();
    const Vec3 w = so3::log(r);
    EXPECT_NEAR(w.norm(), kPi, 1e-15);
    EXPECT_LE((so3::exp(w) - r).lpNorm<Eigen::Infinity>(), 2e-15);
  }
  for (int i = 0; i < 3; ++i) {
    const Mat3 r = 2.0 * Vec3::Unit(i) * Vec3::Unit(i).transpose() - Mat3::Identity();
    EXPECT_LE((so3::exp(so3::log(r)) - r).lpNorm<Eigen::Infinity>(), 2e-15) << i;
  }
  std::printf("[ So3 ] exp(log(R)) - R near and at pi: worst max-norm error %.3g\n", worst);
}

}  // namespace
