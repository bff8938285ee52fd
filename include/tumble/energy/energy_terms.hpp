// All energy terms of one step's incremental potential, stored flat by kind (no virtual
// hierarchy): the Newton solver visits them with for_each. The inertia and friction terms are
// rebuilt at every step; every other term keeps its parameters apart from what the steps write,
// its nested `Data` (docs/architecture.md, "Model and per-step data").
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

  // skip_friction (one entry per friction term, or null): friction terms left out, those that
  // Newton's prox step treats itself (solver/friction_kinks.hpp).
  template <class Visitor>
  void for_each(Visitor&& visit, const std::vector<char>* skip_friction = nullptr) const {
    for (const InertiaTerm& term : inertia) visit(term);
    for (const GravityTerm& term : gravity) visit(term);
    for (const ForceTerm& term : forces) visit(term);
    for (const SpringTerm& term : springs) visit(term);
    for (size_t i = 0; i < friction.size(); ++i)
      if (skip_friction == nullptr || (*skip_friction)[i] == 0) visit(friction[i]);
    for (const JointConstraintTerm& term : joints) visit(term);
    for (const JointLimitTerm& term : joint_limits) visit(term);
    for (const JointMotorTerm& term : joint_motors) visit(term);
    for (const JointSpringTerm& term : joint_springs) visit(term);
  }

  // The incremental potential E(q) that Newton minimises.
  double value(const Poses& poses) const {
    double total = 0.0;
    for_each([&](const auto& term) { total += term.value(poses); });
    return total;
  }
};

}  // namespace tumble
