#include "tumble/sim/restitution.hpp"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <utility>

#include "tumble/assert.hpp"
#include "tumble/energy/joint.hpp"
#include "tumble/sim/world.hpp"

namespace tumble {

double pair_restitution(const World& world, int body_a, int body_b) {
  auto of = [&](int body) {
    return body == kWorld ? world.ground_restitution
                          : world.bodies[static_cast<size_t>(body)].restitution;
  };
  return std::max(of(body_a), of(body_b));
}

bool has_restitution(const World& world) {
  return (world.ground && world.ground_restitution > 0.0) ||
         std::ranges::any_of(world.bodies, [](const RigidBody& b) { return b.restitution > 0.0; });
}

std::vector<BodyMotion> body_motions(const World& world) {
  std::vector<BodyMotion> motions;
  motions.reserve(world.bodies.size());
  for (const RigidBody& body : world.bodies) {
    TUMBLE_ASSERT(body.omega.isZero(0.0), "between steps the rotation is R0 (ω re-centred)");
    motions.push_back({body.position, body.R0, body.velocity, body.angular_velocity});
  }
  return motions;
}

void add_barrier_impulses(const World& world, const std::vector<ContactForce>& contacts,
                          double impulse_time, std::vector<Vector6d>& impulses) {
  impulses.resize(world.bodies.size(), Vector6d::Zero());
  for (const ContactForce& contact : contacts) {
    if (!(contact.normal_force > 0.0)) continue;
    const Eigen::Vector3d impulse = contact.normal_force * impulse_time * contact.normal;
    for (const auto& [body, sign] : {std::pair{contact.body_a, 1.0}, {contact.body_b, -1.0}}) {
      if (body == kWorld || world.bodies[size_t(body)].fixed) continue;
      const Eigen::Vector3d arm = contact.point - world.bodies[size_t(body)].position;
      impulses[size_t(body)].head<3>() += sign * impulse;
      impulses[size_t(body)].tail<3>() += sign * arm.cross(impulse);
    }
  }
}

namespace {

// The change of every body's (v, ω) per unit impulse on a row: (body, 6-vector) entries.
using Response = std::vector<std::pair<int, Vector6d>>;

// One pushing contact row at the step's end (every pushing pair, struck or not), its arms taken
// in the step's start configuration (apply_restitution).
struct Row {
  int body_a = kWorld;
  int body_b = kWorld;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // from b to a
  Eigen::Vector3d arm_a = Eigen::Vector3d::Zero();    // contact point - centre of mass, m
  Eigen::Vector3d arm_b = Eigen::Vector3d::Zero();
  double restitution = 0.0;
  // Approach speed above which the row makes its pair restitute when a pass finds it approaching,
  // m/s: contact.restitution_threshold plus the approach that taking the step's barrier impulses
  // out gave the row (a row held at rest against gravity, a spring or a joint stays inelastic).
  double threshold = 0.0;
  // A struck row's approach speed at the moment of contact, m/s, until its pair is first
  // treated; negative once used or for a row that did not strike.
  double impact_speed = -1.0;
  // The response to a unit impulse on the row (Motion::response), computed once: arms, normals
  // and A do not change during the stage.
  std::optional<Response> response;
};

// The velocities the stage works on, and how they respond to an impulse. Bodies that no joint
// holds respond as free bodies (M⁻¹ Jᵀ: two entries). With joints the response is articulated:
// A⁻¹ Jᵀ with A = M + τ² K over every moving body, K the Hessian of the joint constraints and
// engaged limits at their stiffness k = κ m/τ² (Simulation::set_joint_stiffness), so that
// τ² K = κ M makes the constrained directions about 10⁴ times stiffer than the free ones (the
// response's error). The free-body response alone gave a door on a hinge that struck a post at
// 2 rad/s with e = 1 a rebound of -0.027 rad/s: the joint took back the rebound at the next step.
struct Motion {
  std::vector<Eigen::Vector3d> velocity, angular_velocity;
  std::vector<double> inverse_mass;              // 0 for fixed bodies
  std::vector<Eigen::Matrix3d> inverse_inertia;  // world, at the step's end
  std::vector<int> dof;                          // first of the body's 6 DOFs in A; -1: fixed
  std::optional<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>> articulated;  // at the start

