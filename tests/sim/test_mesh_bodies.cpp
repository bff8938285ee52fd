// Nonconvex moving bodies (shape.collision "mesh", the default): a chain of interlocking rings,
// Rigid IPC's fixtures/3D/chain, hung from a fixed link (tools/scenegen ring_chain, through the
// scene reader). What must hold at every step: the step converges, every gap is positive, every
// link stays threaded through its neighbours (the distance of neighbouring centres at most
// 2R - 2r, as the tube of one must pass inside the hole of the other), and under implicit Euler
// the energy never rises. As convex hulls the same rings overlap at the start: the reader says so.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <random>
#include <string>

#include "random_scenes.hpp"
#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

// An OBJ text written to the test's temporary directory as tumble_<stem>_<pid>.obj: its path.
std::string temporary_obj(const std::string& stem, const std::string& text) {
  const std::filesystem::path path = std::filesystem::path(::testing::TempDir()) /
                                     ("tumble_" + stem + "_" + std::to_string(::getpid()) + ".obj");
  std::ofstream(path) << text;
  return path.string();
}

// The chain's torus (16 x 8 segments) written where the scene can find it.
std::string torus_file() {
  return temporary_obj("chain_torus", scenegen::torus_obj(0.3, 0.06, 16, 8));
}

// Steps `sim` `steps` times: every step must converge and end with every gap positive (the first
// that does not stops it, as a failure); `each` sees each step's number and energies. Returns the
// Newton iterations.
long step_validly(Simulation& sim, long steps,
                  const std::function<void(long, const EnergyReport&)>& each) {
  long iterations = 0;
  for (long n = 1; n <= steps; ++n) {
    const StepReport report = sim.step();
    iterations += report.newton.iterations;
    const EnergyReport e = sim.energies();
    if (!report.newton.converged || !(e.min_gap > 0.0)) {
      ADD_FAILURE() << "step " << n << ": " << sim.failure_message(report) << ", min gap "
                    << e.min_gap << " m";
      return iterations;
    }
    each(n, e);
  }
  return iterations;
}

struct ChainCase {
  int links;
  double time_step;
};

class RingChain : public ::testing::TestWithParam<ChainCase> {};

TEST_P(RingChain, SwingsThreadedWithPositiveGapsAndNoEnergyGain) {
  scenegen::RingChainSettings settings;
  settings.links = GetParam().links;
  settings.time_step = GetParam().time_step;
  settings.duration = 1.0;
  settings.tilt = 0.5 * std::numbers::pi;  // released horizontally: it falls and swings
  settings.mesh = torus_file();
  Simulation sim(testing::scene_from_json(scenegen::ring_chain(settings)).world);
  // The polygonal tube lies inside the smooth one, so it threads with a little more room.
  const double bound = 2.0 * settings.major - 2.0 * settings.minor + 0.01;
  double previous = sim.energies().total(), largest_distance = 0.0, smallest_gap = INFINITY;
  const long steps = std::lround(settings.duration / settings.time_step);
  const long iterations = step_validly(sim, steps, [&](long n, const EnergyReport& e) {
    smallest_gap = std::min(smallest_gap, e.min_gap);
    EXPECT_LE(e.total(), previous + 1e-9 * std::abs(previous)) << "step " << n;
    previous = e.total();
    const std::vector<BodyState> states = sim.body_states();
    for (size_t i = 1; i < states.size(); ++i) {
      const double d = (states[i].position - states[i - 1].position).norm();
      largest_distance = std::max(largest_distance, d);
      EXPECT_LE(d, bound) << "step " << n << ": links " << i - 1 << " and " << i << " unthreaded";
    }
  });
  if (HasFailure()) return;
  std::printf(
      "%d links, h = %.4f: %ld steps, %.1f Newton iterations per step, smallest gap %.2e m,"
      " largest centre distance %.4f m (bound %.4f)\n",
      settings.links, settings.time_step, steps,
      static_cast<double>(iterations) / static_cast<double>(steps), smallest_gap, largest_distance,
      bound);
}

