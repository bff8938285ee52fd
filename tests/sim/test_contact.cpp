// Contact scenes, each a physical assertion: resting, sticking and sliding friction, rolling,
// stacks, mass ratios and tunnelling. In every one, min_gap stays positive at every step and,
// where the scene is passive, the total energy never rises.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "scene_fixture.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

Scene shipped(const std::string& name, const SceneOverrides& overrides = {}) {
  return load_scene(std::string(TUMBLE_SCENES_DIR) + "/" + name, overrides);
}

struct RunChecks {
  bool passive = true;  // no energy input: the total energy must not rise (below)
  std::function<void(const Simulation&, long)> each_step;
  std::function<void(const StepReport&, long)> each_report;
};

// Runs the scene to its end, asserting convergence, min_gap > 0 and (passive) no energy gain:
// under implicit Euler the total energy never rises from one step to the next; under BDF2, which
// is not monotone, it never rises above its initial value by more than 1e-6 of its scale (the
// bound of issue 12; a multistep method's energy oscillates by O(h²) per step about its decay).
std::unique_ptr<Simulation> run(Scene scene, const RunChecks& checks = {}) {
  const bool monotone = scene.world.settings.integrator == Integrator::implicit_euler;
  auto simulation = std::make_unique<Simulation>(std::move(scene.world));
  Simulation& sim = *simulation;
  double previous = sim.energies().total();
  const double initial = previous, scale = std::abs(previous) + 1.0;
  for (long n = 1; n <= scene.steps; ++n) {
    const StepReport report = sim.step();
    EXPECT_TRUE(report.newton.converged) << "step " << n;
    const EnergyReport e = sim.energies();
    EXPECT_GT(e.min_gap, 0.0) << "step " << n;
    if (checks.passive && monotone) {
      EXPECT_LE(e.total(), previous + 1e-8 * scale) << "step " << n;
    } else if (checks.passive) {
      EXPECT_LE(e.total(), initial + 1e-6 * scale) << "step " << n;
    }
    previous = e.total();
    if (checks.each_step) checks.each_step(sim, n);
    if (checks.each_report) checks.each_report(report, n);
    if (::testing::Test::HasFailure()) break;
  }
  return simulation;
}

TEST(Contact, BoxRestsFlatOnTheGround) {
  const Scene scene = shipped("box_on_ground.json");
  const Eigen::Matrix3d R_start = scene.world.bodies[0].R0;
  double lowest = 1e9, highest = -1e9, worst_tilt = 0.0;
  RunChecks checks;
  checks.each_step = [&](const Simulation& sim_now, long n) {
    const RigidBody& box = sim_now.world().bodies[0];
    if (n > 100) {  // after settling from the 2e-4 m initial gap
      lowest = std::min(lowest, box.position.z());
      highest = std::max(highest, box.position.z());
    }
    worst_tilt = std::max(worst_tilt, so3::log(box.R0 * R_start.transpose()).norm());
    EXPECT_EQ(sim_now.energies().contacts, 4) << "step " << n;
  };
  const auto sim = run(scene, checks);
  EXPECT_NEAR(lowest, 0.1, 1e-4);
  EXPECT_NEAR(highest, 0.1, 1e-4);
  EXPECT_LT(highest - lowest, 1e-6) << "no drift";
  EXPECT_LT(worst_tilt, 1e-6) << "no rocking";
  EXPECT_LT(
      std::abs(sim->world().bodies[0].position.x()) + std::abs(sim->world().bodies[0].position.y()),
      1e-7);
}

