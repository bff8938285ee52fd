// WorldBuilder and make_body (sim/world_builder.hpp): a world built in code is the world its scene
// file gives, bit for bit, on generated piles; the builder's invariants checked against
// independent formulas (mass properties of the shape, the state at the centre of mass).
#include "tumble/sim/world_builder.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "random_scenes.hpp"
#include "scene_fixture.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

Eigen::Vector3d vec(const nlohmann::json& v) {
  return Eigen::Vector3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
}

// The generated pile's bodies as BodySettings, mapped here key by key (docs/scenes.md), not by
// the scene reader.
WorldBuilder builder_for(const nlohmann::json& scene) {
  WorldBuilder builder;
  World& world = builder.world();
  world.settings.time_step = scene["time_step"].get<double>();
  world.settings.on_failure = FailurePolicy::continue_;
  world.ground = GroundPlane{};
  const nlohmann::json& materials = scene["materials"];
  world.ground_friction =
      materials[scene["ground"]["material"].get<std::string>()]["friction"].get<double>();
  for (const nlohmann::json& b : scene["bodies"]) {
    BodySettings body;
    body.name = b["name"].get<std::string>();
    const nlohmann::json& shape = b["shape"];
    const std::string type = shape["type"].get<std::string>();
    if (type == "sphere") body.shape = SphereShape{shape["radius"].get<double>()};
    if (type == "box") body.shape = BoxShape{vec(shape["size"])};
    if (type == "capsule")
      body.shape = CapsuleShape{shape["radius"].get<double>(), shape["length"].get<double>()};
    if (type == "cylinder")
      body.shape = CylinderShape{shape["radius"].get<double>(), shape["height"].get<double>()};
    if (type == "convex_hull") {
      std::vector<Eigen::Vector3d> points;
      for (const nlohmann::json& p : shape["points"]) points.push_back(vec(p));
      body.shape = ConvexHullShape{convex_hull(points)};
    }
    if (b.contains("density")) body.density = b["density"].get<double>();
    if (b.contains("position")) body.position = vec(b["position"]);
    if (b.contains("orientation")) {
      const nlohmann::json& q = b["orientation"]["quaternion"];
      // Normalised as docs/scenes.md says, with the reader's rounding (stableNormalize), since
      // the comparison below is bit for bit.
      Eigen::Vector4d wxyz(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                           q[3].get<double>());
      wxyz.stableNormalize();
      body.orientation = Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).toRotationMatrix();
    }
    if (b.contains("velocity")) body.velocity = vec(b["velocity"]);
    if (b.contains("angular_velocity")) body.angular_velocity = vec(b["angular_velocity"]);
    body.fixed = b.value("fixed", false);
    body.friction = materials[b["material"].get<std::string>()]["friction"].get<double>();
    builder.add_body(body);
  }
  return builder;
}

TEST(WorldBuilder, AGeneratedPileBuiltInCodeStepsBitForBitAsItsSceneFile) {
  for (const std::uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    scenegen::PileSettings pile;
    pile.bodies = 10;
    pile.seed = seed;
    const nlohmann::json document = scenegen::random_pile(pile);
    Scene scene = testing::scene_from_json(document);
    World built = builder_for(document).build();
    ASSERT_EQ(built.bodies.size(), scene.world.bodies.size());
    for (size_t i = 0; i < built.bodies.size(); ++i) {
      const RigidBody& a = scene.world.bodies[i];
      const RigidBody& b = built.bodies[i];
      EXPECT_EQ(a.mass, b.mass) << a.name;
      EXPECT_EQ(a.inertia, b.inertia) << a.name;
      EXPECT_EQ(a.position, b.position) << a.name;
      EXPECT_EQ(a.velocity, b.velocity) << a.name;
      EXPECT_EQ(a.friction, b.friction) << a.name;
    }
    EXPECT_EQ(built.terms.gravity.size(), scene.world.terms.gravity.size());
    EXPECT_EQ(built.settings.newton.length_scale, scene.world.settings.newton.length_scale);
    Simulation from_file(std::move(scene.world));
    Simulation in_code(std::move(built));
    for (int step = 0; step < 20; ++step) {
      from_file.step();
      in_code.step();
    }
    const std::vector<BodyState> a = from_file.body_states(), b = in_code.body_states();
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].position, b[i].position) << i;
      EXPECT_EQ(a[i].rotation, b[i].rotation) << i;
      EXPECT_EQ(a[i].velocity, b[i].velocity) << i;
    }
  }
}

