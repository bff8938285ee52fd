#include "tumble/energy/primitive_distance.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "tumble/energy/body_kinematics.hpp"

namespace tumble {
namespace {

using Vector12d = Eigen::Matrix<double, 12, 1>;
using Matrix12d = Eigen::Matrix<double, 12, 12>;

Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// f and its derivatives in the world vectors y_0..y_3 (3 rows each).
struct WorldDerivatives {
  double value = 0.0;
  Vector12d gradient = Vector12d::Zero();
  Matrix12d hessian = Matrix12d::Zero();
};

WorldDerivatives point_point(const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
  WorldDerivatives d;
  const Eigen::Vector3d s = p - q;
  d.value = s.norm();
  const Eigen::Vector3d n = s / d.value;
  const Eigen::Matrix3d H = (Eigen::Matrix3d::Identity() - n * n.transpose()) / d.value;
  d.gradient.segment<3>(0) = n;
  d.gradient.segment<3>(3) = -n;
  d.hessian.block<3, 3>(0, 0) = H;
  d.hessian.block<3, 3>(3, 3) = H;
  d.hessian.block<3, 3>(0, 3) = -H;
  d.hessian.block<3, 3>(3, 0) = -H;
  return d;
}

// f = |w|, w = s - (s·u)u, s = p - o, through F = f² = |s|² - (s·u)² (u of unit length along
// every configuration, which the composition keeps): ∇f = ∇F/(2f), ∇²f = ∇²F/(2f) - ∇F∇Fᵀ/(4f³)
// with F_s = 2w, F_u = -2(s·u)s, F_ss = 2(I - uuᵀ), F_su = -2(u sᵀ + (s·u)I), F_uu = -2 s sᵀ.
WorldDerivatives point_edge(const Eigen::Vector3d& p, const Eigen::Vector3d& o,
                            const Eigen::Vector3d& u) {
  WorldDerivatives d;
  const Eigen::Vector3d s = p - o;
  const double su = s.dot(u);
  const Eigen::Vector3d w = s - su * u;
  d.value = w.norm();
  // In (s, u): 6 variables.
  Eigen::Matrix<double, 6, 1> gF;
  gF << 2.0 * w, -2.0 * su * s;
  Eigen::Matrix<double, 6, 6> HF;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  HF.block<3, 3>(0, 0) = 2.0 * (I - u * u.transpose());
  HF.block<3, 3>(0, 3) = -2.0 * (u * s.transpose() + su * I);
  HF.block<3, 3>(3, 0) = HF.block<3, 3>(0, 3).transpose();
  HF.block<3, 3>(3, 3) = -2.0 * s * s.transpose();
  const double f = d.value;
  const Eigen::Matrix<double, 6, 1> g = gF / (2.0 * f);
  const Eigen::Matrix<double, 6, 6> H = HF / (2.0 * f) - gF * gF.transpose() / (4.0 * f * f * f);
  // (s, u) -> (p, o, u): s = p - o.
  Eigen::Matrix<double, 6, 9> T = Eigen::Matrix<double, 6, 9>::Zero();
  T.block<3, 3>(0, 0) = I;
  T.block<3, 3>(0, 3) = -I;
  T.block<3, 3>(3, 6) = I;
  d.gradient.head<9>() = T.transpose() * g;
  d.hessian.topLeftCorner<9, 9>() = T.transpose() * H * T;
  return d;
}

WorldDerivatives point_face(const Eigen::Vector3d& p, const Eigen::Vector3d& o,
                            const Eigen::Vector3d& n) {
  WorldDerivatives d;
  d.value = n.dot(p - o);
  d.gradient.segment<3>(0) = n;
  d.gradient.segment<3>(3) = -n;
  d.gradient.segment<3>(6) = p - o;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  d.hessian.block<3, 3>(0, 6) = I;
  d.hessian.block<3, 3>(6, 0) = I;
  d.hessian.block<3, 3>(3, 6) = -I;
  d.hessian.block<3, 3>(6, 3) = -I;
  return d;
}

// f = σ s·ŵ, s = p_a - p_b, w = u × v. In (s, w): f_s = σŵ, f_w = σ s⊥/|w| (s⊥ = s - (s·ŵ)ŵ),
// f_sw = σ (I - ŵŵᵀ)/|w|, f_ww = -σ [ŵ s⊥ᵀ + s⊥ŵᵀ + (s·ŵ)(I - ŵŵᵀ)]/|w|². Then w = u × v:
// ∂w/∂u = -[v]x, ∂w/∂v = [u]x, and Σ_k f_w,k ∂²w_k/∂u∂v = -[f_w]x.
WorldDerivatives edge_edge(const Eigen::Vector3d& pa, const Eigen::Vector3d& u,
                           const Eigen::Vector3d& pb, const Eigen::Vector3d& v, double sigma) {
  WorldDerivatives d;
  const Eigen::Vector3d s = pa - pb;
  const Eigen::Vector3d w = u.cross(v);
  const double wn = w.norm();
  const Eigen::Vector3d wh = w / wn;
  const double alpha = s.dot(wh);
  d.value = sigma * alpha;
  const Eigen::Vector3d s_perp = s - alpha * wh;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d P = I - wh * wh.transpose();
  const Eigen::Vector3d fs = sigma * wh;
  const Eigen::Vector3d fw = sigma * s_perp / wn;
  const Eigen::Matrix3d Hsw = sigma * P / wn;
  const Eigen::Matrix3d Hww =
      -sigma * (wh * s_perp.transpose() + s_perp * wh.transpose() + alpha * P) / (wn * wn);
  const Eigen::Matrix3d Wu = -cross_matrix(v);  // ∂w/∂u
  const Eigen::Matrix3d Wv = cross_matrix(u);   // ∂w/∂v
  // Order: p_a (0), u (3), p_b (6), v (9).
  d.gradient.segment<3>(0) = fs;
  d.gradient.segment<3>(6) = -fs;
  d.gradient.segment<3>(3) = Wu.transpose() * fw;
  d.gradient.segment<3>(9) = Wv.transpose() * fw;
  auto set = [&](int r, int c, const Eigen::Matrix3d& m) {
    d.hessian.block<3, 3>(r, c) = m;
    if (r != c) d.hessian.block<3, 3>(c, r) = m.transpose();
  };
  const Eigen::Matrix3d Hsu = Hsw * Wu;
  const Eigen::Matrix3d Hsv = Hsw * Wv;
  set(0, 3, Hsu);
  set(0, 9, Hsv);
  set(6, 3, -Hsu);
  set(6, 9, -Hsv);
  set(3, 3, Wu.transpose() * Hww * Wu);
  set(9, 9, Wv.transpose() * Hww * Wv);
  set(3, 9, Wu.transpose() * Hww * Wv - cross_matrix(fw));
  return d;
}

// World value, first and second derivatives in the body's 6 DOFs of one attached vector.
struct VectorKinematics {
  Eigen::Vector3d world;
  Eigen::Matrix<double, 3, 6> jacobian = Eigen::Matrix<double, 3, 6>::Zero();
  std::array<Eigen::Matrix3d, 3> hessian{Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(),
                                         Eigen::Matrix3d::Zero()};
  bool moves = false;
};

VectorKinematics kinematics_of(const AttachedVector& v, const Poses& poses, int body) {
  VectorKinematics k;
  if (body == kWorld) {
    k.world = v.local;
    return k;
  }
  const BodyPose& pose = poses[static_cast<size_t>(body)];
  const PointKinematics p = point_kinematics(pose, v.local);
  k.moves = true;
  k.jacobian = p.jacobian;
  k.hessian = p.hessian;
  k.world = p.position;
  if (v.direction) {
    k.world -= pose.x;
    k.jacobian.leftCols<3>().setZero();
  }
  return k;
}

WorldDerivatives world_derivatives(const PrimitiveDistance& pd,
                                   const std::array<Eigen::Vector3d, 4>& y) {
  switch (pd.kind) {
    case PairKind::point_point:
      return point_point(y[0], y[1]);
    case PairKind::point_edge:
      return point_edge(y[0], y[1], y[2]);
    case PairKind::point_face:
      return point_face(y[0], y[1], y[2]);
    case PairKind::edge_edge:
      return edge_edge(y[0], y[1], y[2], y[3], pd.sign);
  }
  return {};
}

}  // namespace

double PrimitiveDistance::value(const Poses& poses, const std::array<int, 2>& bodies) const {
  // Each side's rotation once (an exponential map each), not once per vector.
  std::array<Eigen::Matrix3d, 2> rotation;
  for (int side = 0; side < 2; ++side)
    if (bodies[static_cast<size_t>(side)] != kWorld)
      rotation[static_cast<size_t>(side)] =
          poses[static_cast<size_t>(bodies[static_cast<size_t>(side)])].rotation();
  std::array<Eigen::Vector3d, 4> y;
  for (int i = 0; i < count(); ++i) {
    const AttachedVector& v = vectors[static_cast<size_t>(i)];
    const int body = bodies[static_cast<size_t>(v.side)];
    if (body == kWorld) {
      y[static_cast<size_t>(i)] = v.local;
      continue;
    }
    const Eigen::Vector3d r = rotation[static_cast<size_t>(v.side)] * v.local;
    y[static_cast<size_t>(i)] =
        v.direction ? r : Eigen::Vector3d(poses[static_cast<size_t>(body)].x + r);
  }
  switch (kind) {
    case PairKind::point_point:
      return (y[0] - y[1]).norm();
    case PairKind::point_edge: {
      const Eigen::Vector3d s = y[0] - y[1];
      return (s - s.dot(y[2]) * y[2]).norm();
    }
    case PairKind::point_face:
      return y[2].dot(y[0] - y[1]);
    case PairKind::edge_edge:
      return sign * (y[0] - y[2]).dot(y[1].cross(y[3]).normalized());
  }
  return 0.0;
}

TermDerivatives PrimitiveDistance::derivatives(const Poses& poses,
                                               const std::array<int, 2>& bodies) const {
  const int n = count();
  std::array<VectorKinematics, 4> k;
  std::array<Eigen::Vector3d, 4> y;
  for (int i = 0; i < n; ++i) {
    const AttachedVector& v = vectors[static_cast<size_t>(i)];
    k[static_cast<size_t>(i)] = kinematics_of(v, poses, bodies[static_cast<size_t>(v.side)]);
    y[static_cast<size_t>(i)] = k[static_cast<size_t>(i)].world;
  }
  const WorldDerivatives f = world_derivatives(*this, y);
  // ∇ = Jᵀ∇f and ∇² = Jᵀ ∇²f J + second-order kinematics, with J (world vectors, 3n rows -> 12
  // DOFs) taken block by block: vector i moves the 6 DOFs of its own side only. As 12x12 products
  // these were a fifth of a tower of boxes' step (Eigen's blocked GEMM on mostly zero blocks).
  TermDerivatives out;
  out.bodies = bodies;
  Eigen::Matrix<double, 12, 12> HJ = Eigen::Matrix<double, 12, 12>::Zero();  // ∇²f J
  for (int i = 0; i < n; ++i) {
    const VectorKinematics& ki = k[static_cast<size_t>(i)];
    if (!ki.moves) continue;
    const int slot = 6 * vectors[static_cast<size_t>(i)].side;
    HJ.middleCols<6>(slot) += f.hessian.middleCols<3>(3 * i).lazyProduct(ki.jacobian);
  }
  for (int i = 0; i < n; ++i) {
    const VectorKinematics& ki = k[static_cast<size_t>(i)];
    if (!ki.moves) continue;
    const int slot = 6 * vectors[static_cast<size_t>(i)].side;
    out.gradient.segment<6>(slot) += ki.jacobian.transpose() * f.gradient.segment<3>(3 * i);
    out.hessian.middleRows<6>(slot) += ki.jacobian.transpose().lazyProduct(HJ.middleRows<3>(3 * i));
    // Second-order kinematics: Σ_c ∂f/∂y_ic ∂²y_ic/∂w².
    Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
    for (int c = 0; c < 3; ++c)
      second += f.gradient[3 * i + c] * ki.hessian[static_cast<size_t>(c)];
    out.hessian.block<3, 3>(slot + 3, slot + 3) += 0.5 * (second + second.transpose());
  }
  out.hessian = 0.5 * (out.hessian + out.hessian.transpose());
  for (int s = 0; s < 2; ++s)
    if (bodies[static_cast<size_t>(s)] == kWorld) {
      out.gradient.segment<6>(6 * s).setZero();
      out.hessian.middleRows<6>(6 * s).setZero();
      out.hessian.middleCols<6>(6 * s).setZero();
    }
  return out;
}

}  // namespace tumble