std::string chain_name(const ::testing::TestParamInfo<ChainCase>& param) {
  return std::to_string(param.param.links) + "_links_h" +
         std::to_string(std::lround(1.0 / param.param.time_step));
}

INSTANTIATE_TEST_SUITE_P(Links, RingChain,
                         ::testing::Values(ChainCase{4, 0.01}, ChainCase{4, 1.0 / 60.0}),
                         chain_name);

// Rigid IPC's chain of ten links hung straight down from the fixed one (its 10-links.json):
// released with its links 0.45 m apart, it drops about 0.3 m until each link hangs in the next
// (centres up to 2R - 2r apart), jerks, sways and settles. Over 10 s the step must
// converge, every gap stay positive, every link stay threaded, the energy never rise, and at the
// end the chain must be at rest: kinetic energy below 1e-5 of its peak and no point of a link
// faster than 1 cm/s (measured with this 256-triangle torus, 2026-12-24: 1.8e-6 of the peak and
// 4.6 mm/s at h = 0.01, 7.2e-7 and 3.8 mm/s at 1/60; what is left is a sway of a few mm that
// implicit Euler and the links' friction damp slowly).
class HungChain : public ::testing::TestWithParam<double> {};

TEST_P(HungChain, OfTenLinksSettlesThreaded) {
  scenegen::RingChainSettings settings;
  settings.links = 10;
  settings.time_step = GetParam();
  settings.duration = 10.0;
  settings.mesh = torus_file();
  Simulation sim(testing::scene_from_json(scenegen::ring_chain(settings)).world);
  // As above: the polygonal tube lies inside the smooth one, a little more room.
  const double bound = 2.0 * settings.major - 2.0 * settings.minor + 0.01;
  double previous = sim.energies().total(), peak_kinetic = 0.0, kinetic = 0.0;
  const long steps = std::lround(settings.duration / settings.time_step);
  step_validly(sim, steps, [&](long n, const EnergyReport& e) {
    EXPECT_LE(e.total(), previous + 1e-9 * std::abs(previous)) << "step " << n;
    previous = e.total();
    peak_kinetic = std::max(peak_kinetic, e.kinetic);
    kinetic = e.kinetic;
    const std::vector<BodyState> states = sim.body_states();
    for (size_t i = 1; i < states.size(); ++i)
      EXPECT_LE((states[i].position - states[i - 1].position).norm(), bound)
          << "step " << n << ": links " << i - 1 << " and " << i << " unthreaded";
  });
  if (HasFailure()) return;
  // Hanging straight: every link's centre near the vertical below link 0 (measured: 2.1 mm with
  // the 768-triangle torus, docs/contact.md), and each below the one before.
  const std::vector<BodyState> states = sim.body_states();
  for (size_t i = 1; i < states.size(); ++i) {
    EXPECT_LE((states[i].position - states[0].position).head<2>().norm(), 0.01) << "link " << i;
    EXPECT_LT(states[i].position.z(), states[i - 1].position.z() - 0.4) << "link " << i;
  }
  // The fastest point of a link: its centre's speed plus |ω| times the ring's outer radius.
  double fastest = 0.0;
  for (const BodyState& state : states)
    fastest = std::max(fastest, state.velocity.norm() + state.angular_velocity.norm() *
                                                            (settings.major + settings.minor));
  EXPECT_LE(kinetic, 1e-5 * peak_kinetic) << "peak " << peak_kinetic << " J";
  EXPECT_LE(fastest, 0.01) << "m/s";
  std::printf("h = %.4f: kinetic %.3g J at %.1f s (peak %.4g J), fastest point %.3g m/s\n",
              settings.time_step, kinetic, settings.duration, peak_kinetic, fastest);
}

INSTANTIATE_TEST_SUITE_P(Steps, HungChain, ::testing::Values(0.01, 1.0 / 60.0),
                         [](const ::testing::TestParamInfo<double>& param) {
                           return "h" + std::to_string(std::lround(1.0 / param.param));
                         });

