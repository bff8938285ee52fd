#include "tumble/sim/contact_stage.hpp"

#include "math/parallel.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "tumble/sim/world.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Radius of the rounded part of a shape (sphere, capsule): the material contact point lies this
// far from the core point along the contact normal.
double rounding_radius(const RigidBody& body) {
  if (const auto* sphere = std::get_if<SphereShape>(&body.shape)) return sphere->radius;
  if (const auto* capsule = std::get_if<CapsuleShape>(&body.shape)) return capsule->radius;
  return 0.0;
}

}  // namespace

ContactStage::ContactStage(const World& world, const CollisionWorld& collision,
                           std::vector<int> dof_block,
                           std::vector<std::pair<int, int>> base_couplings)
    : world_(world),
      collision_(collision),
      dof_block_(std::move(dof_block)),
      base_couplings_(std::move(base_couplings)),
      persistent_couplings_(base_couplings_.size()) {}

BarrierTerm ContactStage::barrier_term(const Contact& contact) const {
  const ContactSettings& settings = world_.contact;
  auto dynamic_mass = [&](int body) {
    return body == kWorld || world_.bodies[static_cast<size_t>(body)].fixed
               ? 0.0
               : world_.bodies[static_cast<size_t>(body)].mass;
  };
  BarrierTerm term;
  term.bodies = {contact.body_a, contact.body_b};
  term.distance = contact.distance;
  term.radius = contact.radius;
  term.edge_a = contact.edge_a;
  term.edge_b = contact.edge_b;
  term.mollifier_threshold = contact.mollifier_threshold;
  term.multiplicity = contact.multiplicity;
  term.barrier.activation_distance = settings.activation_distance;
  // The stiffness rule of docs/contact.md.
  term.barrier.stiffness =
      settings.barrier_stiffness > 0.0
          ? settings.barrier_stiffness
          : 2.5e-3 * (dynamic_mass(contact.body_a) + dynamic_mass(contact.body_b)) *
                std::max(world_.gravity.norm(), 1.0) / settings.activation_distance;
  return term;
}

ContactStage::Placements ContactStage::placements_of(const Poses& poses) {
  Placements p;
  p.x.reserve(poses.size());
  p.rotation.reserve(poses.size());
  for (const BodyPose& pose : poses) {
    p.x.push_back(pose.x);
    p.rotation.push_back(pose.rotation());
  }
  return p;
}

const std::vector<Contact>& ContactStage::pairs_at(const Poses& poses) const {
  Placements placements = placements_of(poses);
  if (placements == pairs_placements_ && !placements.x.empty()) return pairs_;
  pairs_ = collision_.barrier_pairs(poses, world_.contact.activation_distance);
  pairs_placements_ = std::move(placements);
  return pairs_;
}

double ContactStage::nearest_distance(const Poses& poses) const {
  Placements placements = placements_of(poses);
  if (placements == nearest_placements_ && !placements.x.empty()) return nearest_;
  const double activation = world_.contact.activation_distance;
  nearest_ = std::min(activation, collision_.min_distance(poses, activation));
  nearest_placements_ = std::move(placements);
  return nearest_;
}

std::vector<BarrierTerm> ContactStage::barrier_terms(const Poses& poses) const {
  const std::vector<Contact>& contacts = pairs_at(poses);
  std::vector<BarrierTerm> out;
  out.reserve(contacts.size());
  for (const Contact& c : contacts) out.push_back(barrier_term(c));
  return out;
}

std::pair<PointAttachment, PointAttachment> ContactStage::surface_points(const Contact& contact,
                                                                         const Poses& poses) const {
  PointAttachment a{contact.body_a, contact.point_a};
  PointAttachment b{contact.body_b, contact.point_b};
  double radius_a = 0.0;
  if (contact.body_a != kWorld) {
    const size_t i = static_cast<size_t>(contact.body_a);
    radius_a = std::min(rounding_radius(world_.bodies[i]), contact.radius);
    a.point -= radius_a * (poses[i].rotation().transpose() * contact.normal);
  }
  const double radius_b = contact.radius - radius_a;
  if (contact.body_b != kWorld)
    b.point += radius_b *
               (poses[static_cast<size_t>(contact.body_b)].rotation().transpose() * contact.normal);
  else
    b.point += radius_b * contact.normal;
  return {a, b};
}