// The documented resting gap (docs/contact.md, "Stiffness rule"): a box on four corners sits
// where the four barrier forces carry its weight, 4 κ (2 s ln(d/d̂) + s²/d) = m g with s = d - d̂
// and κ = 2.5e-3 m g / d̂, so at the same d (about 1e-2 d̂) whatever its mass. The d solving that
// closed form (by bisection here) is the truth; random boxes of densities 100 to 8000 kg/m³.
TEST(Contact, RestingGapIsTheDocumentedBarrierEquilibrium) {
  const double d_hat = 1e-3;
  auto excess = [&](double d) {  // 4 κ (2 s ln(d/d̂) + s²/d) / (m g) - 1, decreasing in d
    const double s = d - d_hat;
    return 4.0 * 2.5e-3 / d_hat * (2.0 * s * std::log(d / d_hat) + s * s / d) - 1.0;
  };
  double lo = 1e-9, hi = d_hat;
  for (int it = 0; it < 200; ++it) (excess(0.5 * (lo + hi)) > 0.0 ? lo : hi) = 0.5 * (lo + hi);
  const double expected = 0.5 * (lo + hi);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> side(0.05, 0.5), density(100.0, 8000.0), yaw(-3.0, 3.0);
  for (int trial = 0; trial < 3; ++trial) {
    const double sx = side(rng), sy = side(rng), sz = side(rng), rho = density(rng), a = yaw(rng);
    const std::string text =
        R"({"time_step": 0.01, "steps": 300, "ground": {"height": 0}, "bodies": [{"name": "box",
            "shape": {"type": "box", "size": [)" +
        std::to_string(sx) + "," + std::to_string(sy) + "," + std::to_string(sz) +
        R"(]}, "density": )" + std::to_string(rho) + R"(, "position": [0, 0, )" +
        std::to_string(0.5 * sz + 2e-4) + R"(], "orientation": {"axis": [0, 0, 1], "angle": )" +
        std::to_string(a) + "}}]}";
    const std::string path = ::testing::TempDir() + "/tumble_resting.json";
    {
      std::ofstream out(path);
      out << text;
    }
    const auto sim = run(load_scene(path));
    const double gap = sim->energies().min_gap;
    std::printf(
        "box %.3f x %.3f x %.3f m, %.0f kg/m^3: resting gap %.6g m, barrier equilibrium "
        "%.6g m\n",
        sx, sy, sz, rho, gap, expected);
    EXPECT_NEAR(gap, expected, 1e-5 * expected);
  }
}

// Incline with tan θ = 0.5. Down-slope direction s = -(cos θ, 0, sin θ).
const double kTheta = std::atan(0.5);
const Eigen::Vector3d kDownSlope = -Eigen::Vector3d(std::cos(kTheta), 0, std::sin(kTheta));

std::unique_ptr<Simulation> incline(double friction, long steps) {
  SceneOverrides overrides;
  overrides.assignments = {"materials.block.friction=" + std::to_string(friction),
                           "materials.slope.friction=" + std::to_string(friction)};
  overrides.steps = steps;
  return run(shipped("incline_block.json", overrides));
}

// Distance the block slides down the slope in 2 s with friction coefficient `friction`.
double slid_in_two_seconds(double friction) {
  const Eigen::Vector3d start = shipped("incline_block.json").world.bodies[0].position;
  const auto sim = incline(friction, 200);
  return (sim->world().bodies[0].position - start).dot(kDownSlope);
}

TEST(Contact, BlockSticksOnInclineAboveTanTheta) {
  const double slid = slid_in_two_seconds(0.51);
  std::printf("mu = 0.51: slid %.3e m in 2 s\n", slid);
  EXPECT_LT(std::abs(slid), 1e-4);
}

// contact.max_solves bounds the friction lag's updates; reaching the bound is not a failure: the
// step goes on with the Newton solution of the last lag (docs/contact.md, "Friction"), and the
// bound is counted. With one solve per step the lag never gets re-checked, so every step with
// friction reaches it.
TEST(Contact, FrictionLagBoundIsCountedNotFailed) {
  SceneOverrides overrides;
  // Implicit Euler: one Newton solve per step (BDF2 solves a step with an impulse again).
  overrides.assignments = {"contact.max_solves=1", "integrator=implicit_euler"};
  Scene scene = shipped("incline_block.json", overrides);
  Simulation sim(std::move(scene.world));
  int capped = 0;
  for (int n = 1; n <= 50; ++n) {
    const StepReport report = sim.step();
    EXPECT_TRUE(report.newton.converged) << "step " << n;
    EXPECT_EQ(report.solves, 1) << "step " << n;
    capped += report.friction_lag_capped;
  }
  EXPECT_EQ(capped, 50);
}

TEST(Contact, BlockSlidesOnInclineBelowTanTheta) {
  const double slid = slid_in_two_seconds(0.49);
  // a = g (sin θ - 0.49 cos θ) = 0.0877 m/s²: about 0.175 m in 2 s.
  std::printf("mu = 0.49: slid %.4f m in 2 s\n", slid);
  EXPECT_GT(slid, 0.1);
}

TEST(Contact, SlidingBlockAccelerationMatchesCoulomb) {
  const double mu = 0.2, g = 9.81;
  const double expected = g * (std::sin(kTheta) - mu * std::cos(kTheta));
  const auto sim = incline(mu, 100);
  // The velocity after 1 s of sliding from rest (the block starts 2e-4 m above the slope).
  const double speed = sim->world().bodies[0].velocity.dot(kDownSlope);
  const double acceleration = speed / sim->world().time;
  std::printf("mu = 0.2: acceleration %.5f, expected %.5f (error %.3f%%)\n", acceleration, expected,
              100 * (acceleration / expected - 1));
  EXPECT_NEAR(acceleration, expected, 0.01 * expected);
}

// Two materials combine as √(μ_a μ_b) (docs/scenes.md): a block of μ 0.3 on a slope of μ 0.9
// has √0.27 = 0.52 > tan θ = 0.5 and sticks (the minimum, 0.3, or the mean of a block of 0.1,
// 0.5, would not); a block of μ 0.25 on it has 0.474 < 0.5 and slides with
// a = g (sin θ - 0.474 cos θ); a frictionless material makes the contact frictionless.
std::unique_ptr<Simulation> incline(double block, double slope, long steps) {
  SceneOverrides overrides;
  overrides.assignments = {"materials.block.friction=" + std::to_string(block),
                           "materials.slope.friction=" + std::to_string(slope)};
  overrides.steps = steps;
  return run(shipped("incline_block.json", overrides));
}

TEST(Contact, MaterialsCombineAsTheGeometricMean) {
  const Eigen::Vector3d start = shipped("incline_block.json").world.bodies[0].position;
  auto slid = [&](const Simulation& sim) {
    return (sim.world().bodies[0].position - start).dot(kDownSlope);
  };
  const double stuck = slid(*incline(0.3, 0.9, 200));
  std::printf("mu 0.3 on 0.9: slid %.3e m in 2 s\n", stuck);
  EXPECT_LT(std::abs(stuck), 1e-4);

  const double g = 9.81;
  for (const auto& [block, slope] : {std::pair{0.25, 0.9}, std::pair{0.0, 0.9}}) {
    const double mu = std::sqrt(block * slope);
    const auto sim = incline(block, slope, 100);
    const double expected = g * (std::sin(kTheta) - mu * std::cos(kTheta));
    const double acceleration = sim->world().bodies[0].velocity.dot(kDownSlope) / sim->world().time;
    std::printf("mu %.2f on %.2f: acceleration %.5f, Coulomb with sqrt rule %.5f\n", block, slope,
                acceleration, expected);
    EXPECT_NEAR(acceleration, expected, 0.01 * expected) << block << " on " << slope;
  }
}

// A centred box of full edge lengths `size` as a Wavefront OBJ file in the test's temporary
// directory (vertex i - 1 has bits x, y, z; faces outward, counter-clockwise); returns its path.
std::string write_box_obj(const std::string& name, const Eigen::Vector3d& size) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream out(path);
  for (int i = 0; i < 8; ++i)
    out << "v " << (i & 1 ? 0.5 : -0.5) * size.x() << " " << (i & 2 ? 0.5 : -0.5) * size.y() << " "
        << (i & 4 ? 0.5 : -0.5) * size.z() << "\n";
  out << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  return path;
}

