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

// Branch switches, chosen by measurement (docs/so3.md): each function is its Taylor series in
// t² for t below its switch and its closed form at and above. Public so that the tests probe the
// switches the library uses (tests/math/test_so3_coefficients.cpp).
inline constexpr double kSwitchA = 1.0;
inline constexpr double kSwitchB = 2.0;
inline constexpr double kSwitchC = 2.5;
inline constexpr double kSwitchD = 3.0;
inline constexpr double kSwitchE = 3.5;
inline constexpr double kSwitchF = 2.5;

// All six at once (shares one sin/cos evaluation); what the derivative formulas use.
struct Coefficients {
  double a, b, c, d, e, f;
};
Coefficients coefficients(double t);

}  // namespace tumble::so3
