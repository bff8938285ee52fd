// The contact stage of a step (docs/contact.md): the barrier on the true geometry inside Newton,
// and the friction lagged at the start of the step.
//
//   begin_step(q_t)     friction terms of the primitive pairs at the step's start: normal force
//                       λ = -m b'(d) there, tangent basis of their normal, material points
//   update(q_k)         at every Newton iterate: the primitive pairs with gap < d̂ at q_k, one
//                       BarrierTerm each (stiffness by the documented rule)
//   value(q)            at every line-search trial: the barrier energy of q's own pairs
//   step_bounds(q, q')  conservative time of impact of the step per group of bodies, so that
//                       every iterate keeps each gap above a tenth of the smallest gap at its
//                       start (a body far from the others is not held back by their contacts)
#pragma once

#include <utility>
#include <vector>

#include "tumble/collision/collision_world.hpp"
#include "tumble/energy/contact.hpp"
#include "tumble/sim/integrator.hpp"
#include "tumble/solver/newton.hpp"

namespace tumble {

struct World;

// A Newton step may close every gap to at most this fraction of the smallest gap (within d̂) at
// its start, as IPC's CCD line search does (an absolute floor would stop a fast body short of
// the equilibrium gap of its barrier, which can be far below any fixed floor).
inline constexpr double kSeparationFloorFraction = 0.1;
// The step is then cut to this fraction of its time of impact, so that it stops short of the
// floor rather than on it.
inline constexpr double kImpactStepFraction = 0.8;

// Bounds of the Aitken factor of the re-lagged normal forces (ContactStage::relag): 1/(1 - s)
// for a lag map of slope s, so [0.1, 4] covers slopes from -9 to 0.75 and keeps a factor
// estimated from two nearly equal residuals from throwing the normal forces far off.
inline constexpr double kMinLagRelaxation = 0.1;
inline constexpr double kMaxLagRelaxation = 4.0;

// What one primitive pair carries at the end of a step (output.forces: contacts.csv).
struct ContactForce {
  int body_a = kWorld;
  int body_b = kWorld;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // midway between the surface points, world
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, from body_b to body_a
  double gap = 0.0;                                   // m
  // N: -m(x) b'(d), the barrier's push along the normal (trapezoidal rule: the step's mean, half
  // the implicit stage's, as contact acts in that stage only).
  double normal_force = 0.0;
  // Total contact force on body_a, world, N: the barrier's normal_force along the normal plus
  // the friction of the pair's lagged term (each friction term goes to the nearest pair of the
  // same two bodies; one whose pair has opened beyond d̂ is a row of its own, normal_force 0).
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
};

class ContactStage final : public ConfigurationTerms {
 public:
  // `base_couplings`: the body pairs of the persistent terms (springs, joints), which every
  // pattern must also cover. World and collision world must outlive the stage.
  ContactStage(const World& world, const CollisionWorld& collision, std::vector<int> dof_block,
               std::vector<std::pair<int, int>> base_couplings);

  // Friction terms of the pairs at `poses` (the start of the implicit stage), slip measured
  // from the stage start (StageState::start_value) over its step τ; written to `friction`.
  void begin_step(const Poses& poses, const StageState& stage, std::vector<FrictionTerm>& friction);
  // Friction lagged again at a solution `poses` of the stage: `friction` (the lag the solve used)
  // becomes the terms of begin_step there, and the result is their normal forces relaxed against
  // those of the lag used by Aitken's dynamic relaxation (docs/contact.md, "Friction"), one per
  // term; empty where they are taken as they are (`first`: the first re-lag of a sequence of
  // solves, where the relaxation's memory starts; or terms that do not correspond to the lag used).
  std::vector<double> relag(const Poses& poses, const StageState& stage, bool first,
                            std::vector<FrictionTerm>& friction);

