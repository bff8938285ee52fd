// The six coefficient functions of t = |w| (Panetta, "Optimizing over SO(3)", Sec. 1-3).
//
// Each function has two branches, its switch chosen by measurement (docs/so3.md):
//   t <  kSwitchX: its Taylor series in t^2, by Horner. The closed forms cancel catastrophically
//                  for small t (C loses ~3 eps/t^2, D ~6 eps/t^4, F ~90 eps/t^4, E ~500 eps/t^6),
//                  so each series is used as far out as it is more accurate than the closed form.
//                  The series alternate, so their rounding error grows with t; the switch is
//                  where the two error curves cross. Each series is truncated where its first
//                  omitted term is below 2^-56 |X| at the switch (< 1/16 ulp).
//   t >= kSwitchX: the closed form, from one sin/cos pair of t.
// Measured against exact values at 3176 points of [0, 2 pi] (tests/data): relative error at most
// 2.7 eps for A..E and 5.3 eps for F (next to its root), and, within 0.1 of the roots of C and F,
// at most 1.1 eps of the function's local magnitude. The tables come from
// tools/gen_so3_coefficients.py --cpp.
#include "tumble/so3_coefficients.hpp"

#include <array>
#include <cmath>
#include <cstddef>

namespace tumble::so3 {
namespace {

// Horner evaluation of sum_n c[n] x^n, with x = t^2.
template <std::size_t N>
double horner(const std::array<double, N>& c, double x) {
  double result = c[N - 1];
  for (std::size_t n = N - 1; n-- > 0;) result = result * x + c[n];
  return result;
}

// Taylor coefficients in t^2; c_n is the coefficient of t^(2n):
//   A: (-1)^n / (2n+1)!                    B: (-1)^n / (2n+2)!
//   C: (-1)^(n+1) (2n+2) / (2n+3)!         D: (-1)^(n+1) (2n+2) / (2n+4)!
//   E: (-1)^n (2n+4)(2n+2) / (2n+6)!       F: (-1)^(n+1) (2n+4)(2n+2) / (2n+5)!
// (C = A'/t, D = B'/t, E = D'/t, F = -C'/t term by term.) The first two terms of each are the
// note's Sec. 3 expansions.
constexpr std::array<double, 9> kSeriesA = {
    1.0,                     // 1
    -0.16666666666666666,    // -1/6
    0.008333333333333333,    // 1/120
    -0.0001984126984126984,  // -1/5040
    2.7557319223985893e-06,  // 1/362880
    -2.505210838544172e-08,  // -1/39916800
    1.6059043836821613e-10,  // 1/6227020800
    -7.647163731819816e-13,  // -1/1307674368000
    2.8114572543455206e-15,  // 1/355687428096000
};
constexpr std::array<double, 12> kSeriesB = {
    0.5,                      // 1/2
    -0.041666666666666664,    // -1/24
    0.001388888888888889,     // 1/720
    -2.48015873015873e-05,    // -1/40320
    2.755731922398589e-07,    // 1/3628800
    -2.08767569878681e-09,    // -1/479001600
    1.1470745597729725e-11,   // 1/87178291200
    -4.779477332387385e-14,   // -1/20922789888000
    1.5619206968586225e-16,   // 1/6402373705728000
    -4.110317623312165e-19,   // -1/2432902008176640000
    8.896791392450574e-22,    // 1/1124000727777607680000
    -1.6117375710961184e-24,  // -1/620448401733239439360000
};
constexpr std::array<double, 13> kSeriesC = {
    -0.3333333333333333,      // -1/3
    0.03333333333333333,      // 1/30
    -0.0011904761904761906,   // -1/840
    2.2045855379188714e-05,   // 1/45360
    -2.505210838544172e-07,   // -1/3991680
    1.9270852604185937e-09,   // 1/518918400
    -1.0706029224547743e-11,  // -1/93405312000
    4.498331606952833e-14,    // 1/22230464256000
    -1.4797143443923793e-16,  // -1/6758061133824000
    3.9145882126782523e-19,   // 1/2554547108585472000
    -8.509974375387505e-22,   // -1/1175091669949317120000
    1.5472680682522736e-24,   // 1/646300418472124416000000
    -2.387759364586842e-27,   // -1/418802671169936621568000000
};
constexpr std::array<double, 13> kSeriesD = {
    -0.08333333333333333,     // -1/12
    0.005555555555555556,     // 1/180
    -0.00014880952380952382,  // -1/6720
    2.204585537918871e-06,    // 1/453600
    -2.08767569878681e-08,    // -1/47900160
    1.376489471727567e-10,    // 1/7264857600
    -6.691268265342339e-13,   // -1/1494484992000
    2.499073114973796e-15,    // 1/400148356608000
    -7.398571721961897e-18,   // -1/135161222676480000
    1.7793582784901146e-20,   // 1/56200036388880384000
    -3.54582265641146e-23,    // -1/28202200078783610880000
    5.951031031739514e-26,    // 1/16803810880275234816000000
    -8.527712016381578e-29,   // -1/11726474792758225403904000000
};
constexpr std::array<double, 14> kSeriesE = {
    0.011111111111111112,     // 1/90
    -0.0005952380952380953,   // -1/1680
    1.3227513227513228e-05,   // 1/75600
    -1.670140559029448e-07,   // -1/5987520
    1.376489471727567e-09,    // 1/726485760
    -8.029521918410807e-12,   // -1/124540416000
    3.498702360963315e-14,    // 1/28582025472000
    -1.1837714755139035e-16,  // -1/8447576417280000
    3.2028449012822063e-19,   // 1/3122224243826688000
    -7.091645312822921e-22,   // -1/1410110003939180544000
    1.309226826982693e-24,    // 1/763809585467056128000000
    -2.046650883931579e-27,   // -1/488603116364926058496000000
    2.744550993777979e-30,    // 1/364358323917844860764160000000
    -3.192328234077984e-33,   // -1/313250996349635154960973824000000
};
constexpr std::array<double, 12> kSeriesF = {
    -0.06666666666666667,     // -1/15
    0.004761904761904762,     // 1/210
    -0.00013227513227513228,  // -1/7560
    2.0041686708353374e-06,   // 1/498960
    -1.9270852604185938e-08,  // -1/51891840
    1.284723506945729e-10,    // 1/7783776000
    -6.297664249733966e-13,   // -1/1587890304000
    2.367542951027807e-15,    // 1/422378820864000
    -7.046258782820854e-18,   // -1/141919283810304000
    1.701994875077501e-20,    // 1/58754583497465856000
    -3.403989750155002e-23,   // -1/29377291748732928000000
    5.73062247500842e-26,     // 1/17450111298747359232000000
};

// Below this every function is on its series branch and no trigonometry is needed.
constexpr double kSwitchMin = kSwitchA;
static_assert(kSwitchMin <= kSwitchB && kSwitchMin <= kSwitchC && kSwitchMin <= kSwitchD &&
              kSwitchMin <= kSwitchE && kSwitchMin <= kSwitchF);

// Closed forms, for t >= the function's switch (t >= 1), with s = sin t, c = cos t, t2 = t^2.
double closed_a(double t, double s) {
  return s / t;
}

// B = (1 - cos t)/t^2. Where cos t >= 0 (t >= 3 pi/2 on this branch) 1 - cos t cancels as
// t -> 2 pi, where B has a double root; 1 - cos t = sin^2 t / (1 + cos t) keeps full relative
// accuracy there, because sin t is accurate to the ulp at every double, also next to 2 pi.
double closed_b(double t2, double s, double c) {
  return c < 0.0 ? (1.0 - c) / t2 : (s * s) / (t2 * (1.0 + c));
}

double closed_c(double t, double t2, double s, double c) {
  return (t * c - s) / (t2 * t);
}

// D = (2 cos t - 2 + t sin t)/t^4. Near its root at 2 pi the two parts cancel; for cos t >= 0
// (t >= 3 pi/2 on this branch) the same identity gives D = sin t (t - 2 sin t / (1 + cos t))/t^4,
// which keeps full relative accuracy there.
double closed_d(double t, double t2, double s, double c) {
  const double numerator = c < 0.0 ? 2.0 * c - 2.0 + t * s : s * (t - 2.0 * s / (1.0 + c));
  return numerator / (t2 * t2);
}

double closed_e(double t, double t2, double s, double c) {
  return (8.0 + (t2 - 8.0) * c - 5.0 * t * s) / (t2 * t2 * t2);
}

double closed_f(double t, double t2, double s, double c) {
  return (3.0 * t * c + (t2 - 3.0) * s) / (t2 * t2 * t);
}

}  // namespace

// All functions are even in t; |t| makes them so for negative arguments too.

double coefficient_a(double t) {
  t = std::abs(t);
  return t < kSwitchA ? horner(kSeriesA, t * t) : closed_a(t, std::sin(t));
}

double coefficient_b(double t) {
  t = std::abs(t);
  const double t2 = t * t;
  return t < kSwitchB ? horner(kSeriesB, t2) : closed_b(t2, std::sin(t), std::cos(t));
}

double coefficient_c(double t) {
  t = std::abs(t);
  const double t2 = t * t;
  return t < kSwitchC ? horner(kSeriesC, t2) : closed_c(t, t2, std::sin(t), std::cos(t));
}

double coefficient_d(double t) {
  t = std::abs(t);
  const double t2 = t * t;
  return t < kSwitchD ? horner(kSeriesD, t2) : closed_d(t, t2, std::sin(t), std::cos(t));
}

double coefficient_e(double t) {
  t = std::abs(t);
  const double t2 = t * t;
  return t < kSwitchE ? horner(kSeriesE, t2) : closed_e(t, t2, std::sin(t), std::cos(t));
}

double coefficient_f(double t) {
  t = std::abs(t);
  const double t2 = t * t;
  return t < kSwitchF ? horner(kSeriesF, t2) : closed_f(t, t2, std::sin(t), std::cos(t));
}

// Same branches as the single functions (bit-identical results), one sin/cos pair.
Coefficients coefficients(double t) {
  t = std::abs(t);
  const double t2 = t * t;
  if (t < kSwitchMin) {
    return {horner(kSeriesA, t2), horner(kSeriesB, t2), horner(kSeriesC, t2),
            horner(kSeriesD, t2), horner(kSeriesE, t2), horner(kSeriesF, t2)};
  }
  const double s = std::sin(t);
  const double c = std::cos(t);
  return {closed_a(t, s),
          t < kSwitchB ? horner(kSeriesB, t2) : closed_b(t2, s, c),
          t < kSwitchC ? horner(kSeriesC, t2) : closed_c(t, t2, s, c),
          t < kSwitchD ? horner(kSeriesD, t2) : closed_d(t, t2, s, c),
          t < kSwitchE ? horner(kSeriesE, t2) : closed_e(t, t2, s, c),
          t < kSwitchF ? horner(kSeriesF, t2) : closed_f(t, t2, s, c)};
}

}  // namespace tumble::so3