// The same incline as a static triangle mesh (a 3 m × 1 m × 0.2 m slab of 12 triangles, fixed,
// turned by θ about y, top face through the origin) instead of the ground plane: the block sticks
// and slides by the same rules (sticks at √(0.3 · 0.9) > tan θ, slides at the Coulomb rate of
// √(0.25 · 0.9) and of a frictionless block).
TEST(Contact, BlockOnACollisionMeshInclineSticksAndSlidesAsOnThePlane) {
  using nlohmann::json;
  const std::string mesh_path = write_box_obj("tumble_slab.obj", Eigen::Vector3d(3.0, 1.0, 0.2));
  const Eigen::Vector3d normal(-std::sin(kTheta), 0.0, std::cos(kTheta));
  const Eigen::Vector3d slab = -0.1 * normal, block_start = (0.1 + 2e-4) * normal;
  auto run_on_slab = [&](double block, double slope, long steps) {
    const json scene = {
        {"time_step", 0.01},
        {"steps", steps},
        {"gravity", {0, 0, -9.81}},
        {"materials", {{"block", {{"friction", block}}}, {"slope", {{"friction", slope}}}}},
        {"bodies",
         {{{"name", "slab"},
           {"shape", {{"type", "mesh"}, {"file", mesh_path}}},
           {"fixed", true},
           {"material", "slope"},
           {"position", {slab.x(), slab.y(), slab.z()}},
           {"orientation", {{"axis", {0, 1, 0}}, {"angle", -kTheta}}}},
          {{"name", "block"},
           {"shape", {{"type", "box"}, {"size", {0.2, 0.2, 0.2}}}},
           {"density", 1000},
           {"material", "block"},
           {"position", {block_start.x(), block_start.y(), block_start.z()}},
           {"orientation", {{"axis", {0, 1, 0}}, {"angle", -kTheta}}}}}}};
    return run(testing::scene_from_json(scene));
  };
  // Sticking: the block lands (it starts 2e-4 m above the slab and drops vertically, which moves
  // it down the slope by 7.4e-5 m within 0.1 s, measured), then creeps at most at the static
  // friction's creep speed contact.slip_speed = 1e-5 m/s (measured 1.5e-5 m in the 1.9 s after).
  auto slid = [&](long steps) {
    return (run_on_slab(0.3, 0.9, steps)->world().bodies[1].position - block_start).dot(kDownSlope);
  };
  const double landed = slid(10), stuck = slid(200);
  std::printf("mesh incline, mu 0.3 on 0.9: slid %.3e m in 0.1 s, %.3e m in 2 s\n", landed, stuck);
  EXPECT_LT(std::abs(landed), 2e-4);
  EXPECT_LT(std::abs(stuck - landed), 2.0 * 1e-5 * 1.9);
  const double g = 9.81;
  for (const auto& [block, slope] : {std::pair{0.25, 0.9}, std::pair{0.0, 0.9}}) {
    const double mu = std::sqrt(block * slope);
    const auto sim = run_on_slab(block, slope, 100);
    const double expected = g * (std::sin(kTheta) - mu * std::cos(kTheta));
    const double acceleration = sim->world().bodies[1].velocity.dot(kDownSlope) / sim->world().time;
    std::printf("mesh incline, mu %.2f on %.2f: acceleration %.5f, Coulomb %.5f (%.3f %%)\n", block,
                slope, acceleration, expected, 100.0 * (acceleration / expected - 1.0));
    EXPECT_NEAR(acceleration, expected, 0.01 * expected) << block << " on " << slope;
  }
}

