// The six coefficient functions of t = |w| used by the SO(3) formulas (Panetta, Sec. 3), each
// accurate to full double precision on [0, 2*pi] and beyond. See docs/so3.md for the branches.
//   A = sin t / t                                B = (1 - cos t) / t^2
//   C = (t cos t - sin t) / t^3                  D = (2 cos t - 2 + t sin t) / t^4
//   E = (8 + (t^2 - 8) cos t - 5 t sin t) / t^6  F = (3 t cos t + (t^2 - 3) sin t) / t^5
// They chain: C = A'/t, D = B'/t, E = D'/t, F = -C'/t.
#pragma once

namespace tumble::so3 {

double coefficient_a(double t);
double coefficient_b(double t);
double coefficient_c(double t);
double coefficient_d(double t);
double coefficient_e(double t);
double coefficient_f(double t);

// All six at once (shares one sin/cos evaluation); what the derivative formulas use.
struct Coefficients {
  double a, b, c, d, e, f;
};
Coefficients coefficients(double t);

}  // namespace tumble::so3
