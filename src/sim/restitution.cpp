#include "tumble/sim/restitution.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <utility>

#include "tumble/assert.hpp"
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
  for (const RigidBody& body : world.bodies)
    motions.push_back({body.position, body.R0, body.velocity, body.angular_velocity});
  return motions;
}

namespace {

// One contact row of a struck group, at the step's end.
struct Row {
  int body_a = kWorld;
  int body_b = kWorld;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // from b to a
  Eigen::Vector3d arm_a = Eigen::Vector3d::Zero();    // contact point - centre of mass, m
  Eigen::Vector3d arm_b = Eigen::Vector3d::Zero();
  double restitution = 0.0;
  // Approach speed above which the row makes its pair restitute when a pass finds it approaching,
  // m/s: the threshold plus what gravity alone closes over the impulse time (a resting row, its
  // support impulse taken out, approaches at g τ and must stay inelastic).
  double threshold = 0.0;
  // A struck row's approach speed at the moment of contact, m/s, until its pair is first
  // treated; negative once used or for a row that did not strike.
  double impact_speed = -1.0;
};

// The velocities the stage works on: one 6-vector (v, ω) per body, and the inverse mass.
struct Motion {
  std::vector<Eigen::Vector3d> velocity, angular_velocity;
  std::vector<double> inverse_mass;              // 0 for fixed bodies
  std::vector<Eigen::Matrix3d> inverse_inertia;  // world, at the step's end
  bool moves(int body) const { return body != kWorld && inverse_mass[size_t(body)] > 0.0; }

  // Normal relative velocity of the row's contact point, b to a (positive: separating), m/s.
  double normal_speed(const Row& row) const {
    double speed = 0.0;
    if (moves(row.body_a)) {
      const auto a = size_t(row.body_a);
      speed += row.normal.dot(velocity[a] + angular_velocity[a].cross(row.arm_a));
    }
    if (moves(row.body_b)) {
      const auto b = size_t(row.body_b);
      speed -= row.normal.dot(velocity[b] + angular_velocity[b].cross(row.arm_b));
    }
    return speed;
  }
  // Applies the impulse p n at the contact point to a and -p n to b, N s.
  void apply(const Row& row, double p) {
    if (moves(row.body_a)) {
      const auto a = size_t(row.body_a);
      velocity[a] += p * inverse_mass[a] * row.normal;
      angular_velocity[a] += p * (inverse_inertia[a] * row.arm_a.cross(row.normal));
    }
    if (moves(row.body_b)) {
      const auto b = size_t(row.body_b);
      velocity[b] -= p * inverse_mass[b] * row.normal;
      angular_velocity[b] -= p * (inverse_inertia[b] * row.arm_b.cross(row.normal));
    }
  }
  // The change of row i's normal speed per unit impulse on row j (the Delassus entry J M⁻¹ Jᵀ).
  double coupling(const Row& i, const Row& j) const {
    double w = 0.0;
    auto side = [&](int body, const Eigen::Vector3d& arm_i, const Eigen::Vector3d& arm_j,
                    double sign) {
      if (!moves(body)) return;
      const auto k = size_t(body);
      w += sign * (inverse_mass[k] * i.normal.dot(j.normal) +
                   arm_i.cross(i.normal).dot(inverse_inertia[k] * arm_j.cross(j.normal)));
    };
    // Row i's speed is +(a side) -(b side); an impulse on j pushes j.a along +n, j.b along -n.
    auto sign = [](bool plus_i, bool plus_j) { return plus_i == plus_j ? 1.0 : -1.0; };
    if (i.body_a == j.body_a) side(i.body_a, i.arm_a, j.arm_a, sign(true, true));
    if (i.body_a == j.body_b) side(i.body_a, i.arm_a, j.arm_b, sign(true, false));
    if (i.body_b == j.body_a) side(i.body_b, i.arm_b, j.arm_a, sign(false, true));
    if (i.body_b == j.body_b) side(i.body_b, i.arm_b, j.arm_b, sign(false, false));
    return w;
  }
};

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
inline constexpr int kPairSweeps = 200;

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
    for (size_t j = 0; j < n; ++j)
      W(Eigen::Index(i), Eigen::Index(j)) = motion.coupling(row, *rows[j]);
  }
  if (!approaching) return false;
  for (int sweep = 0; sweep < kPairSweeps; ++sweep) {
    double change = 0.0;
    for (Eigen::Index i = 0; i < Eigen::Index(n); ++i) {
      if (!(W(i, i) > 0.0)) continue;
      const double next = std::max(0.0, p[i] - (speed[i] + W.row(i).dot(p)) / W(i, i));
      change = std::max(change, std::abs(next - p[i]) * W(i, i));
      p[i] = next;
    }
    if (change <= kRestitutionSpeedTolerance) break;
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
  for (size_t i = 0; i < n; ++i) motion.apply(*rows[i], (1.0 + e) * p[Eigen::Index(i)]);
  return true;
}

int find(std::vector<int>& parent, int i) {
  while (parent[size_t(i)] != i) i = parent[size_t(i)] = parent[size_t(parent[size_t(i)])];
  return i;
}

}  // namespace