std::vector<ContactForce> ContactStage::forces(const Poses& poses, double impulse_share,
                                               const std::vector<FrictionTerm>& friction) const {
  // The trapezoidal rule's contact acts in its implicit half alone: the impulse h F of the step
  // is delivered in the stage τ = h/2, so the mean force of the step is τ/h of the stage's.
  const double mean = impulse_share;
  std::vector<ContactForce> out;
  for (const Contact& contact : pairs_at(poses)) {
    const auto [a, b] = surface_points(contact, poses);
    ContactForce row;
    row.body_a = contact.body_a;
    row.body_b = contact.body_b;
    row.point = 0.5 * (attachment_position(poses, a) + attachment_position(poses, b));
    row.normal = contact.normal;
    row.gap = contact.gap;
    row.normal_force = mean * barrier_term(contact).normal_force(poses);
    row.force = row.normal_force * row.normal;
    out.push_back(row);
  }
  // The pairs of each (body_a, body_b), in order: a friction term adds to the nearest of its own
  // bodies' pairs. (A scan of every pair per term made this quadratic: 79 % of a step of 10,000
  // resting boxes in bench_scaling BM_RestingStacks, 2026-12-24.)
  std::unordered_map<std::uint64_t, std::vector<size_t>> pairs_of;
  auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
           static_cast<std::uint32_t>(b);
  };
  for (size_t i = 0; i < out.size(); ++i) pairs_of[key(out[i].body_a, out[i].body_b)].push_back(i);
  for (const FrictionTerm& term : friction) {
    if (!term.active()) continue;
    const Eigen::Vector3d force = mean * term.force(poses);
    const Eigen::Vector3d where = attachment_position(poses, term.a);
    ContactForce* nearest = nullptr;
    double best = std::numeric_limits<double>::infinity();
    if (const auto found = pairs_of.find(key(term.a.body, term.b.body)); found != pairs_of.end())
      for (size_t i : found->second) {
        const double distance = (out[i].point - where).norm();
        if (distance < best) best = distance, nearest = &out[i];
      }
    if (nearest == nullptr) {
      ContactForce row;
      row.body_a = term.a.body;
      row.body_b = term.b.body;
      row.point = 0.5 * (where + attachment_position(poses, term.b));
      row.normal = term.tangent.col(0).cross(term.tangent.col(1));
      row.gap = row.normal.dot(where - attachment_position(poses, term.b));
      out.push_back(row);
      nearest = &out.back();
    }
    nearest->force += force;
  }
  return out;
}

void ContactStage::build_pattern(const std::vector<std::pair<int, int>>& extra,
                                 NewtonSystem& system) {
  couplings_ = base_couplings_;
  couplings_.insert(couplings_.end(), extra.begin(), extra.end());
  system.build(dof_block_, couplings_);
}

void ContactStage::begin_step(const Poses& poses, const StageState& stage,
                              std::vector<FrictionTerm>& friction) {
  lag(poses, stage, friction);
  lag_residual_.clear();
}

