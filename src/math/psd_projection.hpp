// Projection of a symmetric matrix onto the cone of positive semi-definite matrices: the nearest
// PSD matrix in the Frobenius norm, obtained by clamping negative eigenvalues to zero.
//
// Used by energy terms that are not convex everywhere (a compressed spring, the second-order
// kinematics of a force applied off the centre of mass), so that the assembled Newton matrix is
// positive definite and the Newton direction is a descent direction (Teran et al., "Robust
// quasistatic finite elements", 2005; the same "projected Newton" as IPC).
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

namespace tumble {

template <int N>
Eigen::Matrix<double, N, N> project_psd(const Eigen::Matrix<double, N, N>& symmetric) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eigen(symmetric);
  if (eigen.eigenvalues().minCoeff() >= 0.0) return symmetric;
  const Eigen::Matrix<double, N, 1> clamped = eigen.eigenvalues().cwiseMax(0.0);
  return eigen.eigenvectors() * clamped.asDiagonal() * eigen.eigenvectors().transpose();
}

}  // namespace tumble
