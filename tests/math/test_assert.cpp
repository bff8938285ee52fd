// TUMBLE_ASSERT (include/tumble/assert.hpp) is live in the test build and stops the process with
// the condition and the message; so3::is_rotation, which the invariants use, tells rotations
// from near misses.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "tumble/assert.hpp"
#include "tumble/energy/body_kinematics.hpp"
#include "tumble/so3.hpp"
#include "tumble/solver/newton.hpp"

namespace tumble {
namespace {

TEST(Assert, IsLiveInTestBuilds) {
  EXPECT_TRUE(kAssertionsEnabled);
}

TEST(AssertDeathTest, AFailedCheckAbortsWithConditionAndMessage) {
  if (!kAssertionsEnabled) GTEST_SKIP() << "built with -DTUMBLE_ASSERTIONS=OFF";
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const int bodies = 3, entries = 2;
  EXPECT_DEATH(TUMBLE_ASSERT(bodies == entries, "one entry per body"),
               "TUMBLE_ASSERT\\(bodies == entries\\) failed: one entry per body");
}

TEST(AssertDeathTest, NewtonRefusesAReferenceThatIsNotARotation) {
  if (!kAssertionsEnabled) GTEST_SKIP() << "built with -DTUMBLE_ASSERTIONS=OFF";
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EnergyTerms terms;
  Poses poses(1);
  poses[0].R0 = 1.01 * Eigen::Matrix3d::Identity();  // what no code path may produce
  NewtonSystem system;
  CholmodSolver solver;
  EXPECT_DEATH(minimize(terms, NewtonSettings{}, poses, system, solver), "enters Newton");
}

TEST(So3, IsRotationTellsRotationsFromNearMisses) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  EXPECT_TRUE(so3::is_rotation(R));
  EXPECT_FALSE(so3::is_rotation(-R));  // a reflection: det -1
  Eigen::Matrix3d scaled = (1.0 + 1e-6) * R;
  EXPECT_FALSE(so3::is_rotation(scaled));
  EXPECT_TRUE(so3::is_rotation(scaled, 1e-5));
  Eigen::Matrix3d nan = R;
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(so3::is_rotation(nan));
}

}  // namespace
}  // namespace tumble