RestitutionReport apply_restitution(World& world, const std::vector<BodyMotion>& start,
                                    const std::vector<ContactForce>& contacts,
                                    double impulse_time) {
  TUMBLE_ASSERT(start.size() == world.bodies.size(), "one start motion per body");
  RestitutionReport report;
  const size_t bodies = world.bodies.size();
  Motion motion;
  motion.velocity.resize(bodies);
  motion.angular_velocity.resize(bodies);
  motion.inverse_mass.assign(bodies, 0.0);
  motion.inverse_inertia.assign(bodies, Eigen::Matrix3d::Zero());
  for (size_t k = 0; k < bodies; ++k) {
    const RigidBody& body = world.bodies[k];
    motion.velocity[k] = body.velocity;
    motion.angular_velocity[k] = body.angular_velocity;
    if (body.fixed) continue;
    motion.inverse_mass[k] = 1.0 / body.mass;
    motion.inverse_inertia[k] = body.world_inertia(body.R0).inverse();
  }
  auto gravity_on = [&](int body) {
    return motion.moves(body) ? world.gravity : Eigen::Vector3d::Zero();
  };
  auto centre = [&](int body) {
    return body == kWorld ? Eigen::Vector3d::Zero()
                          : Eigen::Vector3d(world.bodies[size_t(body)].position);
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

  // The rows that push (the barrier is active), the struck ones among them, and the groups of
  // bodies they connect.
  std::vector<Row> rows;
  std::vector<double> impulses;  // the barrier's normal impulse of each row over the step, N s
  std::vector<int> parent(bodies);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<char> struck_group(bodies, 0);
  for (const ContactForce& contact : contacts) {
    if (!(contact.normal_force > 0.0)) continue;
    if (!motion.moves(contact.body_a) && !motion.moves(contact.body_b)) continue;
    Row row;
    row.body_a = contact.body_a;
    row.body_b = contact.body_b;
    row.normal = contact.normal;
    row.arm_a = contact.point - centre(contact.body_a);
    row.arm_b = contact.point - centre(contact.body_b);
    row.restitution = pair_restitution(world, contact.body_a, contact.body_b);
    // Gravity's normal relative acceleration (negative: closing) over the step.
    const double closing_gravity =
        row.normal.dot(gravity_on(contact.body_a) - gravity_on(contact.body_b));
    row.threshold =
        world.contact.restitution_threshold + std::max(0.0, -closing_gravity) * impulse_time;
    // The approach speed at the moment of contact: the normal speed at the step's start, plus
    // what gravity added while the gap closed from its start value g₀ to the end's,
    // v² = v₀² - 2 a (g₀ - g) (exact for a body falling onto a fixed one). The material points
    // at the contact point coincide at the end; at the start they were n·(p_a - p_b) apart.
    const auto [pa, ua] = start_point(contact.body_a, contact.point);
    const auto [pb, ub] = start_point(contact.body_b, contact.point);
    const double start_speed = row.normal.dot(ua - ub);
    const double closed = std::max(0.0, row.normal.dot(pa - pb));
    // Only a contact that engages in the step strikes (its gap at the start was at least d̂): a
    // pair that stays within d̂ has the barrier for its spring, and a rebound that cannot leave
    // the barrier's reach would strike again at every step (a resting box of e = 0.5 dropped
    // from 0.2 mm kept bouncing within 1e-4 m at 0.03 m/s).
    const bool engages = contact.gap + closed >= world.contact.activation_distance;
    if (engages && start_speed < 0.0 && row.restitution > 0.0) {
      const double approach =
          std::sqrt(std::max(0.0, start_speed * start_speed - 2.0 * closing_gravity * closed));
      if (approach > world.contact.restitution_threshold) {
        row.impact_speed = approach;
        ++report.impacts;
      }
    }
    if (motion.moves(row.body_a) && motion.moves(row.body_b))
      parent[size_t(find(parent, row.body_a))] = find(parent, row.body_b);
    rows.push_back(row);
    impulses.push_back(contact.normal_force * impulse_time);
  }
  if (report.impacts == 0) return report;
  auto group = [&](const Row& row) {
    return find(parent, motion.moves(row.body_a) ? row.body_a : row.body_b);
  };
  for (const Row& row : rows)
    if (row.impact_speed >= 0.0) struck_group[size_t(group(row))] = 1;

  // The struck groups' rows by body pair, in the order of the contacts, and their bodies'
  // velocities without the barrier's impulses of the step (what they had as they met).
  std::vector<std::vector<Row*>> pairs;
  std::map<std::pair<int, int>, size_t> pair_index;
  for (size_t i = 0; i < rows.size(); ++i) {
    Row& row = rows[i];
    if (!struck_group[size_t(group(row))]) continue;
    motion.apply(row, -impulses[i]);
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

  for (size_t k = 0; k < bodies; ++k) {
    if (!motion.moves(int(k)) || !struck_group[size_t(find(parent, int(k)))]) continue;
    world.bodies[k].velocity = motion.velocity[k];
    world.bodies[k].angular_velocity = motion.angular_velocity[k];
    report.bodies.push_back(static_cast<int>(k));
  }
  return report;
}

}  // namespace tumble
