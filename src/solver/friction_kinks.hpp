// Proximal Newton steps for the friction contacts at their kink.
//
// Why. The lagged friction D = μλ f0(|u|) (energy/contact.hpp) is smooth only within
// ε = ε_v h of zero slip: 1.7e-7 m at the default ε_v = 1e-5 m/s and h = 1/60. Outside, its
// Hessian has no curvature along the slip, so for a contact that must stick (or reverse) the
// Newton model sees only the inertia along the slip: the step overshoots zero slip by about
// μλ h²/m and the next one crosses back. Measured on random piles (issue 11): 2-cycles of
// 0.2-1 rad steps cut to 1/64-1/256 by the line search or by the time-of-impact bound for all
// 50 iterations; the worst case is a light body under a heavy one (μλ is the heavy body's
// weight, the curvature the light body's inertia). Majorising |u| instead (IRLS, curvature
// μλ/|u| along the slip) converges, but linearly at the rate (applied force)/μλ, which is
// close to 1 at a contact near its friction bound: 46 -> 41 non-converged steps of 60 on a
// 12-body pile.
//
// What. For the flagged contacts the step is the proximal Newton step (J. D. Lee, Y. Sun,
// M. A. Saunders, "Proximal Newton-type methods for minimizing composite functions", SIAM J.
// Optim. 24, 2014): the quadratic model of every other term plus the exact Coulomb term
// μλ_i |u_i + J_i d| of each flagged contact, minimised exactly. With H and g the Hessian and
// gradient without the flagged terms, d = -H⁻¹(g + Jᵀf), and the contact forces f solve the dual
//     min_f ½ fᵀ W f - fᵀ b  subject to |f_i| <= μλ_i,   W = J H⁻¹ Jᵀ,  b = u + J (-H⁻¹ g)
// (W is the Delassus operator of the flagged contacts, as in the contact solvers of MuJoCo and
// Bullet), solved by exact block coordinate descent, one 2x2 trust-region subproblem per contact
// (Moré & Sorensen's secular equation). The step lands a sticking contact at zero slip up to the
// linearisation error of u(q), which falls quadratically with the step, so the contact enters its
// smooth zone, where the exact Hessian takes over. Outside its zone a contact's Coulomb term has
// the value and gradient of D, so a fixed point of the prox step is a stationary point of E, and
// d is a descent direction of E (Lee et al., Prop. 2.4).
//
// Which. A contact is flagged for the rest of the solve when its slip reverses between iterates
// (u_k · u_{k-1} < 0) or when a Newton direction would reverse it (to first order); a flagged
// contact within its smooth zone is left to the exact Hessian.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/delassus.hpp"
#include "tumble/energy/contact.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

// The handled contacts of a prox step, for the gap-limited direction (newton.hpp), which solves
// their friction and the gaps' constraints in one dual (solver/contact_dual.hpp).
struct ProxContacts {
  std::vector<ConstraintRow> rows;  // two per contact: the rows of its slip Jacobian J
  std::vector<double> bounds;       // μλ per contact
  std::vector<double> compliances;  // ε/μλ per contact, the prox dual's smoothing
  Eigen::VectorXd slips;            // u per contact (two entries each)
  Eigen::VectorXd forces;           // the prox step's forces f: d = -H⁻¹ (g + Jᵀ f)
};

class FrictionKinks {
 public:
  // Starts a solve: no contact flagged.
  void begin(const std::vector<FrictionTerm>& friction);
  // At an iterate: flags the contacts whose slip reversed since the previous iterate, and sets
  // which flagged contacts are outside their smooth zone (handled()).
  void observe(const std::vector<FrictionTerm>& friction, const Poses& poses);
  // Flags the contacts outside their zone whose slip the direction d would reverse to first
  // order; true if handled() changed (the system must then be assembled again). `poses` are
  // those of the last observe().
  bool flag_reversals(const std::vector<FrictionTerm>& friction, const Poses& poses,
                      const NewtonSystem& system, const Eigen::VectorXd& d);

  // Hands every contact back to the exact Hessian for this iterate (flags are kept).
  void release();

  // Per friction term: 1 if the prox step treats it (the system is assembled without it).
  const std::vector<char>& handled() const { return handled_; }
  bool any_handled() const { return handled_count_ > 0; }

  // Given d = -H⁻¹ g of the system assembled without the handled contacts (factorised in
  // `solver`), replaces d by the prox step and adds the handled contacts' gradient to
  // `gradient`, which becomes the gradient of E. False, with d and `gradient` unchanged and
  // nothing formed, where a group of the handled contacts (two rows each) is above the bounds of
  // solver/delassus.hpp; the caller then takes the Newton step of the whole system. `kept`, if
  // given, receives the handled contacts and their forces.
  bool prox_step(const std::vector<FrictionTerm>& friction, const Poses& poses,
                 const NewtonSystem& system, CholmodSolver& solver, Eigen::VectorXd& d,
                 Eigen::VectorXd& gradient, ProxContacts* kept = nullptr) const;

 private:
  std::vector<char> flagged_;
  std::vector<char> handled_;
  std::vector<Eigen::Vector2d> last_slip_;
  std::vector<char> has_last_slip_;
  int handled_count_ = 0;
};

// The dual of the prox step: min ½ fᵀ W f - fᵀ b over forces f_i ∈ R² with |f_i| <= bounds[i]
// (W symmetric positive definite, 2m x 2m), by exact block coordinate descent from `f`. Exposed
// for tests.
Eigen::VectorXd solve_friction_dual(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                                    const std::vector<double>& bounds, Eigen::VectorXd f);

}  // namespace tumble