// Re-lagging is a fixed-point iteration λ_{k+1} = T(λ_k) on the normal forces (with the points
// and tangent bases that come with them). Where T' is near -1 it does not converge: on a settled
// generated pile (gen_scene pile --seed 4, BDF2, step 181) two boxes on the ground alternated
// between two lags 3 % apart for all 30 solves of every step, at about 7 Newton iterations each.
// Aitken's Δ² in Irons and Tuck's form (Küttler and Wall, Comput. Mech. 43, 2008) takes
// λ_{k+1} = λ_k + α_k r_k, r_k = T(λ_k) - λ_k, α_k = -α_{k-1} r_{k-1}ᵀ(r_k - r_{k-1}) /
// |r_k - r_{k-1}|²: on a scalar map with slope s it gives α = 1/(1 - s), 1/2 on that cycle, and
// more than 1 where T contracts slowly. It applies only while the terms correspond one to one
// (same count, same bodies in order); otherwise the new lag is taken as it is. The terms keep
// T(λ_k), the barrier forces at the solution, so that the caller judges the lag's consistency
// on them (Simulation::solve) and gives the next solve the relaxed forces.
std::vector<double> ContactStage::relag(const Poses& poses, const StageState& stage, bool first,
                                        std::vector<FrictionTerm>& friction) {
  std::vector<double> used(friction.size());
  std::vector<std::array<int, 2>> used_bodies(friction.size());
  for (size_t i = 0; i < friction.size(); ++i) {
    used[i] = friction[i].normal_force;
    used_bodies[i] = friction[i].bodies();
  }
  lag(poses, stage, friction);
  bool corresponding = friction.size() == used_bodies.size();
  for (size_t i = 0; corresponding && i < friction.size(); ++i)
    corresponding = friction[i].bodies() == used_bodies[i];
  if (!corresponding) {
    lag_residual_.clear();
    return {};
  }
  std::vector<double> residual(used.size());
  for (size_t i = 0; i < used.size(); ++i) residual[i] = friction[i].normal_force - used[i];
  if (first || lag_residual_.size() != residual.size()) {
    relaxation_ = 1.0;  // taken as it is; the memory starts here
    lag_residual_ = std::move(residual);
    return {};
  }
  double along = 0.0, change = 0.0;
  for (size_t i = 0; i < residual.size(); ++i) {
    const double d = residual[i] - lag_residual_[i];
    along += lag_residual_[i] * d;
    change += d * d;
  }
  if (change > 0.0)
    relaxation_ = std::clamp(-relaxation_ * along / change, kMinLagRelaxation, kMaxLagRelaxation);
  std::vector<double> relaxed(used.size());
  for (size_t i = 0; i < used.size(); ++i)
    relaxed[i] = std::max(0.0, used[i] + relaxation_ * residual[i]);
  lag_residual_ = std::move(residual);
  return relaxed;
}

void ContactStage::lag(const Poses& poses, const StageState& stage,
                       std::vector<FrictionTerm>& friction) {
  const auto start = Clock::now();
  const double h = stage.tau;
  auto friction_of = [&](int body) {
    return body == kWorld ? world_.ground_friction
                          : world_.bodies[static_cast<size_t>(body)].friction;
  };
  friction.clear();
  base_couplings_.resize(persistent_couplings_);
  for (const Contact& contact : pairs_at(poses)) {
    const double mu = std::sqrt(friction_of(contact.body_a) * friction_of(contact.body_b));
    const double force = barrier_term(contact).normal_force(poses);
    if (mu <= 0.0 || force <= 0.0) continue;
    FrictionTerm term;
    std::tie(term.a, term.b) = surface_points(contact, poses);
    term.start_separation = stage.start_value([&](const Poses& p) -> Eigen::Vector3d {
      return attachment_position(p, term.a) - attachment_position(p, term.b);
    });
    term.tangent = tangent_basis(contact.normal);
    term.coefficient = mu;
    term.normal_force = force;
    term.slip_distance = world_.contact.slip_speed * h;
    friction.push_back(term);
    base_couplings_.emplace_back(contact.body_a, contact.body_b);
  }
  collision_seconds_ += seconds_since(start);
}

void ContactStage::update(const Poses& poses, NewtonSystem& system) {
  const auto start = Clock::now();
  terms_ = barrier_terms(poses);
  std::vector<std::pair<int, int>> couplings;
  couplings.reserve(terms_.size());
  for (const BarrierTerm& term : terms_) couplings.emplace_back(term.bodies[0], term.bodies[1]);
  collision_seconds_ += seconds_since(start);
  build_pattern(couplings, system);
}

void ContactStage::add_derivatives(const Poses& poses, HessianKind kind,
                                   NewtonSystem& system) const {
  thread_local std::vector<TermDerivatives> buffer;
  parallel_in_order(
      terms_.size(), buffer,
      [&](size_t i, TermDerivatives& d) { d = terms_[i].derivatives(poses, kind); },
      [&](size_t, const TermDerivatives& d) { system.add(d); });  // in pair order
}

