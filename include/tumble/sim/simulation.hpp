// One time step as a readable sequence of stages (MuJoCo-style flat data flow):
//   predict -> gather contacts (none yet) -> Newton (assemble, factorise, solve, line search,
//   re-centre) -> update velocities
// Writing output is the caller's stage (io/output_writer), after each step.
#pragma once

#include <Eigen/Core>

#include "tumble/sim/world.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

struct StepReport {
  NewtonResult newton;
  double seconds = 0.0;
};

struct EnergyReport {
  double kinetic = 0.0;
  double gravity = 0.0;
  double spring = 0.0;
  double force = 0.0;  // -F·p of constant forces plus the accumulated work of constant torques
  Eigen::Vector3d linear_momentum = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_momentum = Eigen::Vector3d::Zero();  // about the world origin

  double potential() const { return gravity + spring + force; }
  double total() const { return kinetic + potential(); }
};

class Simulation {
 public:
  explicit Simulation(World world);

  StepReport step();
  const World& world() const { return world_; }
  EnergyReport energies() const;
  int symbolic_analyses() const { return solver_.symbolic_analyses(); }

 private:
  void predict(const Poses& start);
  void update_velocities(const Poses& start, const Poses& end);

  World world_;
  NewtonSystem system_;
  CholmodSolver solver_;
};


}  // namespace tumble
