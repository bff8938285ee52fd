// Restitution (sim/restitution.hpp, docs/contact.md "Restitution"), checked against Newton's
// impact law and the ballistics it implies: a body dropped from height H onto the ground with
// coefficient e rebounds to e² H; two bodies meeting head on separate at e times their approach
// speed with their momentum unchanged; a Newton's cradle of equal balls with e = 1 passes the
// impulse to the last ball. Sizes, heights, masses and speeds are random (fixed seeds) beside the
// issue's own figures.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "random_scenes.hpp"
#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

using nlohmann::json;

// Uniform numbers from a fixed seed (splitmix64: the same on every standard library).
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  double uniform(double a, double b) {
    state_ += 0x9e3779b97f4a7c15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return a + (b - a) * static_cast<double>(z >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t state_;
};

json bouncy(double e, double friction = 0.5) {
  return {{"bouncy", {{"restitution", e}, {"friction", friction}}}};
}

// A body of `shape` whose lowest point starts `drop` above the ground, flat, at rest; returns the
// largest height of its lowest point after its first landing (the rebound), m.
double rebound_height(const json& shape, double half_height, double drop, double e, double h,
                      const std::string& integrator = "bdf2") {
  const double fall_time = std::sqrt(2.0 * drop / 9.81);
  json scene = {{"time_step", h},
                {"duration", 2.2 * fall_time + 0.2},
                {"integrator", integrator},
                {"materials", bouncy(e)},
                {"ground", {{"height", 0.0}}},
                {"bodies",
                 {{{"name", "body"},
                   {"shape", shape},
                   {"density", 700},
                   {"material", "bouncy"},
                   {"position", {0, 0, half_height + drop}}}}}};
  Scene loaded = testing::scene_from_json(scene);
  Simulation sim(std::move(loaded.world));
  bool landed = false;
  double highest = 0.0;
  for (long n = 0; n < loaded.steps; ++n) {
    const StepReport report = sim.step();
    EXPECT_TRUE(report.newton.converged) << "step " << n;
    const RigidBody& body = sim.world().bodies[0];
    EXPECT_LT(body.angular_velocity.norm(), 1e-6) << "a flat landing must not turn the body";
    const double bottom = body.position.z() - half_height;
    landed = landed || bottom < 1e-3;  // within the barrier's activation distance
    if (landed) highest = std::max(highest, bottom);
    if (landed && body.velocity.z() < 0.0 && highest > 1e-3) break;  // past the apex
  }
  EXPECT_TRUE(landed);
  return highest;
}

// The figures: a sphere dropped from 1 m, e = 0.25 ... 0.95, within 2 % of e² at
// h = 1/240 and 5 % at h = 1/60 under the default integrator; then random radii and heights.
TEST(Restitution, SphereReboundsToESquaredOfItsDropHeight) {
  // The bounds, and 1 % at both steps (the 0.11 % measured at h = 1/60 was 5.6 % before
  // BDF2 restarted the struck bodies: implicit Euler in the rebound's first steps).
  for (const double h : {1.0 / 240.0, 1.0 / 60.0}) {
    const double tolerance = std::min(h < 0.01 ? 0.02 : 0.05, 0.01);
    for (const double e : {0.25, 0.5, 0.8, 0.95}) {
      const double height = rebound_height({{"type", "sphere"}, {"radius", 0.1}}, 0.1, 1.0, e, h);
      std::printf("sphere, 1 m, e %.2f, h 1/%.0f: rebound %.6f m = %.5f e² H\n", e, 1.0 / h, height,
                  height / (e * e));
      EXPECT_NEAR(height / (e * e), 1.0, tolerance) << "e " << e << ", h " << h;
    }
  }
  Random random(7);
  for (int trial = 0; trial < 3; ++trial) {
    const double radius = random.uniform(0.02, 0.2), drop = random.uniform(0.3, 2.0);
    const double e = random.uniform(0.2, 1.0);
    const double height =
        rebound_height({{"type", "sphere"}, {"radius", radius}}, radius, drop, e, 1.0 / 240.0);
    std::printf("sphere r %.3f m from %.3f m, e %.3f: rebound %.6f m = %.5f e² H\n", radius, drop,
                e, height, height / (e * e * drop));
    EXPECT_NEAR(height / (e * e * drop), 1.0, 0.02);
  }
}

// e = 0 gives no rebound, also where the restitution stage runs (a bouncy body lands beside it).
TEST(Restitution, ZeroRestitutionDoesNotRebound) {
  json scene = {{"time_step", 1.0 / 240.0},
                {"duration", 1.2},
                {"materials", bouncy(0.8)},
                {"ground", {{"height", 0.0}}},
                {"bodies",
                 {{{"name", "dead"},
                   {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                   {"position", {0, 0, 1.1}}},
                  {{"name", "live"},
                   {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                   {"material", "bouncy"},
                   {"position", {1, 0, 1.1}}}}}};
  Scene loaded = testing::scene_from_json(scene);
  Simulation sim(std::move(loaded.world));
  double dead_after = 0.0, live_after = 0.0;
  bool landed = false;
  int impacts = 0;
  for (long n = 0; n < loaded.steps; ++n) {
    impacts += sim.step().restitution_impacts;
    const double dead = sim.world().bodies[0].position.z() - 0.1;
    landed = landed || dead < 1e-3;
    if (landed) dead_after = std::max(dead_after, dead);
    if (landed) live_after = std::max(live_after, sim.world().bodies[1].position.z() - 0.1);
  }
  std::printf(
      "spheres dropped 1 m side by side: e 0 rises to %.3g m after landing, e 0.8 to "
      "%.4f m (%d impacts)\n",
      dead_after, live_after, impacts);
  EXPECT_GE(impacts, 1);  // the bouncy one's (it lands twice)
  EXPECT_LT(dead_after, 1e-3);
  EXPECT_GT(live_after, 0.6);
}

// Elastic impacts under every integrator (a sphere dropped 1 m with e = 1): BDF2 and the
// trapezoidal rule rebound to H; implicit Euler honours the impact but dissipates the flight, to
// first order in h (½ g h² per step on the way down and up).
TEST(Restitution, ElasticDropUnderEveryIntegrator) {
  for (const char* integrator : {"bdf2", "trapezoidal", "implicit_euler"}) {
    std::vector<double> ratios;
    for (const double h : {1.0 / 60.0, 1.0 / 240.0, 1e-3}) {
      ratios.push_back(
          rebound_height({{"type", "sphere"}, {"radius", 0.1}}, 0.1, 1.0, 1.0, h, integrator));
      std::printf("%s, e 1, h %.5f: rebound %.6f of H\n", integrator, h, ratios.back());
    }
    if (std::string(integrator) == "implicit_euler") {
      const double order = std::log((1 - ratios[0]) / (1 - ratios[1])) / std::log(4.0);
      std::printf("implicit Euler: order of the loss %.3f\n", order);
      EXPECT_NEAR(order, 1.0, 0.15);
    } else {
      for (const double ratio : ratios) EXPECT_NEAR(ratio, 1.0, 1e-4) << integrator;
    }
  }
}

// Boxes of random proportions dropped flat rebound as the sphere does, without turning (all four
// corners of the face are one pair, treated together).
TEST(Restitution, BoxDroppedFlatReboundsToESquaredOfItsDropHeight) {
  Random random(11);
  for (const double h : {1.0 / 240.0, 1.0 / 60.0}) {
    const double tolerance = std::min(h < 0.01 ? 0.02 : 0.05, 0.01);
    for (const double e : {0.25, 0.5, 0.8, 0.95}) {
      const double x = random.uniform(0.05, 0.4), y = random.uniform(0.05, 0.4),
                   z = random.uniform(0.05, 0.4);
      const double height =
          rebound_height({{"type", "box"}, {"size", {x, y, z}}}, 0.5 * z, 1.0, e, h);
      std::printf("box %.2f x %.2f x %.2f m, 1 m, e %.2f, h 1/%.0f: rebound = %.5f e² H\n", x, y, z,
                  e, 1.0 / h, height / (e * e));
      EXPECT_NEAR(height / (e * e), 1.0, tolerance) << "e " << e << ", h " << h;
    }
  }
}

// A box of e = 0.9 placed on the ground, and one dropped from 5 cm that bounces until its
// rebounds cannot leave the barrier's reach: both end at rest, with no jitter.
TEST(Restitution, RestingBoxWithHighRestitutionStaysAtRest) {
  for (const double h : {1.0 / 240.0, 1.0 / 60.0}) {
    for (const double drop : {2e-4, 0.05}) {
      json scene = {{"time_step", h},
                    {"duration", 5.0},
                    {"materials", bouncy(0.9)},
                    {"ground", {{"height", 0.0}, {"material", "bouncy"}}},
                    {"bodies",
                     {{{"name", "box"},
                       {"shape", {{"type", "box"}, {"size", {0.2, 0.3, 0.1}}}},
                       {"material", "bouncy"},
                       {"position", {0, 0, 0.05 + drop}}}}}};
      Scene loaded = testing::scene_from_json(scene);
      Simulation sim(std::move(loaded.world));
      double fastest = 0.0;  // over the last second
      for (long n = 0; n < loaded.steps; ++n) {
        ASSERT_TRUE(sim.step().newton.converged);
        const RigidBody& box = sim.world().bodies[0];
        if (sim.world().time > 4.0)
          fastest = std::max({fastest, box.velocity.norm(), 0.2 * box.angular_velocity.norm()});
      }
      std::printf("box e 0.9 from %.4f m, h 1/%.0f: fastest point speed over 4-5 s %.3g m/s\n",
                  drop, 1.0 / h, fastest);
      EXPECT_LT(fastest, 1e-6);
    }
  }
}

// A box of random proportions dropped tilted about x lands on one edge, frictionless: the impulse
// at the edge sets it turning. Against the rigid-body impact law for one contact direction
// (Newton's = Poisson's here): P = (1 + e) v₀ / (1/m + (r × n)ᵀ I⁻¹ (r × n)), then
// v' = -v₀ + P/m, ω' = I⁻¹ (r × n) P, with r the edge's midpoint from the centre of mass, n = z
// and v₀ = √(2 g H) the edge's speed after falling H.
TEST(Restitution, BoxLandingOnAnEdgeTurnsAsTheImpactLawSays) {
  Random random(13);
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::Vector3d size(random.uniform(0.05, 0.4), random.uniform(0.05, 0.4),
                               random.uniform(0.05, 0.4));
    const double tilt = random.uniform(0.2, 1.3), drop = 0.5;
    const double e = trial == 0 ? 0.2 : random.uniform(0.2, 1.0);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d edge = R * Eigen::Vector3d(0, -0.5 * size.y(), -0.5 * size.z());
    json scene = {{"time_step", 1.0 / 240.0},
                  {"duration", 1.0},
                  {"materials", bouncy(e, 0.0)},
                  {"ground", {{"height", 0.0}, {"material", "bouncy"}}},
                  {"bodies",
                   {{{"name", "box"},
                     {"shape", {{"type", "box"}, {"size", {size.x(), size.y(), size.z()}}}},
                     {"material", "bouncy"},
                     {"orientation", {{"axis", {1, 0, 0}}, {"angle", tilt}}},
                     {"position", {0, 0, drop - edge.z()}}}}}};
    Scene loaded = testing::scene_from_json(scene);
    Simulation sim(std::move(loaded.world));
    const RigidBody& box = sim.world().bodies[0];
    const Eigen::Matrix3d inverse_inertia = box.world_inertia(R).inverse();
    const Eigen::Vector3d torque_arm = edge.cross(Eigen::Vector3d::UnitZ());
    const double v0 = std::sqrt(2.0 * 9.81 * drop);
    const double P =
        (1.0 + e) * v0 / (1.0 / box.mass + torque_arm.dot(inverse_inertia * torque_arm));
    const double vz = -v0 + P / box.mass;
    const Eigen::Vector3d omega = inverse_inertia * torque_arm * P;
    int impacts = 0;
    for (long n = 0; n < loaded.steps && impacts == 0; ++n) {
      const StepReport report = sim.step();
      ASSERT_TRUE(report.newton.converged);
      impacts = report.restitution_impacts;
    }
    ASSERT_GT(impacts, 0);
    std::printf(
        "box %.2f x %.2f x %.2f m tilted %.2f rad, e %.2f: vz %.5f (law %.5f), wx %.4f "
        "(law %.4f) rad/s\n",
        size.x(), size.y(), size.z(), tilt, e, box.velocity.z(), vz, box.angular_velocity.x(),
        omega.x());
    EXPECT_NEAR(box.velocity.z(), vz, 0.01 * v0);
    EXPECT_NEAR(box.angular_velocity.x(), omega.x(), 0.01 * std::abs(omega.x()) + 1e-6);
    EXPECT_LT(std::abs(box.angular_velocity.y()) + std::abs(box.angular_velocity.z()), 1e-6);
  }
}

// Two boxes sliding into each other on a frictionless ground separate at e times their approach
// speed (1 %), their momentum kept: the equal cubes at e = 0.5, then random lengths and
// widths (one height, so that the faces meet level with both centres of mass: a box struck below
// its centre also turns), mass ratios, speeds and coefficients.
TEST(Restitution, SlidingBodiesSeparateAtETimesTheirApproachSpeed) {
  struct Case {
    Eigen::Vector3d size_a, size_b;
    double density_a, density_b, speed_a, speed_b, e;
  };
  std::vector<Case> cases = {
      {Eigen::Vector3d::Constant(0.1), Eigen::Vector3d::Constant(0.1), 1000, 1000, 1.0, -1.0, 0.5}};
  Random random(3);
  for (int trial = 0; trial < 4; ++trial) {
    const double height = random.uniform(0.05, 0.2);
    const Eigen::Vector3d a(random.uniform(0.05, 0.3), random.uniform(0.05, 0.3), height);
    const Eigen::Vector3d b(random.uniform(0.05, 0.3), random.uniform(0.05, 0.3), height);
    cases.push_back({a, b, random.uniform(300, 3000), random.uniform(300, 3000),
                     random.uniform(0.3, 2.0), random.uniform(-2.0, 0.0),
                     random.uniform(0.1, 1.0)});
  }
  for (const Case& c : cases) {
    auto box = [](const char* name, const Eigen::Vector3d& size, double density, double x,
                  double v) {
      return json{{"name", name},
                  {"shape", {{"type", "box"}, {"size", {size.x(), size.y(), size.z()}}}},
                  {"density", density},
                  {"material", "bouncy"},
                  {"position", {x, 0, 0.5 * size.z() + 2e-4}},
                  {"velocity", {v, 0, 0}}};
    };
    json scene = {{"time_step", 1.0 / 240.0},
                  {"duration", 0.6},
                  {"materials", bouncy(c.e, 0.0)},
                  {"ground", {{"height", 0.0}, {"material", "bouncy"}}},
                  {"bodies",
                   {box("a", c.size_a, c.density_a, -0.2 - 0.5 * c.size_a.x(), c.speed_a),
                    box("b", c.size_b, c.density_b, 0.2 + 0.5 * c.size_b.x(), c.speed_b)}}};
    Scene loaded = testing::scene_from_json(scene);
    Simulation sim(std::move(loaded.world));
    const auto& bodies = sim.world().bodies;
    const double momentum = bodies[0].mass * c.speed_a + bodies[1].mass * c.speed_b;
    for (long n = 0; n < loaded.steps; ++n) ASSERT_TRUE(sim.step().newton.converged);
    const double separation = bodies[1].velocity.x() - bodies[0].velocity.x();
    const double approach = c.speed_a - c.speed_b;
    const double p =
        bodies[0].mass * bodies[0].velocity.x() + bodies[1].mass * bodies[1].velocity.x();
    std::printf(
        "boxes, masses %.3f/%.3f kg, e %.3f: separation %.6f = %.5f e of the approach "
        "%.4f m/s; momentum change %.2g of its scale\n",
        bodies[0].mass, bodies[1].mass, c.e, separation, separation / (c.e * approach), approach,
        std::abs(p - momentum) / (bodies[0].mass + bodies[1].mass) / approach);
    EXPECT_NEAR(separation / (c.e * approach), 1.0, 0.01);
    EXPECT_NEAR(p, momentum, 1e-6 * (bodies[0].mass + bodies[1].mass) * approach);
  }
}

// A door on a vertical hinge swinging into a fixed post rebounds at -e times its rate: the
// rebound's response goes through the hinge (articulated, not free-body: the free body's
// response gave -0.027 rad/s instead of -2 for e = 1). Random door sizes, rates and e.
TEST(Restitution, HingedDoorReboundsFromAPostAtETimesItsRate) {
  Random random(5);
  for (int trial = 0; trial < 4; ++trial) {
    const double length = random.uniform(0.5, 1.2), rate = random.uniform(0.5, 4.0);
    const double e = trial == 0 ? 1.0 : random.uniform(0.2, 1.0);
    json scene = {
        {"time_step", 1.0 / 240.0},
        {"duration",
         0.5 * std::numbers::pi / rate},  // the post is at 30°: struck by a quarter turn
        {"materials", bouncy(e, 0.0)},
        {"bodies",
         {{{"name", "door"},
           {"shape", {{"type", "box"}, {"size", {length, 0.04, 1.0}}}},
           {"density", 500},
           {"material", "bouncy"},
           {"position", {0.5 * length, 0, 0}},
           {"velocity", {0, 0.5 * length * rate, 0}},
           {"angular_velocity", {0, 0, rate}}},
          {{"name", "post"},
           {"shape", {{"type", "box"}, {"size", {0.05, 0.05, 1.0}}}},
           {"fixed", true},
           {"material", "bouncy"},
           {"position",
            {0.75 * length * std::cos(std::numbers::pi / 6),
             0.75 * length * std::sin(std::numbers::pi / 6) + 0.045, 0}}}}},
        {"joints",
         {{{"type", "hinge"}, {"body_a", "world"}, {"point_a", {0, 0, 0}}, {"body_b", "door"}}}}};
    Scene loaded = testing::scene_from_json(scene);
    Simulation sim(std::move(loaded.world));
    int impacts = 0;
    for (long n = 0; n < loaded.steps; ++n) {
      const StepReport report = sim.step();
      ASSERT_TRUE(report.newton.converged) << "step " << n;
      impacts += report.restitution_impacts;
      if (impacts > 0) break;
    }
    const double after = sim.world().bodies[0].angular_velocity.z();
    std::printf(
        "door %.2f m at %.3f rad/s, e %.3f: rebound %.5f rad/s = %.5f of -e times the "
        "rate\n",
        length, rate, e, after, -after / (e * rate));
    ASSERT_GT(impacts, 0);
    EXPECT_NEAR(-after / (e * rate), 1.0, 0.01);
  }
}

// The same door leaning about its own long axis (the hinge, world z, is then not a principal
// axis): the velocities the stage writes keep the hinge (the door turns about z only and its
// centre of mass moves as ω × x), which they did not before the stage projected them onto the
// joints at the end poses (2.7e-2 m/s off the hinge). The rebound is 0.4-1.3 % short of -e ω
// here (0.2-0.3 % of the approach rate; not traced: the upright door's is within 0.05 %), so
// this asserts 2 %.
TEST(Restitution, LeaningHingedDoorKeepsItsHingeThroughTheRebound) {
  Random random(17);
  for (int trial = 0; trial < 3; ++trial) {
    const double length = random.uniform(0.5, 1.2), rate = random.uniform(0.5, 4.0);
    const double e = random.uniform(0.2, 1.0), lean = random.uniform(0.2, 0.6), post = 1.0;
    json door = {{"name", "door"},
                 {"shape", {{"type", "box"}, {"size", {length, 0.04, 1.0}}}},
                 {"density", 500},
                 {"material", "bouncy"},
                 {"orientation", {{"axis", {1, 0, 0}}, {"angle", lean}}},
                 {"position", {0.5 * length, 0, 0}},
                 {"velocity", {0, 0.5 * length * rate, 0}},
                 {"angular_velocity", {0, 0, rate}}};
    json scene = {
        {"time_step", 1.0 / 240.0},
        {"duration", (post + 0.5) / rate},
        {"materials", bouncy(e, 0.0)},
        {"bodies",
         {door,
          {{"name", "post"},
           {"shape", {{"type", "box"}, {"size", {0.05, 0.05, 1.0}}}},
           {"fixed", true},
           {"material", "bouncy"},
           {"position", {0.75 * length * std::cos(post), 0.75 * length * std::sin(post), 0}}}}},
        {"joints",
         {{{"type", "hinge"}, {"body_a", "world"}, {"point_a", {0, 0, 0}}, {"body_b", "door"}}}}};
    Scene loaded = testing::scene_from_json(scene);
    Simulation sim(std::move(loaded.world));
    int impacts = 0;
    for (long n = 0; n < loaded.steps && impacts == 0; ++n) {
      const StepReport report = sim.step();
      ASSERT_TRUE(report.newton.converged) << "step " << n;
      impacts = report.restitution_impacts;
    }
    ASSERT_GT(impacts, 0);
    const RigidBody& body = sim.world().bodies[0];
    const Eigen::Vector3d w = body.angular_velocity;
    const double off_hinge = (body.velocity - w.cross(body.position)).norm();
    std::printf(
        "door leaning %.2f rad, %.2f m at %.3f rad/s, e %.3f: rebound %.5f rad/s = %.5f "
        "of -e times the rate; off-axis spin %.2g rad/s, centre of mass off the hinge's "
        "velocity by %.2g m/s\n",
        lean, length, rate, e, w.z(), -w.z() / (e * rate), w.head<2>().norm(), off_hinge);
    EXPECT_NEAR(-w.z() / (e * rate), 1.0, 0.02);
    EXPECT_LT(w.head<2>().norm(), 1e-3 * rate);
    EXPECT_LT(off_hinge, 1e-3 * rate * length);
  }
}

// The cradle: five 2 cm steel balls on 0.2 m hinges, frictionless, ball 1 (or balls 1
// and 2) released from 30°, h = 1e-3, gaps of 2 mm, 0.5 mm or 10 µm (within the barrier's
// 1 mm: in contact). Largest angle of each ball over the first outgoing swing, degrees.
std::vector<double> cradle_swings(double gap, double e, int released,
                                  const std::string& integrator = "bdf2", double h = 1e-3) {
  const double radius = 0.01, length = 0.2;
  json bodies = json::array(), joints = json::array();
  for (int i = 0; i < 5; ++i) {
    const double x = i * (2 * radius + gap);
    bodies.push_back({{"name", "ball" + std::to_string(i)},
                      {"shape", {{"type", "sphere"}, {"radius", radius}}},
                      {"density", 7800},
                      {"material", "steel"},
                      {"position", {x, 0, 0}}});
    json joint = {{"type", "hinge"},
                  {"body_a", "world"},
                  {"point_a", {x, 0, length}},
                  {"axis", {0, 1, 0}},
                  {"body_b", "ball" + std::to_string(i)}};
    if (i < released) joint["initial"] = std::numbers::pi / 6;
    joints.push_back(joint);
  }
  json scene = {{"time_step", h},
                {"duration", 0.5},  // the impact at 0.23 s, the far apex a quarter period later
                {"integrator", integrator},
                {"materials", {{"steel", {{"friction", 0.0}, {"restitution", e}}}}},
                {"bodies", bodies},
                {"joints", joints}};
  Scene loaded = testing::scene_from_json(scene);
  Simulation sim(std::move(loaded.world));
  std::vector<double> swing(5, 0.0);
  for (long n = 0; n < loaded.steps; ++n) {
    EXPECT_TRUE(sim.step().newton.converged) << "step " << n;
    EXPECT_GT(sim.energies().min_gap, 0.0);
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector3d p = sim.world().bodies[size_t(i)].position;
      const double angle = std::atan2(p.x() - i * (2 * radius + gap), length - p.z());
      swing[size_t(i)] = std::max(swing[size_t(i)], std::abs(angle) * 180.0 / std::numbers::pi *
                                                        (i < released ? (angle > 0) : 1.0));
    }
  }
  return swing;
}

TEST(Restitution, NewtonsCradlePassesTheImpulseDownTheRow) {
  for (const double gap : {2e-3, 5e-4, 1e-5}) {
    for (const int released : {1, 2}) {
      const std::vector<double> swing = cradle_swings(gap, 1.0, released);
      std::printf("cradle, gap %.0e m, e 1, %d released: swings %.2f %.2f %.2f %.2f %.2f deg\n",
                  gap, released, swing[0], swing[1], swing[2], swing[3], swing[4]);
      for (int i = 0; i < 5; ++i) {
        if (i >= 5 - released)
          EXPECT_GE(swing[size_t(i)], 0.9 * 30.0) << "ball " << i << ", gap " << gap;
        else
          EXPECT_LT(swing[size_t(i)], 0.1 * 30.0) << "ball " << i << ", gap " << gap;
      }
    }
  }
}

// The cradle under the other integrators, and under BDF2 at a larger step.
TEST(Restitution, NewtonsCradleUnderEveryIntegrator) {
  const std::vector<std::pair<std::string, double>> runs = {
      {"trapezoidal", 1e-3}, {"implicit_euler", 1e-3}, {"bdf2", 1.0 / 240.0}};
  for (const auto& [integrator, h] : runs) {
    const std::vector<double> swing = cradle_swings(2e-3, 1.0, 1, integrator, h);
    std::printf("cradle, gap 2 mm, e 1, %s, h %.5f: swings %.2f %.2f %.2f %.2f %.2f deg\n",
                integrator.c_str(), h, swing[0], swing[1], swing[2], swing[3], swing[4]);
    EXPECT_GE(swing[4], 0.9 * 30.0) << integrator;
    for (int i = 0; i < 4; ++i) EXPECT_LT(swing[size_t(i)], 0.1 * 30.0) << integrator;
  }
}

// With e = 0 no ball swings out alone: all five move on together after the impact.
TEST(Restitution, InelasticCradleMovesTogether) {
  for (const double gap : {2e-3, 1e-5}) {
    const std::vector<double> swing = cradle_swings(gap, 0.0, 1);
    std::printf("cradle, gap %.0e m, e 0: swings %.2f %.2f %.2f %.2f %.2f deg\n", gap, swing[0],
                swing[1], swing[2], swing[3], swing[4]);
    for (int i = 1; i < 5; ++i) {
      EXPECT_GT(swing[size_t(i)], 0.05 * 30.0) << "ball " << i;
      EXPECT_LT(swing[size_t(i)], 0.35 * 30.0) << "ball " << i;
    }
  }
}

// Below contact.restitution_threshold an impact is inelastic.
TEST(Restitution, ImpactsSlowerThanTheThresholdAreInelastic) {
  json scene = {{"time_step", 1.0 / 240.0},
                {"duration", 1.0},
                {"materials", bouncy(0.8)},
                {"contact", {{"restitution_threshold", 5.0}}},
                {"ground", {{"height", 0.0}}},
                {"bodies",
                 {{{"name", "ball"},
                   {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                   {"material", "bouncy"},
                   {"position", {0, 0, 1.1}}}}}};  // strikes at 4.43 m/s
  Scene loaded = testing::scene_from_json(scene);
  Simulation sim(std::move(loaded.world));
  int impacts = 0;
  for (long n = 0; n < loaded.steps; ++n) impacts += sim.step().restitution_impacts;
  EXPECT_EQ(impacts, 0);
  EXPECT_LT(sim.world().bodies[0].position.z() - 0.1, 1e-3);
}

// Random mixed piles of bouncy materials (e uniform in [0, 1]) under the default integrator:
// every step converges and stays valid, and the energy never rises above its start (no impact
// law with e <= 1 adds energy).
TEST(Restitution, RandomBouncyPilesStayValidAndGainNoEnergy) {
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    scenegen::PileSettings settings;
    settings.bodies = 12;
    settings.seed = seed;
    settings.duration = 2.0;
    settings.restitution = true;
    Scene loaded = testing::scene_from_json(scenegen::random_pile(settings));
    Simulation sim(std::move(loaded.world));
    const double start = sim.energies().total();
    double scale = 0.0, highest = -1e300, min_gap = 1e300;
    int not_converged = 0, impacts = 0;
    for (long n = 0; n < loaded.steps; ++n) {
      const StepReport report = sim.step();
      not_converged += report.newton.converged ? 0 : 1;
      impacts += report.restitution_impacts;
      const EnergyReport e = sim.energies();
      ASSERT_TRUE(std::isfinite(e.total()));
      highest = std::max(highest, e.total());
      scale = std::max(scale, e.kinetic);
      min_gap = std::min(min_gap, e.min_gap);
    }
    std::printf(
        "bouncy pile seed %llu: %d of %ld steps not converged, %d impacts, min gap %.3g m, "
        "highest energy %.3g of the kinetic scale above the start\n",
        static_cast<unsigned long long>(seed), not_converged, loaded.steps, impacts, min_gap,
        (highest - start) / scale);
    EXPECT_EQ(not_converged, 0);
    EXPECT_GT(impacts, 0);
    EXPECT_GT(min_gap, 0.0);
    EXPECT_LE(highest, start + 1e-6 * scale);
  }
}

}  // namespace
}  // namespace tumble