// The generator's tilt: link i at spacing·i along (sin t, 0, -cos t), and the chain loads (its
// links apart and threaded) at every tilt.
TEST(RingChainScene, LinksLieAlongTheTiltedLine) {
  for (double tilt : {0.0, 0.5, 0.5 * std::numbers::pi}) {
    scenegen::RingChainSettings settings;
    settings.links = 4;
    settings.tilt = tilt;
    settings.mesh = torus_file();
    const nlohmann::json document = scenegen::ring_chain(settings);
    for (int i = 0; i < settings.links; ++i) {
      const nlohmann::json& p = document["bodies"][static_cast<size_t>(i)]["position"];
      EXPECT_NEAR(p[0].get<double>(), settings.spacing * i * std::sin(tilt), 1e-12) << tilt;
      EXPECT_NEAR(p[1].get<double>(), 0.0, 1e-12) << tilt;
      EXPECT_NEAR(p[2].get<double>(), -settings.spacing * i * std::cos(tilt), 1e-12) << tilt;
    }
    Simulation sim(testing::scene_from_json(document).world);
    EXPECT_GT(sim.energies().min_gap, 0.0) << tilt;
  }
}

TEST(MeshCollision, AsConvexHullsInterlockingRingsOverlap) {
  scenegen::RingChainSettings settings;
  settings.links = 2;
  settings.mesh = torus_file();
  nlohmann::json document = scenegen::ring_chain(settings);
  document["bodies"][1]["shape"]["collision"] = "convex_hull";
  try {
    testing::scene_from_json(document);
    FAIL() << "expected the overlap to be refused";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("overlaps"), std::string::npos) << e.what();
  }
  document["bodies"][1]["shape"]["collision"] = "hull";
  try {
    testing::scene_from_json(document);
    FAIL() << "expected a bad value to be refused";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("bodies[1].shape.collision"), std::string::npos)
        << e.what();
  }
}

// Random piles of rings and L-shaped bars (with boxes and spheres among them) dropped on the
// ground (scenegen::mesh_pile): every step converges and no gap is ever non-positive.
class MeshPile : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(MeshPile, EveryStepConvergesWithPositiveGaps) {
  const std::filesystem::path directory =
      std::filesystem::path(::testing::TempDir()) /
      ("tumble_mesh_pile_" + std::to_string(::getpid()) + "_" + std::to_string(GetParam()));
  std::filesystem::create_directories(directory);
  scenegen::MeshPileSettings settings;
  settings.bodies = 8;
  settings.seed = GetParam();
  Simulation sim(testing::scene_from_json(scenegen::mesh_pile(settings, directory.string())).world);
  std::filesystem::remove_all(directory);
  const long steps = std::lround(settings.duration / settings.time_step);
  double smallest_gap = INFINITY, largest_rise = -INFINITY, previous = sim.energies().total();
  const long iterations = step_validly(sim, steps, [&](long n, const EnergyReport& e) {
    EXPECT_TRUE(std::isfinite(e.total())) << "step " << n;
    smallest_gap = std::min(smallest_gap, e.min_gap);
    largest_rise = std::max(largest_rise, e.total() - previous);
    previous = e.total();
  });
  if (HasFailure()) return;
  std::printf(
      "mesh pile seed %llu: %ld steps, %.1f Newton iterations per step, smallest gap "
      "%.2e m, largest energy rise in a step %.2e J\n",
      static_cast<unsigned long long>(GetParam()), steps,
      static_cast<double>(iterations) / static_cast<double>(steps), smallest_gap, largest_rise);
}

INSTANTIATE_TEST_SUITE_P(Seeds, MeshPile, ::testing::Values(1, 2, 3));

