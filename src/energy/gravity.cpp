#include "tumble/energy/gravity.hpp"

namespace tumble {

double GravityTerm::value(const Poses& poses) const {
  return -mass * gravity.dot(poses[static_cast<size_t>(body)].x);
}

TermDerivatives GravityTerm::derivatives(const Poses&, HessianKind) const {
  TermDerivatives out;
  out.bodies[0] = body;
  out.gradient.head<3>() = -mass * gravity;
  return out;
}

}  // namespace tumble