  bool moves(int body) const { return body != kWorld && inverse_mass[size_t(body)] > 0.0; }

  // The row's normal speed per unit change of each side's (v, ω): ±(n, arm × n).
  static Vector6d jacobian(const Row& row, bool side_a) {
    Vector6d j;
    const Eigen::Vector3d& arm = side_a ? row.arm_a : row.arm_b;
    j << row.normal, arm.cross(row.normal);
    return side_a ? j : Vector6d(-j);
  }
  // Normal relative velocity of the row's contact point, b to a (positive: separating), m/s.
  double normal_speed(const Row& row) const {
    double speed = 0.0;
    for (const bool side_a : {true, false}) {
      const int body = side_a ? row.body_a : row.body_b;
      if (!moves(body)) continue;
      Vector6d u;
      u << velocity[size_t(body)], angular_velocity[size_t(body)];
      speed += jacobian(row, side_a).dot(u);
    }
    return speed;
  }
  // The change of (v, ω) for generalized impulses (f, τ) on bodies, N s and N m s.
  Response response(const Response& impulses) const {
    Response out;
    if (!articulated) {
      for (const auto& [body, impulse] : impulses) {
        Vector6d change;
        change << inverse_mass[size_t(body)] * impulse.head<3>(),
            inverse_inertia[size_t(body)] * impulse.tail<3>();
        out.emplace_back(body, change);
      }
      return out;
    }
    Eigen::VectorXd stacked = Eigen::VectorXd::Zero(articulated->rows());
    for (const auto& [body, impulse] : impulses) stacked.segment<6>(dof[size_t(body)]) += impulse;
    const Eigen::VectorXd change = articulated->solve(stacked);
    for (size_t k = 0; k < dof.size(); ++k)
      if (dof[k] >= 0) out.emplace_back(int(k), change.segment<6>(dof[k]));
    return out;
  }
  // Per unit impulse on a row.
  Response response(const Row& row) const {
    Response impulses;
    for (const bool side_a : {true, false}) {
      const int body = side_a ? row.body_a : row.body_b;
      if (moves(body)) impulses.emplace_back(body, jacobian(row, side_a));
    }
    return response(impulses);
  }
  // The row's change of normal speed for a response.
  double speed_change(const Row& row, const Response& response) const {
    double change = 0.0;
    for (const auto& [body, delta] : response) {
      if (body == row.body_a) change += jacobian(row, true).dot(delta);
      if (body == row.body_b) change += jacobian(row, false).dot(delta);
    }
    return change;
  }
  void apply(const Response& response, double p) {
    for (const auto& [body, delta] : response) {
      velocity[size_t(body)] += p * delta.head<3>();
      angular_velocity[size_t(body)] += p * delta.tail<3>();
    }
  }
};

using Factor = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>;

// A = M + τ² K (Motion) over the moving bodies at `poses`, factorised; `dof` gets each body's
// first DOF in A (-1: fixed).
void articulate(const World& world, const Poses& poses, double joint_step, std::vector<int>& dof,
                std::optional<Factor>& factor) {
  int size = 0;
  dof.clear();
  for (size_t k = 0; k < world.bodies.size(); ++k)
    dof.push_back(world.bodies[k].fixed ? -1 : std::exchange(size, size + 6));
  std::vector<Eigen::Triplet<double>> entries;
  for (size_t k = 0; k < world.bodies.size(); ++k) {
    if (dof[k] < 0) continue;
    const RigidBody& body = world.bodies[k];
    const int d = dof[k];
    for (int i = 0; i < 3; ++i) entries.emplace_back(d + i, d + i, body.mass);
    const Eigen::Matrix3d inertia = body.world_inertia(poses[k].rotation());
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) entries.emplace_back(d + 3 + i, d + 3 + j, inertia(i, j));
  }
  auto add = [&](const TermDerivatives& t) {
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        if (t.bodies[size_t(a)] == kWorld || t.bodies[size_t(b)] == kWorld) continue;
        const int da = dof[size_t(t.bodies[size_t(a)])];
        const int db = dof[size_t(t.bodies[size_t(b)])];
        if (da < 0 || db < 0) continue;
        for (int i = 0; i < 6; ++i)
          for (int j = 0; j < 6; ++j)
            entries.emplace_back(da + i, db + j,
                                 joint_step * joint_step * t.hessian(6 * a + i, 6 * b + j));
      }
  };
  for (const JointConstraintTerm& joint : world.terms.joints)
    add(joint.derivatives(poses, HessianKind::projected));
  for (const JointLimitTerm& limit : world.terms.joint_limits)
    add(limit.derivatives(poses, HessianKind::projected));
  Eigen::SparseMatrix<double> A(size, size);
  A.setFromTriplets(entries.begin(), entries.end());
  factor.emplace(A);
  TUMBLE_ASSERT(factor->info() == Eigen::Success,
                "M + τ² K is positive definite (K is the projected Hessian)");
}