double ContactStage::value(const Poses& poses) const {
  // Each pair's term built where its value is taken: the line search needs no list of terms.
  const std::vector<Contact>& contacts = pairs_at(poses);
  return parallel_sum(contacts.size(),
                      [&](size_t i) { return barrier_term(contacts[i]).value(poses); });
}

double ContactStage::separation_floor(const Poses& poses) const {
  return kSeparationFloorFraction * std::max(nearest_distance(poses), 0.0);
}

bool ContactStage::clear_path(const Poses& from, const Poses& to) const {
  const auto start = Clock::now();
  const double floor = separation_floor(from);
  // The end first: one pass over the pairs near `to` rejects a move into contact (most of a
  // landing pile's predictions) before the sweep, whose cost grows with the distance swept.
  const bool clear =
      nearest_distance(to) > floor && collision_.time_of_impact(from, to, floor, true) >= 1.0;
  collision_seconds_ += seconds_since(start);
  return clear;
}

void ContactStage::step_bounds(const Poses& from, const Poses& to, std::vector<double>& factors) {
  const auto start = Clock::now();
  floor_ = separation_floor(from);
  // Per group of bodies (the couplings and the pairs whose swept boxes meet).
  const std::vector<double> times = collision_.times_of_impact(from, to, floor_, &couplings_, true);
  for (size_t i = 0; i < times.size(); ++i) {
    const int block = dof_block_[i];
    if (block < 0) continue;
    factors[static_cast<size_t>(block)] = times[i] < 1.0 ? kImpactStepFraction * times[i] : 1.0;
  }
  collision_seconds_ += seconds_since(start);
}

bool ContactStage::separated(const Poses& poses) const {
  const auto start = Clock::now();
  const bool ok = nearest_distance(poses) > 0.0;
  collision_seconds_ += seconds_since(start);
  return ok;
}

bool ContactStage::admissible(const Poses& trial) const {
  const auto start = Clock::now();
  const bool ok = nearest_distance(trial) > floor_;
  collision_seconds_ += seconds_since(start);
  return ok;
}

void ContactStage::gap_rows(const Poses& from, const Poses& to, std::vector<GapRow>& rows) {
  // Pairs farther than this many activation distances are left to the time-of-impact bound: the
  // pairs traced creeping had gaps of 1e-4 to 1.4e-3 m (d̂ = 1e-3 m), and a longer reach makes
  // a step of h = 4/15 s query every pair of a pile.
  constexpr double kReachInActivationDistances = 10.0;
  const auto start = Clock::now();
  double reach = 0.0, largest_radius = 0.0;
  for (size_t i = 0; i < from.size(); ++i) {
    if (dof_block_[i] < 0) continue;
    const double radius = collision_.bounding_radius(static_cast<int>(i));
    const Eigen::Matrix3d turn = to[i].rotation() * from[i].rotation().transpose();
    reach = std::max(reach, (to[i].x - from[i].x).norm() + so3::log(turn).norm() * radius);
    largest_radius = std::max(largest_radius, radius);
  }
  rows.clear();
  row_terms_.clear();
  const double activation = world_.contact.activation_distance;
  reach = std::min({reach, largest_radius, kReachInActivationDistances * activation});
  for (const Contact& c : collision_.barrier_pairs(from, activation + reach)) {
    row_terms_.push_back(barrier_term(c));
    const BarrierTerm& term = row_terms_.back();
    GapRow row;
    row.bodies = term.bodies;
    row.gap = term.gap(from);
    row.gradient = term.distance.derivatives(from, term.bodies).gradient;
    rows.push_back(row);
  }
  collision_seconds_ += seconds_since(start);
}

void ContactStage::row_gaps(const Poses& poses, std::vector<double>& gaps) const {
  gaps.clear();
  for (const BarrierTerm& term : row_terms_) gaps.push_back(term.gap(poses));
}

}  // namespace tumble