TEST(WorldBuilder, MakeBodyPutsItsStateAtTheCentreOfMass) {
  // A hull whose centre of mass is far from its origin, turned, moving and spinning.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 12; ++i) points.emplace_back(0.5 + 0.2 * u(rng), 0.1 * u(rng), 0.3 * u(rng));
  const TriangleMesh hull = convex_hull(points);
  BodySettings settings;
  settings.name = "hull";
  settings.shape = ConvexHullShape{hull};
  settings.density = 700.0;
  settings.position = {1.0, -2.0, 3.0};
  settings.orientation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  settings.velocity = {0.3, 0.0, -1.0};
  settings.angular_velocity = {2.0, -1.0, 0.5};
  const RigidBody body = make_body(settings);
  const MassProperties unit = mesh_mass_properties(hull, 1.0);
  EXPECT_NEAR(body.mass, 700.0 * signed_volume(hull), 1e-12 * body.mass);
  const Eigen::Vector3d arm = settings.orientation * unit.center_of_mass;
  EXPECT_GT(arm.norm(), 0.4);
  EXPECT_TRUE(body.position.isApprox(settings.position + arm, 1e-15));
  EXPECT_TRUE(
      body.velocity.isApprox(settings.velocity + settings.angular_velocity.cross(arm), 1e-15));
  // The builder's attachment of the shape origin is the centre of mass's offset, reversed.
  WorldBuilder builder;
  const int index = builder.add_body(settings);
  EXPECT_TRUE(
      builder.attachment(index, Eigen::Vector3d::Zero()).point.isApprox(-unit.center_of_mass));
  EXPECT_EQ(builder.attachment(kWorld, Eigen::Vector3d(1, 2, 3)).point, Eigen::Vector3d(1, 2, 3));
}

