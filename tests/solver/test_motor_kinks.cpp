// The prox step for joint motors outside their smooth zone (solver/motor_kinks.hpp): random pairs
// of free boxes joined by a hinge or slider motor that reaches its target speed converge at every
// step, in a few Newton iterations, under every integrator.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "../sim/scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

using nlohmann::json;

// Two boxes of random sizes and masses (0.5-20 kg), random velocities and spins, joined at a
// random axis by a motor of speed 3 rad/s (0.2 m/s) and effort 2 N m (20 N), zero gravity.
json motor_pair(unsigned seed, const char* type, const char* integrator) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> side(0.1, 0.3), unit(-1.0, 1.0), mass(0.5, 20.0);
  auto vector = [&](double scale) {
    return json::array({scale * unit(rng), scale * unit(rng), scale * unit(rng)});
  };
  const bool hinge = std::string(type) == "hinge";
  json joint = {{"type", type},
                {"body_a", "a"},
                {"body_b", "b"},
                {"point_a", {0.0, 0.0, 0.2}},
                {"axis", {unit(rng), unit(rng), 1.0}},
                {"motor", hinge ? json{{"speed", 3.0}, {"max_torque", 2.0}}
                                : json{{"speed", 0.2}, {"max_force", 20.0}}}};
  auto body = [&](const char* name, double z) {
    return json{{"name", name},
                {"shape", {{"type", "box"}, {"size", {side(rng), side(rng), side(rng)}}}},
                {"mass", mass(rng)},
                {"position", {0.0, 0.0, z}}};
  };
  json a = body("a", 0.0), b = body("b", 0.4);
  // The same rigid motion for both (velocities the joint admits), so the motor alone makes the
  // relative motion.
  const json v = vector(0.5), w = vector(2.0);
  a["velocity"] = v;
  a["angular_velocity"] = w;
  const Eigen::Vector3d wv(w[0], w[1], w[2]), vv(v[0], v[1], v[2]);
  const Eigen::Vector3d vb = vv + wv.cross(Eigen::Vector3d(0.0, 0.0, 0.4));
  b["velocity"] = {vb.x(), vb.y(), vb.z()};
  b["angular_velocity"] = w;
  return {{"time_step", 0.01},    {"steps", 100},     {"integrator", integrator},
          {"gravity", {0, 0, 0}}, {"bodies", {a, b}}, {"joints", {joint}}};
}

// Without the prox step (measured on these cases): medians of 9-16 Newton iterations per step
// and up to 28; on the implicit-Euler hinge of seed 22 one step took 187 iterations and ended
// 5e-4 rad/s away from where a solve to a tolerance of 1e-12 lands (with the prox step: 2e-10).
TEST(MotorKinks, EveryIntegratorConvergesInFewIterationsPerStep) {
  for (const char* integrator : {"implicit_euler", "bdf2", "trapezoidal"})
    for (const char* type : {"hinge", "slider"})
      for (unsigned seed : {22u, 23u, 24u}) {
        Simulation sim(testing::scene_from_json(motor_pair(seed, type, integrator)).world);
        std::vector<int> iterations;
        bool converged = true;
        for (int n = 0; n < 100; ++n) {
          const StepReport report = sim.step();
          converged = converged && report.newton.converged;
          iterations.push_back(report.newton.iterations);
        }
        const int most = *std::max_element(iterations.begin(), iterations.end());
        std::nth_element(iterations.begin(), iterations.begin() + 50, iterations.end());
        std::printf("%s %s motor, seed %u: Newton iterations per step median %d, at most %d\n",
                    integrator, type, seed, iterations[50], most);
        EXPECT_TRUE(converged) << integrator << " " << type << " seed " << seed;
        // The trapezoidal rule takes at least two multiplier rounds (Newton solves) per step.
        const int solves = std::string(integrator) == "trapezoidal" ? 2 : 1;
        EXPECT_LE(iterations[50], 10 * solves) << integrator << " " << type << " seed " << seed;
      }
}

}  // namespace
}  // namespace tumble