// A peg (a 5 cm square box) above a free block with a square hole 1 mm wider than the peg on each
// side, both resting on the ground: the peg drops through the hole onto the ground, touching the
// hole's walls at most, and the block stays where it is. The block is a nonconvex mesh: as its
// convex hull it has no hole, and the peg stops on its top face (measured: at 0.175 m).
TEST(PegInHole, APegSlidesThroughAHoleWithAMillimetreOfClearance) {
  const double peg = 0.05, clearance = 1e-3, height = 0.1, peg_length = 0.15;
  const std::string block_file =
      temporary_obj("holed_block", scenegen::holed_block_obj(0.2, peg + 2 * clearance, height));
  const nlohmann::json document = {
      {"time_step", 0.01},
      {"duration", 0.6},
      {"integrator", "implicit_euler"},
      {"ground", nlohmann::json::object()},
      {"bodies",
       {{{"name", "block"},
         {"shape", {{"type", "mesh"}, {"file", block_file}}},
         {"density", 1000},
         {"position", {0, 0, 0.5 * height + 1e-4}}},
        {{"name", "peg"},
         {"shape", {{"type", "box"}, {"size", {peg, peg, peg_length}}}},
         {"density", 1000},
         // 0.3 mm off the hole's axis and turned 0.5° about z: it meets a wall on its way in.
         {"position", {3e-4, 0, height + 0.5 * peg_length + 0.01}},
         {"orientation", {{"axis", {0, 0, 1}}, {"angle", 0.5 * std::numbers::pi / 180}}}}}}};
  Simulation sim(testing::scene_from_json(document).world);
  std::filesystem::remove(block_file);
  step_validly(sim, 60, [](long, const EnergyReport&) {});
  if (HasFailure()) return;
  const std::vector<BodyState> states = sim.body_states();
  // The peg stands on the ground inside the hole (its centre half its length up), the block
  // where it was.
  EXPECT_NEAR(states[1].position.z(), 0.5 * peg_length, 2e-3);
  EXPECT_LT(states[1].position.head<2>().norm(), clearance + 1e-3);
  EXPECT_NEAR(states[0].position.z(), 0.5 * height, 2e-3);
  EXPECT_LT(states[0].position.head<2>().norm(), 2e-3);
}

// Spheres and boxes of random sizes dropped into a fixed hemispherical bowl (a nonconvex mesh,
// radii 0.3 and 0.27 m), seeds 1-3: every step converges with positive gaps, and after 2 s every
// body lies inside the cavity, below the rim, at rest.
class Bowl : public ::testing::TestWithParam<int> {};

TEST_P(Bowl, SpheresAndBoxesSettleInside) {
  const double outer = 0.3, inner = 0.27;
  const std::string bowl_file = temporary_obj("bowl", scenegen::bowl_obj(outer, inner));
  std::mt19937 rng(static_cast<unsigned>(GetParam()));
  std::uniform_real_distribution<double> unit(-1.0, 1.0), size(0.03, 0.06);
  nlohmann::json bodies = {
      {{"name", "bowl"}, {"shape", {{"type", "mesh"}, {"file", bowl_file}}}, {"fixed", true}}};
  for (int i = 0; i < 6; ++i) {
    nlohmann::json shape =
        i % 2 == 0 ? nlohmann::json{{"type", "sphere"}, {"radius", size(rng)}}
                   : nlohmann::json{{"type", "box"}, {"size", {size(rng), size(rng), size(rng)}}};
    // Two rings of three drop points 0.12 m from the axis, at 0.12 m below the rim and at the
    // rim, turned at random: at least 0.1 m apart, 0.04 m inside the bowl's inner surface.
    const double angle = std::numbers::pi * i / 3.0;
    const double depth = i % 2 == 0 ? -0.12 : 0.0;
    bodies.push_back(
        {{"name", "b" + std::to_string(i)},
         {"shape", shape},
         {"density", 500 + 500 * (1 + unit(rng))},
         {"position", {0.12 * std::cos(angle), 0.12 * std::sin(angle), depth + 0.005 * unit(rng)}},
         {"orientation", {{"rotation_vector", {unit(rng), unit(rng), unit(rng)}}}},
         {"angular_velocity", {unit(rng), unit(rng), unit(rng)}}});
  }
  const nlohmann::json document = {{"time_step", 1.0 / 60.0},
                                   {"duration", 2.0},
                                   {"integrator", "implicit_euler"},
                                   {"bodies", bodies}};
  Simulation sim(testing::scene_from_json(document).world);
  std::filesystem::remove(bowl_file);
  step_validly(sim, 120, [](long, const EnergyReport&) {});
  if (HasFailure()) return;
  const std::vector<BodyState> states = sim.body_states();
  for (size_t i = 1; i < states.size(); ++i) {
    EXPECT_LT(states[i].position.norm(), inner) << sim.world().bodies[i].name;
    EXPECT_LT(states[i].position.z(), 0.0) << sim.world().bodies[i].name;
  }
  EXPECT_LT(sim.energies().kinetic, 1e-6);  // at rest
  std::printf("bowl seed %d: kinetic energy after 2 s %.2e J\n", GetParam(),
              sim.energies().kinetic);
}

