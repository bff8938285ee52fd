// SO(3) kernel after J. Panetta, "Optimizing over SO(3)" (2018); docs/so3.md maps every function
// to its equation. Notation: t = |w|, A..F the coefficient functions of so3_coefficients.hpp,
// [v]x the cross-product matrix, e_i the canonical basis, δ the Kronecker delta. Every function
// evaluates t with one sqrt and the coefficients with one coefficients(t) call (one sin/cos pair,
// none below t = 1); cos t is recovered as 1 - t^2 B, which is accurate to the ulp of 1.
#include "tumble/so3.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "tumble/so3_coefficients.hpp"

namespace tumble::so3 {
namespace {

// Copies the upper triangle of m into its lower triangle: the Hessians below are built on the
// upper triangle only, so that they are symmetric in (j, k) to the last bit.
void mirror_upper(Mat3& m) {
  m(1, 0) = m(0, 1);
  m(2, 0) = m(0, 2);
  m(2, 1) = m(1, 2);
}

}  // namespace

Mat3 cross(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v[2], v[1],  //
      v[2], 0.0, -v[0],   //
      -v[1], v[0], 0.0;
  return m;
}

// Sec. 5: R = I cos t + (w ⊗ w) B + [w]x A.
Mat3 exp(const Vec3& w) {
  const double t2 = w.squaredNorm();
  const Coefficients cf = coefficients(std::sqrt(t2));
  Mat3 r = cf.b * w * w.transpose() + cf.a * cross(w);
  r.diagonal().array() += 1.0 - t2 * cf.b;
  return r;
}

// Inverse of Rodrigues' formula. With s n = vee(R - Rᵀ)/2 = sin t n and cos t = (tr R - 1)/2,
// t = atan2(|s n|, cos t) is accurate over all of [0, pi] (unlike acos near 0 and pi, asin near
// pi/2). The axis:
//   t <= pi/2: w = (sin t n) / A(t), A = sin t / t on its series branch near 0, so no division by
//              a vanishing sin t; the absolute error of w is ~(t / sin t) eps <= 1.6 eps.
//   t >  pi/2: sin t n loses relative accuracy as t -> pi (it vanishes at pi), so the axis comes
//              from the symmetric part: (R + Rᵀ)/2 - cos t I = (1 - cos t) n ⊗ n with
//              1 - cos t >= 1; its column with the largest diagonal entry is parallel to n. The
//              sign is the one of sin t n (t < pi); at t = pi exactly both signs are the rotation.
Vec3 log(const Mat3& r) {
  const Vec3 sin_axis = 0.5 * Vec3(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  const double cos_t = std::clamp(0.5 * (r.trace() - 1.0), -1.0, 1.0);
  const double t = std::atan2(sin_axis.norm(), cos_t);
  if (cos_t >= 0.0) return sin_axis / coefficient_a(t);

  Mat3 n_outer = 0.5 * (r + r.transpose());
  n_outer.diagonal().array() -= cos_t;
  Eigen::Index largest = 0;
  n_outer.diagonal().maxCoeff(&largest);
  Vec3 axis = n_outer.col(largest).normalized();
  if (axis.dot(sin_axis) < 0.0) axis = -axis;
  return t * axis;
}

// Sec. 1: R v = v cos t + w (w·v) B + (w × v) A.
Vec3 rotate(const Vec3& w, const Vec3& v) {
  const double t2 = w.squaredNorm();
  const Coefficients cf = coefficients(std::sqrt(t2));
  return (1.0 - t2 * cf.b) * v + (cf.b * w.dot(v)) * w + cf.a * w.cross(v);
}

// Sec. 2, second form:
//   d(Rv)/dw = -(v ⊗ w + [v]x) A + ((w·v) I + w ⊗ v) B + (w ⊗ w)(w·v) D + ((w × v) ⊗ w) C.
Mat3 rotate_gradient(const Vec3& w, const Vec3& v) {
  const Coefficients cf = coefficients(w.norm());
  const double wv = w.dot(v);
  Mat3 g = (cf.c * w.cross(v) + (cf.d * wv) * w - cf.a * v) * w.transpose() +
           cf.b * w * v.transpose() - cf.a * cross(v);
  g.diagonal().array() += cf.b * wv;
  return g;
}

// Sec. 2, symmetric form of the Hessian, component a (r_a = row a of [v]x):
//   H_a = -v_a I A - (v_a w ⊗ w + r_a ⊗ w + w ⊗ r_a + (v × w)_a I) C + (e_a ⊗ v + v ⊗ e_a) B
//         + ((w·v)(e_a ⊗ w + w ⊗ e_a + w_a I) + w_a (v ⊗ w + w ⊗ v)) D
//         + w_a (w·v) w ⊗ w E + (v × w)_a w ⊗ w F,
// grouped as  alpha_a w ⊗ w + beta_a I + (x_a ⊗ w + w ⊗ x_a) + B (e_a ⊗ v + v ⊗ e_a)  with
//   alpha_a = -C v_a + E (w·v) w_a + F (v × w)_a,   beta_a = -A v_a - C (v × w)_a + D (w·v) w_a,
//   x_a = -C r_a + D ((w·v) e_a + w_a v).
Mat3Array rotate_hessian(const Vec3& w, const Vec3& v) {
  const Coefficients cf = coefficients(w.norm());
  const double wv = w.dot(v);
  const Vec3 vxw = v.cross(w);
  const Mat3 vx = cross(v);
  const Mat3 ww = w * w.transpose();
  Mat3Array h;
  for (int a = 0; a < 3; ++a) {
    const double alpha = -cf.c * v[a] + cf.e * wv * w[a] + cf.f * vxw[a];
    const double beta = -cf.a * v[a] - cf.c * vxw[a] + cf.d * wv * w[a];
    Vec3 x = -cf.c * vx.row(a).transpose() + (cf.d * w[a]) * v;
    x[a] += cf.d * wv;
    Mat3& m = h[a];
    m = alpha * ww + x * w.transpose() + w * x.transpose();
    m.row(a) += cf.b * v.transpose();
    m.col(a) += cf.b * v;
    m.diagonal().array() += beta;
    mirror_upper(m);
  }
  return h;
}

// Sec. 5: dR/dw_j = ([e_j]x - w_j I) A + (e_j ⊗ w + w ⊗ e_j) B + w_j (w ⊗ w) D + w_j [w]x C
//                 = w_j M + A [e_j]x + B (e_j ⊗ w + w ⊗ e_j),   M = D w ⊗ w + C [w]x - A I.
Mat3Array exp_gradient(const Vec3& w) {
  const Coefficients cf = coefficients(w.norm());
  Mat3 m = cf.d * w * w.transpose() + cf.c * cross(w);
  m.diagonal().array() -= cf.a;
  Mat3Array g;
  for (int j = 0; j < 3; ++j) {
    g[j] = w[j] * m;
    g[j].row(j) += cf.b * w.transpose();
    g[j].col(j) += cf.b * w;
    g[j]((j + 2) % 3, (j + 1) % 3) += cf.a;  // [e_j]x
    g[j]((j + 1) % 3, (j + 2) % 3) -= cf.a;
  }
  return g;
}

// Sec. 5, second form of d^2R/dw^2 with the erratum (the E term is w ⊗ w ⊗ w ⊗ w E):
//   d^2R/dw_j dw_k = -δ_jk I A
//     + ([e_j]x w_k + w_j [e_k]x - w_j w_k I + δ_jk [w]x) C + (e_j ⊗ e_k + e_k ⊗ e_j) B
//     + ((e_j ⊗ w + w ⊗ e_j) w_k + w_j (e_k ⊗ w + w ⊗ e_k) + δ_jk w ⊗ w) D
//     + w_j w_k (w ⊗ w) E - w_j w_k [w]x F
//   = w_j w_k M0 + δ_jk M1 + C (w_k [e_j]x + w_j [e_k]x) + B (e_j ⊗ e_k + e_k ⊗ e_j)
//     + D (w_k (e_j ⊗ w + w ⊗ e_j) + w_j (e_k ⊗ w + w ⊗ e_k)),
// with M0 = E w ⊗ w - F [w]x - C I and M1 = D w ⊗ w + C [w]x - A I. Built for j <= k and copied to
// (k, j).
Mat3Grid exp_hessian(const Vec3& w) {
  const Coefficients cf = coefficients(w.norm());
  const Mat3 ww = w * w.transpose();
  const Mat3 wx = cross(w);
  Mat3 m0 = cf.e * ww - cf.f * wx;
  m0.diagonal().array() -= cf.c;
  Mat3 m1 = cf.d * ww + cf.c * wx;
  m1.diagonal().array() -= cf.a;
  const Vec3 dw = cf.d * w;
  Mat3Grid h;
  for (int j = 0; j < 3; ++j) {
    for (int k = j; k < 3; ++k) {
      Mat3& m = h[j][k];
      m = (w[j] * w[k]) * m0;
      if (j == k) m += m1;
      m.row(j) += w[k] * dw.transpose();
      m.col(j) += w[k] * dw;
      m.row(k) += w[j] * dw.transpose();
      m.col(k) += w[j] * dw;
      m(j, k) += cf.b;
      m(k, j) += cf.b;
      m((j + 2) % 3, (j + 1) % 3) += cf.c * w[k];  // C w_k [e_j]x
      m((j + 1) % 3, (j + 2) % 3) -= cf.c * w[k];
      m((k + 2) % 3, (k + 1) % 3) += cf.c * w[j];  // C w_j [e_k]x
      m((k + 1) % 3, (k + 2) % 3) -= cf.c * w[j];
      if (k != j) h[k][j] = m;
    }
  }
  return h;
}

// Sec. 4: the derivatives at w = 0.
Mat3 rotate_gradient_at_identity(const Vec3& v) {
  return -cross(v);
}

Mat3Array rotate_hessian_at_identity(const Vec3& v) {
  Mat3Array h;
  for (int a = 0; a < 3; ++a) {
    h[a] = -v[a] * Mat3::Identity();
    h[a].row(a) += 0.5 * v.transpose();
    h[a].col(a) += 0.5 * v;
  }
  return h;
}

Mat3Array exp_gradient_at_identity() {
  return {cross(Vec3::UnitX()), cross(Vec3::UnitY()), cross(Vec3::UnitZ())};
}

// A constant: built once from the Sec. 4 formula 1/2 ([e_j]x [e_k]x + [e_k]x [e_j]x), whose
// entries (0, ±1/2, -1) are exact.
Mat3Grid exp_hessian_at_identity() {
  static const Mat3Grid h = [] {
    const Mat3Array e = exp_gradient_at_identity();
    Mat3Grid out;
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) out[j][k] = 0.5 * (e[j] * e[k] + e[k] * e[j]);
    }
    return out;
  }();
  return h;
}

bool is_rotation(const Mat3& R, double tolerance) {
  return R.allFinite() && (R.transpose() * R - Mat3::Identity()).norm() <= tolerance &&
         std::abs(R.determinant() - 1.0) <= tolerance;
}

}  // namespace tumble::so3