// One pair's impact by Poisson's hypothesis (Stronge, "Impact Mechanics", 2000, ch. 4): the
// compression impulses P ≥ 0 that stop every approaching row (the LCP: speeds w + W P ≥ 0,
// complementary; W = J M⁻¹ Jᵀ of the pair's rows, projected Gauss-Seidel, which tolerates the
// singular W of a face's four corners), then the restitution impulses e s P. Newton's law row by
// row (each row's speed reversed to e times its own approach) was the first version: on a hull
// meeting a wall at 16 rows of different approach speeds it turned the body and raised the
// kinetic energy from 29.5 J to 112 J. Poisson's impulses change the pair's kinetic energy by
// -(1 - e² s²) ½ Pᵀ W P ≤ 0 (the compression removes ½ Pᵀ W P, complementarity makes the
// restitution's first-order term vanish), and agree with Newton's law for a single row or rows
// of one approach speed. s ≤ 1 scales the rebound from the approach speed of the stage's
// velocities (the step's start plus its whole gravity impulse) to the one at the moment of
// contact (Row::impact_speed).
//
// Gauss-Seidel sweeps per pair: at most kPairSweeps, ending once no impulse changes a row's speed
// by more than kPairSweepTolerance (m/s). A pair has at most a few rows (a face's four corners
// converge in a handful of sweeps); the cap only bounds a degenerate W.
inline constexpr int kPairSweeps = 200;
inline constexpr double kPairSweepTolerance = 1e-12;

