#include "collision/conservative_advancement.hpp"

#include <algorithm>
#include <cmath>

#include "tumble/so3.hpp"

namespace tumble {

BodyPose BodyMotion::at(double s) const {
  BodyPose pose;
  pose.x = x_from + s * dx;
  pose.R0 = R_from;
  pose.omega = s * theta;
  return pose;
}

BodyMotion body_motion(const BodyPose& from, const BodyPose& to) {
  BodyMotion m;
  m.x_from = from.x;
  m.dx = to.x - from.x;
  m.R_from = from.rotation();
  m.theta = so3::log(to.rotation() * m.R_from.transpose());
  return m;
}

double spin_radius(const std::vector<Eigen::Vector3d>& core_offsets, const BodyMotion& motion) {
  const double angle = motion.theta.norm();
  if (angle == 0.0) return 0.0;
  const Eigen::Vector3d axis = motion.theta / angle;
  double rho = 0.0;
  for (const Eigen::Vector3d& offset : core_offsets) {
    const Eigen::Vector3d r = motion.R_from * offset;
    rho = std::max(rho, (r - axis.dot(r) * axis).norm());
  }
  return rho;
}

Eigen::AlignedBox3d swept_bounds(const Eigen::AlignedBox3d& box_from,
                                 const Eigen::AlignedBox3d& box_to, const BodyMotion& motion,
                                 double rho) {
  Eigen::AlignedBox3d ends = box_from.merged(box_to);
  const double stray = motion.theta.norm() * rho;
  ends.min().array() -= stray;
  ends.max().array() += stray;
  Eigen::AlignedBox3d centre;
  centre.extend(motion.x_from);
  centre.extend(motion.x_from + motion.dx);
  centre.min().array() -= rho;
  centre.max().array() += rho;
  return ends.intersection(centre);
}

double conservative_advancement(const std::function<Separation(double)>& separation,
                                const BodyMotion* a, double rho_a, const BodyMotion* b,
                                double rho_b, double min_separation, double t_max) {
  // A body pivoting on a contact keeps its margin while the spin bound |θ|ρ overestimates the
  // approach of the pivot: each advance is only margin/rate, and reaching the end of the step can
  // take thousands of them (about 7,000 for a box landing on a corner). At 200 the step was cut
  // short every time and landings hit contact.max_solves without converging.
  constexpr int kMaxAdvances = 20000;
  constexpr double kStopFraction = 1e-3;
  const Eigen::Vector3d dx_a = a != nullptr ? a->dx : Eigen::Vector3d::Zero();
  const Eigen::Vector3d dx_b = b != nullptr ? b->dx : Eigen::Vector3d::Zero();
  double s = 0.0;
  double stop = 0.0;
  for (int k = 0; k < kMaxAdvances; ++k) {
    const Separation sep = separation(s);
    const double margin = sep.distance - min_separation;
    if (k == 0) {
      if (!(margin > 0.0)) return 0.0;
      stop = kStopFraction * margin;
    }
    // The previous advance guaranteed margin >= 0 on its whole interval; a negative value here
    // is rounding, and s is still the safe end of that interval.
    if (margin <= stop) return s;
    const double rate = std::abs(sep.normal.dot(dx_a - dx_b)) +
                        (a != nullptr ? sep.normal.cross(a->theta).norm() * rho_a : 0.0) +
                        (b != nullptr ? sep.normal.cross(b->theta).norm() * rho_b : 0.0);
    if (rate <= 0.0) return t_max;
    s += margin / rate;
    if (s >= t_max) return t_max;
  }
  return s;
}

}  // namespace tumble