  void update(const Poses& poses, NewtonSystem& system) override;
  void add_derivatives(const Poses& poses, HessianKind kind, NewtonSystem& system) const override;
  double value(const Poses& poses) const override;
  // The time of impact of every body, the same for the bodies of each group that the Newton
  // system couples or whose swept volumes meet; cut to kImpactStepFraction of it.
  void step_bounds(const Poses& from, const Poses& to, std::vector<double>& factors) override;
  // The trial keeps every exact distance (min_distance) above the floor of the last bound.
  bool admissible(const Poses& trial) const override;
  // Whether the whole move from -> to keeps every pair above the separation floor of `from`:
  // the gaps at `to`, then conservative advancement along the way (the line search's test and
  // bound, for one move). Timed as collision.
  bool clear_path(const Poses& from, const Poses& to) const;
  // Whether every exact distance (min_distance, the measure of EnergyReport::min_gap and of
  // energy.csv's min_gap) is positive at `poses`; cached as admissible's. Timed as collision.
  bool separated(const Poses& poses) const;
  // The pairs within d̂ plus the farthest any point moves from -> to (|Δx| + |θ| × bounding
  // radius, at most the largest bounding radius of a moving body and 10 d̂: farther pairs are
  // left to the time-of-impact bound).
  void gap_rows(const Poses& from, const Poses& to, std::vector<GapRow>& rows) override;
  void row_gaps(const Poses& poses, std::vector<double>& gaps) const override;

  // Barrier terms at `poses` (each pair's gap, normal and stiffness).
  std::vector<BarrierTerm> barrier_terms(const Poses& poses) const;
  // The forces of the pairs at `poses` with the friction terms of the step that ended there.
  // `impulse_share`: IntegrationSettings::implicit_impulse_share of the stage that was solved.
  std::vector<ContactForce> forces(const Poses& poses, double impulse_share,
                                   const std::vector<FrictionTerm>& friction) const;
  // Seconds spent in collision queries (pairs and time of impact) since the last reset.
  double collision_seconds() const override { return collision_seconds_; }
  void reset_collision_seconds() { collision_seconds_ = 0.0; }

 private:
  BarrierTerm barrier_term(const Contact& contact) const;
  // kSeparationFloorFraction of the smallest gap within d̂ at `poses` (of d̂ where none is), m.
  double separation_floor(const Poses& poses) const;
  // Where poses put the bodies (positions and rotations), compared bit for bit: an iterate
  // re-centred by Newton (R0 <- exp(ω) R0, ω <- 0) places its bodies exactly where the line
  // search's accepted trial did, so the queries at that trial answer for the iterate too.
  struct Placements {
    std::vector<Eigen::Vector3d> x;
    std::vector<Eigen::Matrix3d> rotation;
    bool operator==(const Placements&) const = default;
  };
  static Placements placements_of(const Poses& poses);
  // The primitive pairs within d̂ at `poses`; the last answer again when asked at the same
  // placements. A step's solution is asked for by the re-lag, BDF2's stop forces and the next
  // step's lag (scenes/tower_10.json: three of the five queries of a resting step), and each
  // iterate by the line search's last trial.
  const std::vector<Contact>& pairs_at(const Poses& poses) const;
  // The smallest distance between bodies within d̂ at `poses` (d̂ where none is nearer), m; the
  // last answer again at the same placements (the accepted trial's, asked again as the next
  // iterate's separation floor).
  double nearest_distance(const Poses& poses) const;
  // The material contact points of a pair: its closest core points moved onto the surfaces
  // (shape frame; world for kWorld).
  std::pair<PointAttachment, PointAttachment> surface_points(const Contact& contact,
                                                             const Poses& poses) const;
  void build_pattern(const std::vector<std::pair<int, int>>& extra, NewtonSystem& system);
  void lag(const Poses& poses, const StageState& stage, std::vector<FrictionTerm>& friction);

  const World& world_;
  const CollisionWorld& collision_;
  std::vector<int> dof_block_;
  std::vector<BarrierTerm> row_terms_;               // the pairs of the last gap_rows
  std::vector<std::pair<int, int>> base_couplings_;  // persistent terms and the lagged friction
  size_t persistent_couplings_ = 0;
  std::vector<BarrierTerm> terms_;              // at the last update
  std::vector<std::pair<int, int>> couplings_;  // of the last update's pattern
  double floor_ = 0.0;                          // separation floor of the last step bound, m
  // Aitken's relaxation of the re-lagged normal forces: its factor and the last residual
  // (re-lagged minus used normal force per term, N); empty when the last re-lag was taken as is.
  double relaxation_ = 1.0;
  std::vector<double> lag_residual_;
  mutable double collision_seconds_ = 0.0;  // also counted by the const admissible()
  mutable Placements pairs_placements_;     // of the last pairs_at (none yet: no bodies, no pairs)
  mutable std::vector<Contact> pairs_;
  mutable Placements nearest_placements_;  // of the last nearest_distance
  mutable double nearest_ = 0.0;
};

}  // namespace tumble