// Returns whether the pair was treated (a row approached).
bool treat_pair(const std::vector<Row*>& rows, Motion& motion) {
  const size_t n = rows.size();
  Eigen::MatrixXd W(n, n);
  Eigen::VectorXd speed(n), p = Eigen::VectorXd::Zero(n);
  bool approaching = false, restitutes = false;
  for (size_t i = 0; i < n; ++i) {
    const Row& row = *rows[i];
    speed[Eigen::Index(i)] = motion.normal_speed(row);
    approaching = approaching || speed[Eigen::Index(i)] < -kRestitutionSpeedTolerance;
    restitutes = restitutes || row.impact_speed >= 0.0 || -speed[Eigen::Index(i)] > row.threshold;
  }
  if (!approaching) return false;
  for (size_t j = 0; j < n; ++j) {
    if (!rows[j]->response) rows[j]->response = motion.response(*rows[j]);
    for (size_t i = 0; i < n; ++i)
      W(Eigen::Index(i), Eigen::Index(j)) = motion.speed_change(*rows[i], *rows[j]->response);
  }
  for (int sweep = 0; sweep < kPairSweeps; ++sweep) {
    double change = 0.0;
    for (Eigen::Index i = 0; i < Eigen::Index(n); ++i) {
      if (!(W(i, i) > 0.0)) continue;
      const double next = std::max(0.0, p[i] - (speed[i] + W.row(i).dot(p)) / W(i, i));
      change = std::max(change, std::abs(next - p[i]) * W(i, i));
      p[i] = next;
    }
    if (change <= kPairSweepTolerance) break;
  }
  // The rebound's scale: the struck rows' impact speeds against their approach speeds here,
  // weighted by their compression impulses.
  double impact = 0.0, here = 0.0;
  for (size_t i = 0; i < n; ++i) {
    Row& row = *rows[i];
    if (row.impact_speed < 0.0) continue;
    impact += row.impact_speed * p[Eigen::Index(i)];
    here += std::max(0.0, -speed[Eigen::Index(i)]) * p[Eigen::Index(i)];
    row.impact_speed = -1.0;  // used
  }
  const double scale = here > 0.0 ? std::min(1.0, impact / here) : 1.0;
  // Every row of a pair has the same coefficient (the bodies' materials).
  const double e = restitutes ? rows.front()->restitution * scale : 0.0;
  for (size_t i = 0; i < n; ++i) motion.apply(*rows[i]->response, (1.0 + e) * p[Eigen::Index(i)]);
  return true;
}

int find(std::vector<int>& parent, int i) {
  while (parent[size_t(i)] != i) i = parent[size_t(i)] = parent[size_t(parent[size_t(i)])];
  return i;
}

}  // namespace

