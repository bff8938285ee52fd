// SO(3) kernel: the exponential map, its inverse, and the first and second derivatives of a rotated
// vector and of the rotation matrix with respect to the rotation vector w.
//
// Source: J. Panetta, "Optimizing over SO(3)" (2018), transcribed in docs/so3.md together with
// the one erratum (the E term of d^2R/dw^2 is w⊗w⊗w⊗w E, not w⊗w⊗w E).
//
// Conventions (part of the interface; tests and the simulator rely on them):
//   [v]x = [[0,-v2,v1],[v2,0,-v0],[-v1,v0,0]]
//   rotate_gradient(w, v)(a, j)        = d(R v)_a / d w_j
//   rotate_hessian(w, v)[a](j, k)      = d^2 (R v)_a / d w_j d w_k
//   exp_gradient(w)[j]                 = dR / d w_j                (3x3)
//   exp_hessian(w)[j][k]               = d^2 R / d w_j d w_k       (3x3)
// All functions are accurate to full double precision for every w; see so3_coefficients.hpp for
// how the coefficient functions of t = |w| are evaluated.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // Vector3d::cross
#include <array>

namespace tumble::so3 {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat3Array = std::array<Mat3, 3>;
using Mat3Grid = std::array<std::array<Mat3, 3>, 3>;

// Cross-product matrix: cross(v) * u = v × u.
Mat3 cross(const Vec3& v);

// Whether R is a rotation to `tolerance`: finite, |RᵀR - I| (Frobenius) and |det R - 1| within it.
bool is_rotation(const Mat3& R, double tolerance = 1e-9);

// R(w) by Rodrigues' formula (Sec. 1/5): R = I cos t + w wᵀ B(t) + [w]x A(t).
Mat3 exp(const Vec3& w);

// Inverse of exp: returns w with |w| <= pi and exp(w) = R. Robust near 0 (series) and near pi
// (axis from the symmetric part, sign from the skew part). R must be a rotation matrix.
Vec3 log(const Mat3& R);

// R(w) v (Sec. 1) and its derivatives (Sec. 2, symmetric form of the Hessian).
Vec3 rotate(const Vec3& w, const Vec3& v);
Mat3 rotate_gradient(const Vec3& w, const Vec3& v);
Mat3Array rotate_hessian(const Vec3& w, const Vec3& v);

// dR/dw and d^2R/dw^2 by the direct Section 5 formulas (with the erratum applied).
Mat3Array exp_gradient(const Vec3& w);
Mat3Grid exp_hessian(const Vec3& w);

// Section 4: the same derivatives at w = 0, where most terms vanish.
//   d(Rv)/dw |0 = -[v]x
//   d^2(Rv)/dw^2 |0 = -(v ⊗ I) + 1/2 e^i ⊗ (e^i ⊗ v + v ⊗ e^i)
//   dR/dw_j |0 = [e_j]x
//   d^2R/dw_j dw_k |0 = 1/2 ([e_j]x [e_k]x + [e_k]x [e_j]x)
Mat3 rotate_gradient_at_identity(const Vec3& v);
Mat3Array rotate_hessian_at_identity(const Vec3& v);
Mat3Array exp_gradient_at_identity();
Mat3Grid exp_hessian_at_identity();

}  // namespace tumble::so3