// docs/scenes.md: a material without "friction" has μ 0.5, as the "default" material that a
// body or the ground without "material" uses.
TEST(Contact, MaterialsWithoutFrictionHaveTheDocumentedDefault) {
  using nlohmann::json;
  const json scene = {{"time_step", 0.01},
                      {"steps", 1},
                      {"materials", {{"plain", json::object()}, {"rubber", {{"friction", 0.9}}}}},
                      {"ground", json::object()},
                      {"bodies",
                       {{{"name", "a"},
                         {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                         {"material", "plain"},
                         {"position", {0, 0, 0.5}}},
                        {{"name", "b"},
                         {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                         {"position", {1, 0, 0.5}}},
                        {{"name", "c"},
                         {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                         {"material", "rubber"},
                         {"position", {2, 0, 0.5}}}}}};
  const Scene loaded = testing::scene_from_json(scene);
  EXPECT_EQ(loaded.world.bodies[0].friction, 0.5);
  EXPECT_EQ(loaded.world.bodies[1].friction, 0.5);
  EXPECT_EQ(loaded.world.bodies[2].friction, 0.9);
  EXPECT_EQ(loaded.world.ground_friction, 0.5);
}

// Friction between two moving bodies: a block dropped onto a cart that slides at 1 m/s on a
// frictionless ground. Only the block–cart friction acts horizontally, so the horizontal momentum
// is conserved, the block accelerates at μ g and the cart decelerates at μ g m_block/m_cart until
// they move together at v0 m_cart/(m_cart + m_block) (at t* = v0/(μ g (1 + m_block/m_cart))).
// Blocks of every flat-based shape (box, standing cylinder, triangular-prism hull, box mesh), with
// one material on both (μ 0.4) and mixed materials: block μ 0.16 on a cart of μ 1 slides at the
// geometric mean √(0.16 · 1) = 0.4 as well; a frictionless block (μ 0) on the same cart makes the
// contact frictionless, so the block stays at rest and the cart keeps its speed. (The cart is 3 m
// long so that it never leaves the frictionless block: with a 2 m cart the block reaches the
// cart's rear edge at 0.95 s, and the energy rose by 1.3e-2 J in the step it tipped over it.)
struct CartCase {
  const char* shape;
  double block_friction;
  double cart_friction;
};

class FrictionOnACart : public ::testing::TestWithParam<CartCase> {};

TEST_P(FrictionOnACart, BlockOfEveryFlatShapeWithMixedMaterials) {
  using nlohmann::json;
  const CartCase& c = GetParam();
  const double v0 = 1.0, g = 9.81, h = 0.005, m_cart = 8.0, m_block = 1.0;
  const std::string shape_name = c.shape;
  json shape;
  if (shape_name == "box") shape = {{"type", "box"}, {"size", {0.1, 0.1, 0.1}}};
  if (shape_name == "cylinder") shape = {{"type", "cylinder"}, {"radius", 0.06}, {"height", 0.1}};
  if (shape_name == "hull")
    shape = {{"type", "convex_hull"},
             {"points",
              {{-0.06, -0.05, -0.05},
               {0.06, -0.05, -0.05},
               {0.0, 0.07, -0.05},
               {-0.06, -0.05, 0.05},
               {0.06, -0.05, 0.05},
               {0.0, 0.07, 0.05}}}};
  if (shape_name == "mesh") {
    shape = {{"type", "mesh"},
             // One file per process: ctest runs the mesh cases side by side, and a shared name
             // let one case read the file while the other rewrote it ("the file has no faces").
             {"file", write_box_obj("tumble_block_" + std::to_string(::getpid()) + ".obj",
                                    Eigen::Vector3d(0.1, 0.1, 0.1))}};
  }
  json scene = {{"time_step", h},
                {"steps", 200},
                {"materials",
                 {{"ice", {{"friction", 0.0}}},
                  {"rubber", {{"friction", c.cart_friction}}},
                  {"block", {{"friction", c.block_friction}}}}},
                {"ground", {{"height", 0}, {"material", "ice"}}},
                {"bodies",
                 {{{"name", "cart"},
                   {"shape", {{"type", "box"}, {"size", {3.0, 0.5, 0.1}}}},
                   {"mass", m_cart},
                   {"material", "rubber"},
                   {"position", {0, 0, 0.0502}},
                   {"velocity", {v0, 0, 0}}},
                  {{"name", "block"},
                   {"shape", shape},
                   {"mass", m_block},
                   {"material", "block"},
                   {"position", {0, 0, 0.1504}}}}}};
  const double mu = std::sqrt(c.block_friction * c.cart_friction);
  const double t_star = mu > 0.0 ? v0 / (mu * g * (1.0 + m_block / m_cart)) : 1.0;
  // The sliding block's speed at t*/2 against μ g t: exact to 1e-5 under implicit Euler. Under
  // BDF2 the sliding block rocks on its base (the cylinder up to 7.5e-2 rad/s and 5.7e-3 m/s
  // vertically while it slides, ten times what implicit Euler leaves), so its normal force and
  // friction oscillate about their mean: measured 1.2e-4 (box) to 2.9e-3 (cylinder) off at that
  // step, 4e-5 to 6e-4 averaged over 17 steps around it. The rocking is the contact model's
  // friction-induced vibration, which implicit Euler damps at this h: at h = 0.001 both integrators
  // rock the cylinder and are about 1 % off (docs/integrators.md).
  for (const auto& [integrator, speed_tolerance] :
       {std::pair{"implicit_euler", 1e-5}, std::pair{"bdf2", 5e-3}}) {
    SCOPED_TRACE(integrator);
    scene["integrator"] = integrator;
    double block_speed_at_half = 0.0, half_time = 0.0, momentum_error = 0.0;
    RunChecks checks;
    checks.each_step = [&](const Simulation& sim, long n) {
      const double px = m_cart * sim.world().bodies[0].velocity.x() +
                        m_block * sim.world().bodies[1].velocity.x();
      momentum_error = std::max(momentum_error, std::abs(px - m_cart * v0));
      if (std::abs(static_cast<double>(n) * h - 0.5 * t_star) < 0.5 * h) {
        block_speed_at_half = sim.world().bodies[1].velocity.x();
        half_time = sim.world().time;
      }
    };
    const auto sim = run(testing::scene_from_json(scene), checks);
    const double cart = sim->world().bodies[0].velocity.x();
    const double block = sim->world().bodies[1].velocity.x();
    std::printf(
        "%s, %s, block μ %.2f on %.2f: cart %.7f, block %.7f m/s at 1 s; block at %.3f s %.7f (μ g "
        "t %.7f); momentum error %.2e\n",
        integrator, c.shape, c.block_friction, c.cart_friction, cart, block, half_time,
        block_speed_at_half, mu * g * half_time, momentum_error);
    EXPECT_LT(momentum_error, 5e-11 * m_cart * v0);  // measured at most 4.9e-12 (the hull's)
    if (c.block_friction > 0.0) {
      const double common = v0 * m_cart / (m_cart + m_block);
      EXPECT_NEAR(cart, common, 1e-4 * common);
      EXPECT_NEAR(block, common, 1e-4 * common);
      EXPECT_NEAR(block_speed_at_half, mu * g * half_time, speed_tolerance * mu * g * half_time);
    } else {
      // Not exactly at rest: as the cart slides on, the block's weight moves to its rear half,
      // whose ground contacts close by more (the barrier's resting gap grows with the load), so the
      // cart tilts by about 1e-6 rad and the block slides down that slope: measured 2.4e-6 m/s
      // after 1 s for every shape (the cart is then turning at 5e-7 rad/s; a cart at rest does not
      // tilt).
      EXPECT_LT(std::abs(block), 1e-5);
      EXPECT_NEAR(cart, v0, 1e-5);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, FrictionOnACart,
                         ::testing::Values(CartCase{"box", 0.4, 0.4}, CartCase{"box", 0.16, 1.0},
                                           CartCase{"box", 0.0, 1.0},
                                           CartCase{"cylinder", 0.16, 1.0},
                                           CartCase{"cylinder", 0.0, 1.0},
                                           CartCase{"hull", 0.16, 1.0}, CartCase{"hull", 0.0, 1.0},
                                           CartCase{"mesh", 0.16, 1.0},
                                           CartCase{"mesh", 0.0, 1.0}));

// The shipped sphere rolls down the incline at (5/7) g sin θ without slipping; its error has the
// integrator's order: implicit Euler's (-0.69 % at h = 0.005) halves with h, BDF2's (the
// default: -0.028 %) quarters.
void expect_sphere_rolls_without_slipping(const std::string& integrator, double order) {
  const double expected = 5.0 / 7.0 * 9.81 * std::sin(kTheta);
  SceneOverrides overrides;
  overrides.assignments = {"integrator=" + integrator};
  const Scene scene = shipped("rolling_sphere.json", overrides);
  const double radius = std::get<SphereShape>(scene.world.bodies[0].shape).radius;
  double worst_slip = 0.0;
  RunChecks checks;
  checks.each_step = [&](const Simulation& s, long n) {
    const RigidBody& ball = s.world().bodies[0];
    const Eigen::Vector3d normal(-std::sin(kTheta), 0, std::cos(kTheta));
    const Eigen::Vector3d contact_velocity =
        ball.velocity + ball.angular_velocity.cross(-radius * normal);
    if (n > 5) worst_slip = std::max(worst_slip, contact_velocity.norm());
  };
  const auto sim = run(scene, checks);
  const double acceleration = sim->world().bodies[0].velocity.dot(kDownSlope) / sim->world().time;
  std::printf(
      "rolling, %s: acceleration %.5f, expected %.5f (error %.3f%%), worst slip speed %.2e m/s\n",
      integrator.c_str(), acceleration, expected, 100 * (acceleration / expected - 1), worst_slip);
  EXPECT_NEAR(acceleration, expected, 0.01 * expected);
  EXPECT_LT(worst_slip, 1e-3);
  SceneOverrides finer = overrides;
  finer.time_step = 0.5 * scene.world.settings.time_step;
  finer.steps = 2 * scene.steps;
  const auto half = run(shipped("rolling_sphere.json", finer));
  const double half_acceleration =
      half->world().bodies[0].velocity.dot(kDownSlope) / half->world().time;
  const double ratio = (acceleration - expected) / (half_acceleration - expected);
  std::printf("rolling, %s: error %.4g %% at h, %.4g %% at h/2 (ratio %.2f)\n", integrator.c_str(),
              100 * (acceleration / expected - 1), 100 * (half_acceleration / expected - 1), ratio);
  EXPECT_NEAR(ratio, std::pow(2.0, order), 0.15 * std::pow(2.0, order)) << "order " << order;
}

TEST(Contact, SphereRollsWithoutSlipping) {
  expect_sphere_rolls_without_slipping("implicit_euler", 1.0);
  expect_sphere_rolls_without_slipping("bdf2", 2.0);
}

// Implicit Euler's energy estimate, T1 + V1 <= T0 + V0, needs a potential convex along the
// step, and the barrier is not in the rotations: a core vertex's distance d to the ground is
// convex in the body's turn θ about its centre (d'' = ρ cos, ρ its distance from the axis) and
// b'(d) < 0, so b(d(θ)) has curvature down to -|b'| ρ. A step can then gain up to
// 1/2 Σ |F| ρ Δθ² (F the contact forces, Δθ = ωh the turn per step), which falls as h². A sphere's
// centre does not move as it turns, so it never gains. Measured on a lying cylinder (its core is
// a 32-sided prism, every vertex at ρ = r) spinning at ω = 5 rad/s without friction: largest
// rises 2.5e-2, 6.1e-3, 1.1e-3, 3.6e-4 J at h = 1/60 ... 1/480 (fitted order 2.0), each within
// the bound with F the weight; docs/contact.md ("Energy under implicit Euler").
TEST(Contact, ImplicitEulerGainsOnlyTheBarriersRotationalCurvature) {
  auto largest_rise = [](const std::string& shape, double h, double* bound) {
    nlohmann::json body = {{"name", "roller"},
                           {"density", 1000},
                           {"material", "ice"},
                           {"position", {0, 0, 0.1001}},
                           {"velocity", {0.5, 0, 0}},
                           {"angular_velocity", {0, 5, 0}},
                           {"orientation", {{"axis", {1, 0, 0}}, {"angle", M_PI / 2}}}};
    body["shape"] = shape == "sphere"
                        ? nlohmann::json{{"type", "sphere"}, {"radius", 0.1}}
                        : nlohmann::json{{"type", "cylinder"}, {"radius", 0.1}, {"height", 0.3}};
    const nlohmann::json document = {{"time_step", h},
                                     {"duration", 3.0},
                                     {"integrator", "implicit_euler"},
                                     {"materials", {{"ice", {{"friction", 0.0}}}}},
                                     {"ground", {{"material", "ice"}}},
                                     {"bodies", {body}}};
    Scene scene = testing::scene_from_json(document);
    const double weight = scene.world.bodies[0].mass * 9.81;
    *bound = 0.5 * weight * 0.1 * std::pow(5.0 * h, 2);  // ρ = r = 0.1 m, ω = 5 rad/s at most
    RunChecks checks;
    checks.passive = false;
    double previous = 0.0, rise = -1e300;
    checks.each_step = [&](const Simulation& sim, long n) {
      const double total = sim.energies().total();
      if (n > 1) rise = std::max(rise, total - previous);
      previous = total;
    };
    run(std::move(scene), checks);
    return rise;
  };
  std::vector<double> rises;
  for (const double h : {1.0 / 60, 1.0 / 120, 1.0 / 240, 1.0 / 480}) {
    double bound = 0.0;
    rises.push_back(largest_rise("cylinder", h, &bound));
    std::printf("spinning cylinder, h = 1/%.0f: largest step rise %.3g J, bound %.3g J\n", 1 / h,
                rises.back(), bound);
    EXPECT_GT(rises.back(), 0.0) << "the estimate's premise: a prism does gain";
    EXPECT_LE(rises.back(), bound);
  }
  const double order = std::log(rises.front() / rises.back()) / std::log(8.0);
  std::printf("fitted order of the largest rise: %.2f\n", order);
  EXPECT_GT(order, 1.8);
  double unused = 0.0;
  const double sphere = largest_rise("sphere", 1.0 / 60, &unused);
  std::printf("spinning sphere, h = 1/60: largest step rise %.3g J\n", sphere);
  EXPECT_LE(sphere, 1e-12);
}

TEST(Contact, TowerOfTenBoxesStands) {
  const Scene scene = shipped("tower_10.json");
  const Eigen::Vector3d top_start = scene.world.bodies.back().position;
  const auto sim = run(scene);
  const double moved = (sim->world().bodies.back().position - top_start).norm();
  std::printf("tower: top box moved %.3e m in 10 s\n", moved);
  EXPECT_LT(moved, 1e-3);
}

// Once the tower rests, a step's friction lag is consistent at its first solution: the re-lag's
// Newton step through the last factor (Simulation::relag_estimate) is within the tolerance,
// so the step is one solve of one Newton iteration. Before, every such step spent a second solve
// (an assembly and a factorisation) to find that it started at its own solution.
TEST(Contact, RestingTowerTakesOneSolvePerStep) {
  Scene scene = shipped("tower_10.json");
  Simulation sim(std::move(scene.world));
  int resting = 0, one_solve = 0;
  for (long n = 0; n < 300; ++n) {
    const StepReport report = sim.step();
    ASSERT_TRUE(report.newton.converged) << "step " << n;
    if (n < 150) continue;  // the first second and a half: the tower settles on its barriers
    ++resting;
    one_solve += report.solves == 1 && report.newton.iterations == 1 ? 1 : 0;
  }
  std::printf("tower: %d of %d resting steps took one solve of one Newton iteration\n", one_solve,
              resting);
  EXPECT_GE(one_solve, resting * 9 / 10);
}

// It stands, and once it rests (after its first second) a step takes one Newton iteration: Newton
// starts at the inertial prediction (Simulation::start_from_prediction). From q_t it took four, at
// a linear rate, across the friction's smooth zone (docs/performance.md, "stop 41").
TEST(Contact, PyramidOfFiftyFiveBoxesStands) {
  const Scene scene = shipped("pyramid_55.json");
  std::vector<Eigen::Vector3d> start;
  for (const RigidBody& body : scene.world.bodies) start.push_back(body.position);
  RunChecks checks;
  int resting = 0, one_iteration = 0;
  checks.each_report = [&](const StepReport& report, long n) {
    if (n <= 60) return;
    ++resting;
    one_iteration += report.newton.iterations == 1 ? 1 : 0;
  };
  const auto sim = run(scene, checks);
  double worst = 0.0;
  for (size_t i = 0; i < start.size(); ++i)
    worst = std::max(worst, (sim->world().bodies[i].position - start[i]).norm());
  std::printf(
      "pyramid: largest displacement %.3e m in %.3g s; %d of %d resting steps took one "
      "Newton iteration\n",
      worst, sim->world().time, one_iteration, resting);
  EXPECT_LT(worst, 1e-3);
  EXPECT_GE(one_iteration, resting * 9 / 10);
}

// compare_engines' pile of 100 boxes (tools/bench/compare_engines.cpp, `pile`: 0.2 m boxes, 3 x 3
// per layer, each layer shifted and turned, 1 mm apart) at h = 4/15: all of it lands in the first
// step. That step's first solve runs with the friction of the start's pairs, 1 mm apart and
// carrying almost nothing, so its solution slides; the lag taken there carries the pile's weight.
// The second solve starts again at the first iterate (kLandingForceRatio in sim/simulation.cpp):
// 56 Newton iterations in that step, 81 when it started at the sliding solution. Later steps,
// resting, do not restart.
TEST(Contact, LandingPileSolvesItsFrictionFromTheFirstIterate) {
  const std::string path = ::testing::TempDir() + "/landing_pile.json";
  {
    std::ofstream out(path);
    out << R"({"time_step": 0.26666666666666666, "steps": 4, "integrator": "implicit_euler",
      "materials": {"m": {"friction": 0.5}}, "ground": {"material": "m"}, "bodies": [)";
    for (int i = 0; i < 100; ++i) {
      const int layer = i / 9, in_layer = i % 9;
      out << (i > 0 ? "," : "") << R"({"name": "b)" << i << R"(", )"
          << R"("shape": {"type": "box", "size": [0.2, 0.2, 0.2]},)"
          << R"("density": 1000, "material": "m", "position": [)"
          << 0.3 * (in_layer % 3) + 0.05 * (layer % 2) << ", "
          << 0.3 * (in_layer / 3) + 0.03 * (layer % 3) << ", " << 0.101 + 0.201 * layer
          << R"(], "orientation": {"axis": [0, 0, 1], "angle": )" << 0.2 * layer << "}}";
    }
    out << "]}";
  }
  Scene scene = load_scene(path);
  Simulation sim(std::move(scene.world));
  const StepReport landing = sim.step();
  ASSERT_TRUE(landing.newton.converged);
  EXPECT_GT(sim.energies().min_gap, 0.0);
  EXPECT_GT(sim.energies().contacts, 300);  // the pile has landed
  EXPECT_EQ(landing.landing_restarts, 1);
  std::printf("landing pile: first step %d Newton iterations in %d solves\n",
              landing.newton.iterations, landing.solves);
  EXPECT_LE(landing.newton.iterations, 64);
  for (int n = 1; n < 4; ++n) {
    const StepReport report = sim.step();
    ASSERT_TRUE(report.newton.converged) << "step " << n;
    EXPECT_EQ(report.landing_restarts, 0) << "step " << n;
    EXPECT_GT(sim.energies().min_gap, 0.0) << "step " << n;
  }
}

TEST(Contact, ThousandToOneMassRatioStackHolds) {
  const Scene scene = shipped("mass_ratio_stack.json");
  const Eigen::Vector3d heavy_start = scene.world.bodies[1].position;
  const auto sim = run(scene);
  const double moved = (sim->world().bodies[1].position - heavy_start).norm();
  std::printf("mass ratio: heavy box moved %.3e m\n", moved);
  EXPECT_LT(moved, 1e-3);
  EXPECT_GT(sim->world().bodies[0].position.z(), 0.1 - 1e-4);  // the light box is not crushed
}

TEST(Contact, FastSphereDoesNotTunnelThroughThinWall) {
  const Scene scene = shipped("bullet_wall.json");
  const auto sim = run(scene);
  const RigidBody& bullet = sim->world().bodies[1];
  std::printf("bullet: x = %.5f m, v = %.3f m/s\n", bullet.position.x(), bullet.velocity.x());
  EXPECT_LT(bullet.position.x(), 1.0 - 0.005 - 0.01);  // still on the near side of the wall
}

// Two capsule links whose ends overlap at the ball joint between them: the pair is excluded from
// collision (the scene would otherwise be rejected as overlapping), the rest still collides.
TEST(Contact, JointedBodiesDoNotCollideWithEachOther) {
  const std::string path = ::testing::TempDir() + "/jointed_links.json";
  {
    std::ofstream out(path);
    out << R"({"time_step": 0.01, "steps": 100, "ground": {},
      "bodies": [
        {"name": "a", "shape": {"type": "capsule", "radius": 0.03, "length": 0.2},
         "position": [0, 0, 0.3], "orientation": {"axis": [0, 1, 0], "angle": 1.5707963267948966}},
        {"name": "b", "shape": {"type": "capsule", "radius": 0.03, "length": 0.2},
         "position": [0.24, 0, 0.3], "orientation": {"axis": [0, 1, 0], "angle": 1.5707963267948966}}],
      "joints": [{"type": "ball", "body_a": "a", "point_a": [0, 0, 0.12], "body_b": "b"}]})";
  }
  const auto sim = run(load_scene(path));
  // The chain fell onto the ground and rests there: its contacts are all with the ground.
  EXPECT_GT(sim->energies().contacts, 0);
  for (const BarrierTerm& pair : sim->contacts().barrier_terms(current_poses(sim->world())))
    EXPECT_EQ(pair.bodies[1], kWorld);
  EXPECT_LT(sim->world().bodies[0].position.z(), 0.05);
}

}  // namespace
}  // namespace tumble
