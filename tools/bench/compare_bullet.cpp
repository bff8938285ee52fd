// Bullet adapter of the engine comparison: btDiscreteDynamicsWorld with the sequential-impulse
// solver, in double precision. Linked only into compare_engines, never into the product.
//
// Settings (docs/benchmarks.md): Bullet's defaults (ERP 0.2, ERP2 0.2, CFM 0, split impulse on
// with threshold -0.04, warm starting) except the solver iterations (given), collision margins
// of 1 mm on boxes (Bullet keeps a box's outer extents and rounds its edges by the margin; the
// default 4 cm margin would round a 20 cm box visibly), no sleeping (DISABLE_DEACTIVATION, so
// nothing is frozen to pass the criteria), restitution 0, and per-body friction sqrt(μ) because
// Bullet multiplies the two bodies' coefficients. One internal step of exactly h per call:
// stepSimulation(h, 0).
#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <memory>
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
    const double friction = std::sqrt(scene.friction);

    if (scene.ground) {
      shapes_.push_back(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shapes_.back().get());
      info.m_friction = friction;
      info.m_restitution = 0.0;
      ground_ = std::make_unique<btRigidBody>(info);
      world_->addRigidBody(ground_.get());
    }
    for (const BodySpec& spec : scene.bodies) {
      if (spec.kind == BodySpec::Kind::box) {
        auto box = std::make_unique<btBoxShape>(bt(Eigen::Vector3d(0.5 * spec.size)));
        box->setMargin(0.001);
        shapes_.push_back(std::move(box));
      } else {
        shapes_.push_back(std::make_unique<btSphereShape>(spec.radius));
      }
      btRigidBody::btRigidBodyConstructionInfo info(spec.mass, nullptr, shapes_.back().get(),
                                                    bt(spec.inertia));
      info.m_startWorldTransform = btTransform(bt(spec.rotation), bt(spec.position));
      info.m_friction = friction;
      info.m_restitution = 0.0;
      bodies_.push_back(std::make_unique<btRigidBody>(info));
      bodies_.back()->setActivationState(DISABLE_DEACTIVATION);
      world_->addRigidBody(bodies_.back().get());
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
    if (ground_) world_->removeRigidBody(ground_.get());
  }

  void step() override { world_->stepSimulation(h_, 0); }

  void state(std::vector<BodyState>& states) override {
    states.resize(bodies_.size());
    for (std::size_t i = 0; i < bodies_.size(); ++i) {
      const btTransform& t = bodies_[i]->getWorldTransform();
      const btMatrix3x3& basis = t.getBasis();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) states[i].R(r, c) = basis[r][c];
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
