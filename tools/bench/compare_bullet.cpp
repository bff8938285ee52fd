// Bullet adapter of the engine comparison: btDiscreteDynamicsWorld with the sequential-impulse
// solver, in double precision. Linked only into compare_engines, never into the product.
//
// Settings (docs/benchmarks.md): Bullet's defaults (ERP 0.2, ERP2 0.2, CFM 0, split impulse on
// with threshold -0.04, warm starting) except the solver iterations (given), collision margins
// of 1 mm on boxes and cylinders and 0.1 mm on hulls (shape(), below), no sleeping
// (DISABLE_DEACTIVATION, so nothing is frozen to pass the criteria), restitution 0, and per-body
// friction sqrt(μ) because Bullet multiplies the two bodies' coefficients. One internal step of
// exactly h per call: stepSimulation(h, 0).
#include <LinearMath/btConvexHullComputer.h>
#include <btBulletDynamicsCommon.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "compare_engines.hpp"

namespace compare {

namespace {

btVector3 bt(const Eigen::Vector3d& v) {
  return btVector3(v.x(), v.y(), v.z());
}

btMatrix3x3 bt(const Eigen::Matrix3d& m) {
  return btMatrix3x3(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1),
                     m(2, 2));
}

// Bullet's body frame is the principal frame at the centre of mass: its axes (columns, in the
// shape frame) and moments. A shape whose inertia is diagonal in its own frame (every primitive)
// keeps that frame, so that its Bullet shape is the primitive itself.
struct Frame {
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();
};

Frame principal_frame(const BodySpec& spec) {
  Frame frame;
  const Eigen::Matrix3d& I = spec.inertia;
  const Eigen::Matrix3d off = I - Eigen::Matrix3d(I.diagonal().asDiagonal());
  if (off.norm() <= 1e-12 * I.trace()) {
    frame.moments = I.diagonal();
    return frame;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(I);
  frame.axes = eigen.eigenvectors();
  if (frame.axes.determinant() < 0.0) frame.axes.col(2) *= -1.0;
  frame.moments = eigen.eigenvalues();
  return frame;
}

// Collision margins: 1 mm on boxes and cylinders (Bullet keeps their outer extents and rounds
// their edges by the margin; its default 4 cm would round a 20 cm box visibly). A convex hull's
// margin is added outside its points, so the hull is first shrunk by the margin (each face moved
// inwards along its normal: btConvexHullComputer's `shrink`); with the margin added back its
// faces are the true hull's and its corners are rounded. A corner of half-angle β then lies
// m (1/sin β - 1) inside the true one, which a random hull's sharp corners make large: with
// m = 1 mm, generated hull 195 of the mixed pile of 1,000 landed on a corner 2.5 mm inside the
// ground (at h = 1/960 and 1/1920 alike), so hulls get 0.1 mm. (Drawing the points towards the
// centre of mass instead, by 1 - m / inradius, moved a long hull's far corners in by up to 6 mm.)
constexpr double kMargin = 0.001;     // m
constexpr double kHullMargin = 1e-4;  // m

std::unique_ptr<btCollisionShape> shape(const BodySpec& spec, const Frame& frame) {
  switch (spec.kind) {
    case BodySpec::Kind::box: {
      auto box = std::make_unique<btBoxShape>(bt(Eigen::Vector3d(0.5 * spec.size)));
      box->setMargin(kMargin);
      return box;
    }
    case BodySpec::Kind::sphere:
      return std::make_unique<btSphereShape>(spec.radius);  // all margin
    case BodySpec::Kind::capsule:                           // all margin
      return std::make_unique<btCapsuleShapeZ>(spec.radius, spec.length);
    case BodySpec::Kind::cylinder: {
      auto cylinder = std::make_unique<btCylinderShapeZ>(
          btVector3(spec.radius, spec.radius, 0.5 * spec.length));
      cylinder->setMargin(kMargin);
      return cylinder;
    }
    case BodySpec::Kind::hull: {
      std::vector<double> coordinates;
      for (const Eigen::Vector3d& v : spec.points) {
        const Eigen::Vector3d p = frame.axes.transpose() * (v - spec.center_of_mass);
        coordinates.insert(coordinates.end(), {p.x(), p.y(), p.z()});
      }
      btConvexHullComputer computer;
      const double shrunk =
          computer.compute(coordinates.data(), 3 * sizeof(double),
                           static_cast<int>(spec.points.size()), kHullMargin, 0.0);
      if (!(shrunk > 0.0) || computer.vertices.size() < 4)
        throw std::invalid_argument("a convex hull thinner than Bullet's margin");
      auto shape = std::make_unique<btConvexHullShape>();
      for (int i = 0; i < computer.vertices.size(); ++i)
        shape->addPoint(computer.vertices[i], false);
      shape->recalcLocalAabb();
      shape->setMargin(kHullMargin);
      return shape;
    }
  }
  return nullptr;
}

class BulletEngine final : public Engine {
 public:
  BulletEngine(const SceneSpec& scene, double h, int iterations) : h_(h) {
    configuration_ = std::make_unique<btDefaultCollisionConfiguration>();
    dispatcher_ = std::make_unique<btCollisionDispatcher>(configuration_.get());
    broadphase_ = std::make_unique<btDbvtBroadphase>();
    solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
    world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), broadphase_.get(),
                                                       solver_.get(), configuration_.get());
    world_->setGravity(bt(scene.gravity));
    world_->getSolverInfo().m_numIterations = iterations;
    const double friction = std::sqrt(scene.friction);  // the ground's

    if (scene.ground) {
      shapes_.push_back(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shapes_.back().get());
      info.m_friction = friction;
      info.m_restitution = 0.0;
      ground_ = std::make_unique<btRigidBody>(info);
      world_->addRigidBody(ground_.get());
    }
    for (const BodySpec& spec : scene.bodies) {
      const Frame frame = principal_frame(spec);
      shapes_.push_back(shape(spec, frame));
      btRigidBody::btRigidBodyConstructionInfo info(spec.mass, nullptr, shapes_.back().get(),
                                                    bt(frame.moments));
      info.m_startWorldTransform =
          btTransform(bt(Eigen::Matrix3d(spec.rotation * frame.axes)), bt(spec.position));
      info.m_friction = std::sqrt(spec.friction.value_or(scene.friction));
      info.m_restitution = 0.0;
      bodies_.push_back(std::make_unique<btRigidBody>(info));
      bodies_.back()->setLinearVelocity(bt(spec.velocity));
      bodies_.back()->setAngularVelocity(bt(spec.angular_velocity));
      bodies_.back()->setActivationState(DISABLE_DEACTIVATION);
      world_->addRigidBody(bodies_.back().get());
      axes_.push_back(frame.axes);
    }
    for (const BodySpec& spec : scene.walls) {
      shapes_.push_back(shape(spec, {}));
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shapes_.back().get());
      info.m_startWorldTransform = btTransform(bt(spec.rotation), bt(spec.position));
      info.m_friction = std::sqrt(spec.friction.value_or(scene.friction));
      info.m_restitution = 0.0;
      walls_.push_back(std::make_unique<btRigidBody>(info));
      world_->addRigidBody(walls_.back().get());
    }
    for (const BallJointSpec& spec : scene.joints) {
      if (spec.b < 0) {
        // A world anchor: pivot in A only; Bullet keeps the pivot's initial world position.
        joints_.push_back(
            std::make_unique<btPoint2PointConstraint>(*bodies_[spec.a], bt(spec.point_a)));
      } else {
        joints_.push_back(std::make_unique<btPoint2PointConstraint>(
            *bodies_[spec.a], *bodies_[spec.b], bt(spec.point_a), bt(spec.point_b)));
      }
      world_->addConstraint(joints_.back().get(), /*disableCollisionsBetweenLinkedBodies=*/true);
    }
  }

  ~BulletEngine() override {
    for (auto& joint : joints_) world_->removeConstraint(joint.get());
    for (auto& body : bodies_) world_->removeRigidBody(body.get());
    for (auto& wall : walls_) world_->removeRigidBody(wall.get());
    if (ground_) world_->removeRigidBody(ground_.get());
  }

  void step() override { world_->stepSimulation(h_, 0); }

  void state(std::vector<BodyState>& states) override {
    states.resize(bodies_.size());
    for (std::size_t i = 0; i < bodies_.size(); ++i) {
      const btTransform& t = bodies_[i]->getWorldTransform();
      const btMatrix3x3& basis = t.getBasis();
      Eigen::Matrix3d principal;  // principal frame -> world
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) principal(r, c) = basis[r][c];
      states[i].R = principal * axes_[i].transpose();
      const btVector3& x = t.getOrigin();
      const btVector3& v = bodies_[i]->getLinearVelocity();
      const btVector3& w = bodies_[i]->getAngularVelocity();
      states[i].x = Eigen::Vector3d(x.x(), x.y(), x.z());
      states[i].v = Eigen::Vector3d(v.x(), v.y(), v.z());
      states[i].w = Eigen::Vector3d(w.x(), w.y(), w.z());
    }
  }

 private:
  double h_;
  std::unique_ptr<btDefaultCollisionConfiguration> configuration_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDbvtBroadphase> broadphase_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::unique_ptr<btRigidBody> ground_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
  std::vector<Eigen::Matrix3d> axes_;  // per body: its principal axes in its shape frame
  std::vector<std::unique_ptr<btRigidBody>> walls_;
  std::vector<std::unique_ptr<btPoint2PointConstraint>> joints_;
};

}  // namespace

std::unique_ptr<Engine> make_bullet(const SceneSpec& scene, double h, int iterations) {
  return std::make_unique<BulletEngine>(scene, h, iterations);
}

std::string bullet_version() {
  const int v = btGetVersion();
  return std::to_string(v / 100) + "." + std::to_string(v % 100) +
         (btIsDoublePrecision() ? " (double precision)" : " (single precision)");
}

}  // namespace compare