RestitutionReport apply_restitution(World& world, const std::vector<BodyMotion>& start,
                                    const std::vector<ContactForce>& contacts,
                                    const std::vector<Vector6d>& barrier_impulses) {
  TUMBLE_ASSERT(start.size() == world.bodies.size(), "one start motion per body");
  TUMBLE_ASSERT(barrier_impulses.size() == world.bodies.size(), "one barrier impulse per body");
  RestitutionReport report;
  const size_t bodies = world.bodies.size();
  Motion motion;
  motion.velocity.resize(bodies);
  motion.angular_velocity.resize(bodies);
  motion.inverse_mass.assign(bodies, 0.0);
  motion.inverse_inertia.assign(bodies, Eigen::Matrix3d::Zero());
  // The stage works in the step's start configuration (arms, inertia), the contact's to within
  // the step's travel before contact: the end configuration has already turned by the spin the
  // inelastic impact gave (0.115 rad for a box landing on an edge at 3.1 m/s, h = 1/240, which
  // put its rebound 0.10 m/s off the impact law). Angular velocities enter and leave it with
  // their angular momentum kept: ω_s = I_s⁻¹ I_e ω_e.
  std::vector<Eigen::Matrix3d> inertia_end(bodies), inertia_start(bodies);
  for (size_t k = 0; k < bodies; ++k) {
    const RigidBody& body = world.bodies[k];
    motion.velocity[k] = body.velocity;
    motion.angular_velocity[k] = body.angular_velocity;
    if (body.fixed) continue;
    inertia_end[k] = body.world_inertia(body.R0);
    inertia_start[k] = body.world_inertia(start[k].rotation);
    motion.inverse_mass[k] = 1.0 / body.mass;
    motion.inverse_inertia[k] = inertia_start[k].inverse();
    motion.angular_velocity[k] =
        motion.inverse_inertia[k] * (inertia_end[k] * body.angular_velocity);
  }
  auto start_centre = [&](int body) {
    return body == kWorld ? Eigen::Vector3d::Zero() : Eigen::Vector3d(start[size_t(body)].position);
  };
  // Where the material point of `body` at the end point p was at the step's start, and its
  // velocity there.
  auto start_point = [&](int body,
                         const Eigen::Vector3d& p) -> std::pair<Eigen::Vector3d, Eigen::Vector3d> {
    if (!motion.moves(body)) return {p, Eigen::Vector3d::Zero()};
    const BodyMotion& s = start[size_t(body)];
    const RigidBody& end = world.bodies[size_t(body)];
    const Eigen::Vector3d arm = s.rotation * end.R0.transpose() * (p - end.position);
    return {s.position + arm, s.velocity + s.angular_velocity.cross(arm)};
  };

  // The rows that push (the barrier is active), and which of them engage in the step.
  std::vector<Row> rows;
  std::vector<double> start_speed, closed;  // per row: v₀ (m/s) and g₀ - g (m)
  std::vector<char> candidate;
  for (const ContactForce& contact : contacts) {
    if (!(contact.normal_force > 0.0)) continue;
    if (!motion.moves(contact.body_a) && !motion.moves(contact.body_b)) continue;
    Row row;
    row.body_a = contact.body_a;
    row.body_b = contact.body_b;
    row.normal = contact.normal;
    row.restitution = pair_restitution(world, contact.body_a, contact.body_b);
    // The material points at the contact point coincide at the end; at the start they were
    // n·(p_a - p_b) apart, with the normal speed v₀.
    const auto [pa, ua] = start_point(contact.body_a, contact.point);
    const auto [pb, ub] = start_point(contact.body_b, contact.point);
    row.arm_a = pa - start_centre(contact.body_a);
    row.arm_b = pb - start_centre(contact.body_b);
    start_speed.push_back(row.normal.dot(ua - ub));
    closed.push_back(std::max(0.0, row.normal.dot(pa - pb)));
    // Only a contact that engages in the step strikes (its gap at the start was at least d̂): a
    // pair that stays within d̂ has the barrier for its spring, and a rebound that cannot leave
    // the barrier's reach would strike again at every step (a resting box of e = 0.5 dropped
    // from 0.2 mm kept bouncing within 1e-4 m at 0.03 m/s).
    const bool engages = contact.gap + closed.back() >= world.contact.activation_distance;
    candidate.push_back(engages && closed.back() > 0.0 && row.restitution > 0.0);
    rows.push_back(row);
  }
  if (std::ranges::none_of(candidate, [](char c) { return c != 0; })) return report;

  // Every body's velocities without the barrier's impulses of the step (what they had as they
  // met), through the joints if there are any; the rows' normal speeds before and after.
  if (!world.terms.joints.empty()) {
    Poses start_poses = current_poses(world);
    for (size_t k = 0; k < bodies; ++k) start_poses[k] = {start[k].position, start[k].rotation};
    articulate(world, start_poses, world.settings.stage_step(), motion.dof, motion.articulated);
  }
  std::vector<double> end_speed(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) end_speed[i] = motion.normal_speed(rows[i]);
  Response removal;
  for (size_t k = 0; k < bodies; ++k)
    if (motion.moves(int(k))) removal.emplace_back(int(k), -barrier_impulses[k]);
  motion.apply(motion.response(removal), 1.0);

  // Struck rows, and the groups of bodies that rows and joints connect.
  const double h = world.settings.time_step;
  std::vector<int> parent(bodies);
  std::iota(parent.begin(), parent.end(), 0);
  for (size_t i = 0; i < rows.size(); ++i) {
    Row& row = rows[i];
    const double free_speed = motion.normal_speed(row);
    // Each row's threshold is raised by the approach that the removal gave it, so that a row the
    // step held at rest (against gravity, a spring, a joint) stays inelastic, and only an approach
    // from a neighbour's impact restitutes.
    row.threshold = world.contact.restitution_threshold + std::max(0.0, end_speed[i] - free_speed);
    if (candidate[i]) {
      // The approach speed at the moment of contact: v₀ plus what the step's other forces added
      // while the gap closed, v² = v₀² - 2 a (g₀ - g) with the normal acceleration a of the
      // free velocities over the step (gravity's -g for a body falling onto a fixed one: exact;
      // 0 for a door on a vertical hinge, where gravity along a leaning face's normal would
      // have put its rebound 1.3 % short).
      const double acceleration = (free_speed - start_speed[i]) / h;
      const double approach = std::sqrt(std::max(
          0.0, std::min(start_speed[i], 0.0) * start_speed[i] - 2.0 * acceleration * closed[i]));
      if (approach > world.contact.restitution_threshold) {
        row.impact_speed = approach;
        ++report.impacts;
      }
    }
    if (motion.moves(row.body_a) && motion.moves(row.body_b))
      parent[size_t(find(parent, row.body_a))] = find(parent, row.body_b);
  }
  if (report.impacts == 0) return report;
  for (const JointConstraintTerm& joint : world.terms.joints) {
    const int a = joint.a.body, b = joint.b.body;
    if (motion.moves(a) && motion.moves(b)) parent[size_t(find(parent, a))] = find(parent, b);
  }
  auto group = [&](const Row& row) {
    return find(parent, motion.moves(row.body_a) ? row.body_a : row.body_b);
  };
  std::vector<char> struck_group(bodies, 0);
  for (const Row& row : rows)
    if (row.impact_speed >= 0.0) struck_group[size_t(group(row))] = 1;
  std::vector<std::vector<Row*>> pairs;
  std::map<std::pair<int, int>, size_t> pair_index;
  for (Row& row : rows) {
    if (!struck_group[size_t(group(row))]) continue;
    const auto key = std::make_pair(row.body_a, row.body_b);
    const auto [found, added] = pair_index.try_emplace(key, pairs.size());
    if (added) pairs.emplace_back();
    pairs[found->second].push_back(&row);
  }

  // Passes over the pairs, each treated while one of its rows approaches, until none does.
  const int cap = kRestitutionBasePasses + kRestitutionPassesPerRow * static_cast<int>(rows.size());
  bool approaching = true;
  for (; approaching && report.passes < cap; ++report.passes) {
    approaching = false;
    for (const std::vector<Row*>& pair : pairs)
      approaching = treat_pair(pair, motion) || approaching;
  }
  report.converged = !approaching;

  // Back to the end configuration (angular momentum kept). With joints the velocities are then
  // projected onto the joints at the end poses, u ← A_e⁻¹ M_e u (the constrained components
  // shrink by 1/(1 + κ)): the stage's increments satisfy the joints at the start poses, and a
  // door tilted off its principal axes left its hinge at 2.7e-2 m/s (the next step took it back,
  // its rebound 0.9968 of -e ω instead of 1.0002).
  std::vector<int> in_group;
  for (size_t k = 0; k < bodies; ++k) {
    if (!motion.moves(int(k)) || !struck_group[size_t(find(parent, int(k)))]) continue;
    in_group.push_back(int(k));
    world.bodies[k].velocity = motion.velocity[k];
    world.bodies[k].angular_velocity =
        inertia_end[k].inverse() * (inertia_start[k] * motion.angular_velocity[k]);
  }
  if (motion.articulated) {
    std::vector<int> dof;
    std::optional<Factor> end;
    articulate(world, current_poses(world), world.settings.stage_step(), dof, end);
    Eigen::VectorXd momentum = Eigen::VectorXd::Zero(end->rows());
    for (size_t k = 0; k < bodies; ++k) {
      if (dof[k] < 0) continue;
      const RigidBody& body = world.bodies[k];
      momentum.segment<3>(dof[k]) = body.mass * body.velocity;
      momentum.segment<3>(dof[k] + 3) = inertia_end[k] * body.angular_velocity;
    }
    const Eigen::VectorXd projected = end->solve(momentum);
    for (const int k : in_group) {
      world.bodies[size_t(k)].velocity = projected.segment<3>(dof[size_t(k)]);
      world.bodies[size_t(k)].angular_velocity = projected.segment<3>(dof[size_t(k)] + 3);
    }
  }
  report.bodies = in_group;
  return report;
}

}  // namespace tumble
