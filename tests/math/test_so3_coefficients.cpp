// The coefficient functions A..F against exact values (tests/data/so3_coefficients_reference.csv,
// computed with mpmath at 200 digits by tools/gen_so3_coefficients.py; 21 significant digits are
// read into long double, so the reference itself is exact to ~1e-19 here).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "tumble/so3_coefficients.hpp"

namespace {

using tumble::so3::Coefficients;

constexpr int kCount = 6;
constexpr std::array<char, kCount> kNames = {'A', 'B', 'C', 'D', 'E', 'F'};
const std::array<std::function<double(double)>, kCount> kFunctions = {
    tumble::so3::coefficient_a, tumble::so3::coefficient_b, tumble::so3::coefficient_c,
    tumble::so3::coefficient_d, tumble::so3::coefficient_e, tumble::so3::coefficient_f};

double member(const Coefficients& c, int i) {
  const std::array<double, kCount> all = {c.a, c.b, c.c, c.d, c.e, c.f};
  return all[static_cast<std::size_t>(i)];
}

struct Row {
  double t;
  std::array<long double, kCount> exact;
};

const std::vector<Row>& reference() {
  static const std::vector<Row> rows = [] {
    std::vector<Row> out;
    std::ifstream in(std::string(TUMBLE_TEST_DATA_DIR) + "/so3_coefficients_reference.csv");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#' || line[0] == 't') continue;
      std::istringstream fields(line);
      std::string field;
      std::getline(fields, field, ',');
      Row row{std::strtod(field.c_str(), nullptr), {}};
      for (auto& value : row.exact) {
        std::getline(fields, field, ',');
        value = std::strtold(field.c_str(), nullptr);
      }
      out.push_back(row);
    }
    return out;
  }();
  return rows;
}

// Roots of C and F in [0, 2 pi] (tools/gen_so3_coefficients.py). A (roots pi, 2 pi), B and D
// (root 2 pi) keep full relative accuracy at their roots: their closed forms are products and
// quotients of sin t, which the math library returns to the ulp at every double t, even next to a
// multiple of pi. C and F are differences of sizeable terms that cancel at their roots.
const std::array<std::vector<double>, kCount> kRoots = {
    std::vector<double>{}, {}, {4.4934094579090641753}, {}, {}, {5.7634591968945497914}};
// Within this distance of a root of C or F, relative error is not the measure: the closed form's
// rounding errors are ulps of the cancelling terms, and any error in t itself is amplified by
// the function's condition number |t X'/X| ~ 1/|t - root|. There the error is divided by the
// function's typical local magnitude instead: the largest |X| of the reference within 0.5 of the
// root (about 0.03 for C, 0.004 for F).
constexpr double kRootWindow = 0.1;
// Worst relative error per function over the sweep, in eps, at about 1.5 times the measured
// figures (A 0.83, B 2.03, C 2.39, D 1.86, E 2.70, F 5.30 eps; near the roots of C and F 0.34
// and 1.07 eps of the local magnitude). The figures are deterministic for a given libm, and
// what they guard is the placement of the switches: E's switch moved from 3.5 to 2.5 gives
// 4.94 eps, which a bound of 3-10 times the figure would let through.
constexpr std::array<double, kCount> kToleranceEps = {1.25, 3.0, 3.6, 2.8, 4.0, 8.0};
constexpr std::array<double, kCount> kRootToleranceEps = {0.0, 0.0, 0.6, 0.0, 0.0, 1.6};
// Two ulp-level errors of opposite sign make a difference of up to ~2 eps relative.
constexpr long double kJumpTolerance = 4.5e-16L;

// Branch switches (docs/so3.md): series below, closed form at and above. B and D also change
// their closed form where cos t changes sign, at 3 pi / 2.
// The series switches are the library's own (so3_coefficients.hpp): a moved switch is probed
// where it now is (and the reference sweep, dense around the measured switches, must have points
// there).
const std::array<std::vector<double>, kCount> kSwitches = {
    std::vector<double>{tumble::so3::kSwitchA},
    {tumble::so3::kSwitchB, 1.5 * std::numbers::pi},
    {tumble::so3::kSwitchC},
    {tumble::so3::kSwitchD, 1.5 * std::numbers::pi},
    {tumble::so3::kSwitchE},
    {tumble::so3::kSwitchF}};

struct Worst {
  long double error = 0;
  double t = 0;
  void update(long double e, double at) {
    if (e > error) {
      error = e;
      t = at;
    }
  }
};

