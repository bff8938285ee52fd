// All energy terms of one step's incremental potential, stored flat by kind (no virtual
// hierarchy): the Newton solver visits them list by list with for_each_list. The inertia and
// friction terms are rebuilt at every step; every other term keeps its parameters apart from what
// the steps write, its nested `Data` (docs/architecture.md, "Model and per-step data").
#pragma once

#include <vector>

#include "tumble/energy/contact.hpp"
#include "tumble/energy/force.hpp"
#include "tumble/energy/gravity.hpp"
#include "tumble/energy/inertia.hpp"
#include "tumble/energy/joint.hpp"
#include "tumble/energy/spring.hpp"

namespace tumble {

struct EnergyTerms {
  std::vector<InertiaTerm> inertia;  // rebuilt by the prediction of every step
  std::vector<GravityTerm> gravity;
  std::vector<ForceTerm> forces;
  std::vector<SpringTerm> springs;
  std::vector<FrictionTerm> friction;  // lagged: rebuilt at the start of every step
  std::vector<JointConstraintTerm> joints;
  std::vector<JointLimitTerm> joint_limits;
  std::vector<JointMotorTerm> joint_motors;
  std::vector<JointSpringTerm> joint_springs;  // PD drives and joint damping

  // visit(list, skip) for each list of terms in the order above. skip_friction (one entry per
  // friction term, or null): friction terms left out (1), those that Newton's prox step treats
  // itself (solver/friction_kinks.hpp); it is passed with the friction list, null with the others.
  template <class Visitor>
  void for_each_list(Visitor&& visit, const std::vector<char>* skip_friction = nullptr) const {
    visit(inertia, nullptr);
    visit(gravity, nullptr);
    visit(forces, nullptr);
    visit(springs, nullptr);
    visit(friction, skip_friction);
    visit(joints, nullptr);
    visit(joint_limits, nullptr);
    visit(joint_motors, nullptr);
    visit(joint_springs, nullptr);
  }
  // The incremental potential E(q) that Newton minimises: the terms' values summed in the order
  // above (each computed on any thread, threads.hpp).
  double value(const Poses& poses) const;
};

}  // namespace tumble