TEST(WorldBuilder, MassInertiaAndNameRulesAreTheScenesRules) {
  BodySettings box;
  box.name = "box";
  box.shape = BoxShape{Eigen::Vector3d(1, 2, 3)};
  EXPECT_DOUBLE_EQ(make_body(box).mass, kDefaultDensity * 6.0);
  box.mass = 3.0;
  const RigidBody scaled = make_body(box);
  EXPECT_DOUBLE_EQ(scaled.mass, 3.0);
  EXPECT_NEAR(scaled.inertia(0, 0), 3.0 * (4.0 + 9.0) / 12.0, 1e-12);  // m (b² + c²) / 12
  box.inertia = Eigen::Vector3d(1, 2, 2.5);
  EXPECT_EQ(make_body(box).inertia, Eigen::Vector3d(1, 2, 2.5).asDiagonal().toDenseMatrix());
  auto field_of = [](const BodySettings& settings) {
    try {
      make_body(settings);
    } catch (const BuildError& e) {
      return e.field();
    }
    return std::string("(accepted)");
  };
  BodySettings bad = box;
  bad.inertia = Eigen::Vector3d(1, 2, 4);  // 4 > 1 + 2
  EXPECT_EQ(field_of(bad), "inertia");
  auto message_of = [](const BodySettings& settings) {
    try {
      make_body(settings);
    } catch (const BuildError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  bad = box;
  bad.density = 500.0;  // and mass
  EXPECT_EQ(field_of(bad), "");
  EXPECT_NE(message_of(bad).find("not both"), std::string::npos) << message_of(bad);
  bad = box;
  bad.fixed = true;
  bad.velocity = {1, 0, 0};
  EXPECT_EQ(field_of(bad), "");
  EXPECT_NE(message_of(bad).find("fixed body cannot have a velocity"), std::string::npos);
  bad = box;
  bad.name = "world";
  EXPECT_EQ(field_of(bad), "name");
  bad.name = "a,b";
  EXPECT_EQ(field_of(bad), "name");
  bad = box;
  bad.mass = -1.0;
  EXPECT_EQ(field_of(bad), "mass");
  WorldBuilder builder;
  builder.add_body(box);
  EXPECT_THROW(builder.add_body(box), BuildError);  // duplicate name
}

TEST(WorldBuilder, BuildAddsGravityAndTheLengthScaleAndRefusesOverlaps) {
  WorldBuilder builder;
  builder.world().ground = GroundPlane{};
  BodySettings ball;
  ball.name = "ball";
  ball.shape = SphereShape{0.25};
  ball.position = {0, 0, 1};
  builder.add_body(ball);
  BodySettings post;
  post.name = "post";
  post.shape = BoxShape{Eigen::Vector3d(0.1, 0.1, 2.0)};
  post.position = {2, 0, 1.001};
  post.fixed = true;
  builder.add_body(post);
  World world = builder.build();
  ASSERT_EQ(world.terms.gravity.size(), 1u);  // the moving ball only
  EXPECT_EQ(world.terms.gravity[0].body, 0);
  EXPECT_EQ(world.terms.gravity[0].gravity, kDefaultGravity);
  EXPECT_EQ(world.settings.newton.length_scale, 0.25);  // the moving ball's radius
  EXPECT_TRUE(builder.world().bodies.empty()) << "the builder is empty after build()";

  // The ball dropped onto the ground in code falls as the scene file's does.
  Simulation simulation(std::move(world));
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(simulation.step().newton.converged);
  EXPECT_LT(simulation.body_states()[0].velocity.z(), -0.9);

  WorldBuilder overlapping;
  ball.position = {0, 0, 0.2};  // into the ground
  overlapping.world().ground = GroundPlane{};
  overlapping.add_body(ball);
  try {
    overlapping.build();
    ADD_FAILURE() << "an overlap was accepted";
  } catch (const BuildError& e) {
    EXPECT_EQ(e.field(), "bodies[0]");
    EXPECT_NE(std::string(e.what()).find("overlaps the ground"), std::string::npos) << e.what();
  }
}

TEST(WorldBuilder, SpringsAndForcesAttachAtShapeFramePoints) {
  // A hull with its centre of mass off its origin, hung from the world by a spring at a vertex.
  WorldBuilder builder;
  BodySettings hull;
  hull.name = "hull";
  hull.shape = ConvexHullShape{convex_hull({{0, 0, 0}, {0.4, 0, 0}, {0, 0.3, 0}, {0, 0, 0.2}})};
  hull.position = {1, 2, 3};
  hull.orientation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).matrix();
  const int body = builder.add_body(hull);
  SpringSettings spring;
  spring.body_a = body;
  spring.point_a = {0.4, 0, 0};  // a vertex, shape frame from the origin
  spring.point_b = {1, 2, 5};    // world
  spring.stiffness = 100.0;
  builder.add_spring(spring);
  const Eigen::Vector3d vertex = hull.position + hull.orientation * spring.point_a;
  EXPECT_NEAR(builder.world().terms.springs[0].rest_length, (vertex - spring.point_b).norm(),
              1e-14);
  EXPECT_NEAR(builder.world().terms.springs[0].length(current_poses(builder.world())),
              (vertex - spring.point_b).norm(), 1e-14);
  ForceSettings push;
  push.body = body;
  push.force = {0, 0, 10};
  push.point = Eigen::Vector3d(0.4, 0, 0);
  builder.add_force(push);
  const RigidBody& rb = builder.world().bodies[0];
  EXPECT_TRUE(builder.world().terms.forces[0].point.isApprox(*push.point - rb.center_of_mass));
  push.point.reset();  // at the centre of mass
  builder.add_force(push);
  EXPECT_EQ(builder.world().terms.forces[1].point, Eigen::Vector3d::Zero());

  BodySettings post;
  post.name = "post";
  post.shape = BoxShape{Eigen::Vector3d::Constant(0.1)};
  post.position = {-3, 0, 0};
  post.fixed = true;
  const int fixed = builder.add_body(post);
  SpringSettings between_fixed;
  between_fixed.body_a = fixed;
  between_fixed.stiffness = 1.0;
  EXPECT_THROW(builder.add_spring(between_fixed), BuildError);  // no moving end
  ForceSettings on_fixed;
  on_fixed.body = fixed;
  try {
    builder.add_force(on_fixed);
    ADD_FAILURE() << "a force on a fixed body was accepted";
  } catch (const BuildError& e) {
    EXPECT_EQ(e.field(), "body");
  }
}

TEST(WorldBuilder, AJointedChainBuiltInCodeStepsAsItsSceneFile) {
  // Two links on hinges about y, the second placed at 0.6 rad by `initial`, with a limit, a PD
  // drive, damping and a motor: written once as a scene file, once as builder calls.
  const nlohmann::json scene = nlohmann::json::parse(R"({
    "time_step": 0.01, "integrator": "implicit_euler",
    "bodies": [
      {"name": "upper", "shape": {"type": "box", "size": [0.6, 0.05, 0.05]}, "position": [0.3, 0, 0]},
      {"name": "lower", "shape": {"type": "capsule", "radius": 0.03, "length": 0.4},
       "orientation": {"axis": [0, 1, 0], "angle": 1.5707963267948966}, "position": [0.85, 0, 0],
       "density": 2500}
    ],
    "joints": [
      {"type": "hinge", "body_a": "world", "body_b": "upper", "axis": [0, 1, 0],
       "motor": {"speed": 1.0, "max_torque": 2.0}},
      {"type": "hinge", "body_a": "upper", "point_a": [0.3, 0, 0], "body_b": "lower",
       "axis": [0, 1, 0], "initial": 0.6, "limit": {"lower": -1.0, "upper": 1.0},
       "drive": {"target": 0.2, "stiffness": 3.0}, "damping": 0.05}
    ]})");
  Scene from_file = testing::scene_from_json(scene);

  WorldBuilder builder;
  builder.world().settings.time_step = 0.01;
  builder.world().settings.integrator = Integrator::implicit_euler;
  BodySettings upper;
  upper.name = "upper";
  upper.shape = BoxShape{Eigen::Vector3d(0.6, 0.05, 0.05)};
  upper.position = {0.3, 0, 0};
  const int a = builder.add_body(upper);
  BodySettings lower;
  lower.name = "lower";
  lower.shape = CapsuleShape{0.03, 0.4};
  lower.orientation = so3::exp(Eigen::Vector3d(0, 1.5707963267948966, 0));
  lower.position = {0.85, 0, 0};
  lower.density = 2500.0;
  const int b = builder.add_body(lower);
  // The scene's "axis" [0, 1, 0]: frame_a is the smallest rotation taking z to it.
  const Eigen::Matrix3d about_y =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY())
          .toRotationMatrix();
  JointSettings shoulder;
  shoulder.type = JointType::hinge;
  shoulder.body_b = a;
  shoulder.frame_a = about_y;
  shoulder.motor = JointSettings::Motor{1.0, 2.0};
  builder.add_joint(shoulder);
  JointSettings elbow;
  elbow.type = JointType::hinge;
  elbow.body_a = a;
  elbow.point_a = {0.3, 0, 0};
  elbow.frame_a = about_y;
  elbow.body_b = b;
  elbow.initial = 0.6;
  elbow.limit = JointSettings::Limit{-1.0, 1.0};
  elbow.drive = JointSettings::Drive{0.2, 3.0};
  elbow.damping = 0.05;
  builder.add_joint(elbow);
  World in_code = builder.build();

  ASSERT_EQ(in_code.terms.joints.size(), 2u);
  EXPECT_EQ(in_code.terms.joint_limits.size(), 1u);
  EXPECT_EQ(in_code.terms.joint_motors.size(), 1u);
  EXPECT_EQ(in_code.terms.joint_springs.size(), 1u);
  Simulation file_simulation(std::move(from_file.world));
  Simulation code_simulation(std::move(in_code));
  // The elbow starts at 0.6 rad in both.
  for (int step = 0; step < 100; ++step) {
    ASSERT_TRUE(file_simulation.step().newton.converged);
    ASSERT_TRUE(code_simulation.step().newton.converged);
  }
  // Not bit for bit: the file records side b's default anchor frame as a quaternion (run.json
  // must load again to the same scene) and reads it back, 1e-16 off the builder's matrix.
  const std::vector<BodyState> x = file_simulation.body_states(), y = code_simulation.body_states();
  for (size_t i = 0; i < x.size(); ++i) {
    EXPECT_LT((x[i].position - y[i].position).norm(), 1e-12) << i;
    EXPECT_LT((x[i].rotation - y[i].rotation).norm(), 1e-12) << i;
    EXPECT_LT((x[i].angular_velocity - y[i].angular_velocity).norm(), 1e-10) << i;
  }
  // ... and the motion is the joints': the elbow's hinge keeps the two links together.
  EXPECT_GT((x[1].position - Eigen::Vector3d(0.85, 0, 0)).norm(), 0.1) << "nothing moved";
}

TEST(WorldBuilder, BadIndicesAndAFailedBuildLeaveTheBuilderUsable) {
  WorldBuilder builder;
  builder.world().ground = GroundPlane{};
  BodySettings ball;
  ball.name = "ball";
  ball.shape = SphereShape{0.1};
  ball.position = {0, 0, 0.05};  // into the ground
  builder.add_body(ball);
  SpringSettings spring;
  spring.body_a = 7;  // no such body
  spring.stiffness = 1.0;
  try {
    builder.add_spring(spring);
    ADD_FAILURE() << "a spring to body 7 of 1 was accepted";
  } catch (const BuildError& e) {
    EXPECT_EQ(e.field(), "body_a");
  }
  JointSettings joint;
  joint.body_a = -3;
  EXPECT_THROW(builder.add_joint(joint), BuildError);
  EXPECT_THROW(builder.build(), BuildError);
  builder.world().bodies[0].position.z() = 0.5;  // corrected, then built again
  const World world = builder.build();
  EXPECT_EQ(world.terms.gravity.size(), 1u) << "a failed build() left its gravity terms behind";
}

}  // namespace
}  // namespace tumble