TEST(So3Coefficients, SweepAgainstExactValues) {
  const auto& rows = reference();
  ASSERT_GT(rows.size(), 3000u);
  for (int i = 0; i < kCount; ++i) {
    const auto index = static_cast<std::size_t>(i);
    const auto& roots = kRoots[index];
    std::vector<long double> local_magnitude(roots.size(), 0);
    for (std::size_t r = 0; r < roots.size(); ++r) {
      for (const Row& row : rows) {
        if (std::abs(row.t - roots[r]) <= 0.5) {
          local_magnitude[r] = std::max(local_magnitude[r], std::abs(row.exact[index]));
        }
      }
    }
    Worst relative, near_root, near_root_relative;
    std::array<Worst, 2> by_branch;  // relative error, series branch / closed form
    for (const Row& row : rows) {
      const long double exact = row.exact[index];
      const long double error = std::abs(kFunctions[index](row.t) - exact);
      bool near = false;
      for (std::size_t r = 0; r < roots.size(); ++r) {
        if (std::abs(row.t - roots[r]) < kRootWindow) {
          near = true;
          near_root.update(error / local_magnitude[r], row.t);
          near_root_relative.update(error / std::abs(exact), row.t);
        }
      }
      if (!near) {
        relative.update(error / std::abs(exact), row.t);
        by_branch[row.t < kSwitches[index].front() ? 0 : 1].update(error / std::abs(exact), row.t);
      }
    }
    constexpr long double kEps = std::numeric_limits<double>::epsilon();
    std::printf(
        "[ So3 ] %c: worst relative error %.3Lg (%.2Lf eps) at t = %.17g; series branch %.2Lf eps "
        "at t = %.6g, closed form %.2Lf eps at t = %.6g\n",
        kNames[i], relative.error, relative.error / kEps, relative.t, by_branch[0].error / kEps,
        by_branch[0].t, by_branch[1].error / kEps, by_branch[1].t);
    if (!roots.empty()) {
      std::printf(
          "[ So3 ] %c: within %.1f of its root: worst error / local magnitude %.3Lg (%.2Lf eps) "
          "at t = %.17g (relative: %.3Lg at t = %.17g)\n",
          kNames[i], kRootWindow, near_root.error, near_root.error / kEps, near_root.t,
          near_root_relative.error, near_root_relative.t);
    }
    EXPECT_LE(relative.error, kToleranceEps[index] * kEps) << kNames[i] << " at t = " << relative.t;
    if (!roots.empty()) {
      EXPECT_LE(near_root.error, kRootToleranceEps[index] * kEps)
          << kNames[i] << " at t = " << near_root.t;
    }
  }
}

TEST(So3Coefficients, SweepCoversSmallAngleAndBothEnds) {
  const auto& rows = reference();
  EXPECT_EQ(rows.front().t, 0.0);
  EXPECT_LE(rows[1].t, 1e-8);
  EXPECT_NEAR(rows.back().t, 2 * std::numbers::pi, 1e-15);
}

TEST(So3Coefficients, ExactAtZero) {
  const Coefficients c = tumble::so3::coefficients(0.0);
  EXPECT_EQ(c.a, 1.0);
  EXPECT_EQ(c.b, 0.5);
  EXPECT_EQ(c.c, -1.0 / 3.0);
  EXPECT_EQ(c.d, -1.0 / 12.0);
  EXPECT_EQ(c.e, 1.0 / 90.0);
  EXPECT_EQ(c.f, -1.0 / 15.0);
}

// coefficients(t) shares one sin/cos pair but must take the same branches as the functions.
TEST(So3Coefficients, AllAtOnceEqualsSingleFunctions) {
  ASSERT_FALSE(reference().empty());
  for (const Row& row : reference()) {
    for (const double t : {row.t, -row.t}) {
      const Coefficients c = tumble::so3::coefficients(t);
      for (int i = 0; i < kCount; ++i) {
        ASSERT_EQ(member(c, i), kFunctions[static_cast<std::size_t>(i)](t))
            << kNames[i] << " at t = " << t;
      }
    }
  }
}

TEST(So3Coefficients, EvenInT) {
  ASSERT_FALSE(reference().empty());
  for (const Row& row : reference()) {
    for (int i = 0; i < kCount; ++i) {
      const auto& f = kFunctions[static_cast<std::size_t>(i)];
      ASSERT_EQ(f(-row.t), f(row.t)) << kNames[i] << " at t = " << row.t;
    }
  }
}

// Across every branch switch s (series below, closed form at and above), the step of X from the
// last double below s to s must be the exact function's step up to ~1 ulp of X: no jump. The steps
// between the neighbouring doubles (s - 4 ulp .. s + 4 ulp, one branch only) are printed as the
// baseline: they show each branch's own rounding noise.
TEST(So3Coefficients, ContinuousAcrossBranchSwitches) {
  std::map<double, const Row*> by_t;
  for (const Row& row : reference()) by_t[row.t] = &row;
  constexpr long double kEps = std::numeric_limits<double>::epsilon();
  for (int i = 0; i < kCount; ++i) {
    const auto index = static_cast<std::size_t>(i);
    const auto& f = kFunctions[index];
    for (const double s : kSwitches[index]) {
      double below = s;
      for (int step = 0; step < 4; ++step) below = std::nextafter(below, 0.0);
      long double across = 0, baseline = 0;
      for (int step = 0; step < 8; ++step) {
        const double above = std::nextafter(below, 10.0);
        ASSERT_TRUE(by_t.count(below) && by_t.count(above)) << "sweep lacks points around " << s;
        const long double exact_step = by_t[above]->exact[index] - by_t[below]->exact[index];
        const long double step_taken = static_cast<long double>(f(above)) - f(below);
        const long double jump =
            std::abs(step_taken - exact_step) / std::abs(by_t[above]->exact[index]);
        (below < s && above >= s ? across : baseline) =
            std::max(below < s && above >= s ? across : baseline, jump);
        below = above;
      }
      std::printf("[ So3 ] %c: switch at %.17g: step error across %.2Lf eps, baseline %.2Lf eps\n",
                  kNames[i], s, across / kEps, baseline / kEps);
      EXPECT_LE(across, kJumpTolerance) << kNames[i] << " at the switch " << s;
    }
  }
}

}  // namespace