INSTANTIATE_TEST_SUITE_P(Seeds, Bowl, ::testing::Values(1, 2, 3));

// Two spur gears of one module (12 and 24 teeth, 0.01 m module, as meshes) on hinges to the
// world about z, the small one driven by a motor at 2 rad/s, the large one loaded by joint
// damping: the large one turns the other way at 12/24 of the small one's rate (over 0.5-2.5 s,
// once the backlash is taken up, within 1 %), with every gap positive.
TEST(Gears, AMotorDrivenGearTurnsTheOtherAtTheToothRatio) {
  const double module = 0.01, thickness = 0.02;
  const std::string small = temporary_obj("gear12", scenegen::gear_obj(12, module, thickness)),
                    large = temporary_obj("gear24", scenegen::gear_obj(24, module, thickness));
  const double centres = 0.5 * module * (12 + 24);
  const double pitch_large = 2.0 * std::numbers::pi / 24;
  const nlohmann::json document = {
      {"time_step", 0.01},
      {"duration", 2.5},
      {"integrator", "implicit_euler"},
      {"gravity", {0, 0, 0}},
      {"bodies",
       {{{"name", "small"}, {"shape", {{"type", "mesh"}, {"file", small}}}, {"density", 1000}},
        // Turned half a tooth, so that a gap faces the small gear's tooth 0.
        {{"name", "large"},
         {"shape", {{"type", "mesh"}, {"file", large}}},
         {"density", 1000},
         {"position", {centres, 0, 0}},
         {"orientation", {{"axis", {0, 0, 1}}, {"angle", 0.5 * pitch_large}}}}}},
      {"joints",
       {{{"type", "hinge"},
         {"body_a", "world"},
         {"body_b", "small"},
         {"motor", {{"speed", 2.0}, {"max_torque", 5.0}}}},
        {{"type", "hinge"},
         {"body_a", "world"},
         {"point_a", {centres, 0, 0}},
         {"body_b", "large"},
         {"damping", 0.01}}}}};
  Simulation sim(testing::scene_from_json(document).world);
  std::filesystem::remove(small);
  std::filesystem::remove(large);
  // The angle of each gear about z, unwrapped step by step.
  std::array<double, 2> angle{0.0, 0.0}, last{0.0, 0.5 * pitch_large}, at_half{0.0, 0.0};
  step_validly(sim, 250, [&](long n, const EnergyReport&) {
    const std::vector<BodyState> states = sim.body_states();
    for (size_t g = 0; g < 2; ++g) {
      const Eigen::Matrix3d& R = states[g].rotation;
      const double now = std::atan2(R(1, 0), R(0, 0));
      angle[g] += std::remainder(now - last[g], 2.0 * std::numbers::pi);
      last[g] = now;
    }
    if (n == 50) at_half = angle;
  });
  if (HasFailure()) return;
  const double ratio = (angle[1] - at_half[1]) / (angle[0] - at_half[0]);
  std::printf("gears: small turned %.4f rad, large %.4f rad over 0.5-2.5 s: ratio %.5f (-0.5)\n",
              angle[0] - at_half[0], angle[1] - at_half[1], ratio);
  EXPECT_NEAR(angle[0] - at_half[0], 4.0, 0.04);  // the motor holds its speed
  EXPECT_NEAR(ratio, -0.5, 0.005);
}

}  // namespace
}  // namespace tumble
