#pragma once
/// @file
/// Random but physically shaped floating-base instances for the unit tests
/// of components/whole_body/ (whole_body_test.cc, contact_qp_test.cc): one
/// generator, so both test files solve the same kind of humanoid.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>

#include "components/whole_body/floating_base_wbo.h"

namespace skinwbc::whole_body::fixtures {

// A random but physically shaped 34-DoF humanoid instance (nj = 28, two
// feet): base-block inertia of a 60 kg body with its COM off the base
// origin, joint block SPD, small coupling; foot Jacobians whose base
// columns follow from the foot positions (u = [ω; v; q̇]); gravity whose
// base rows are those of the 60 kg COM.
constexpr int kNj = 28, kNc = 2, kNu = 6 + kNj, kM = 6 * kNc;
constexpr double kMass = 60.0, kG0 = 9.81;

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

struct Humanoid {
  Eigen::MatrixXd M;      // nu × nu
  Eigen::VectorXd g;      // gravity term g(q) (nu), LHS of eq. (3)
  Eigen::MatrixXd Jc;     // 12 × nu
  Eigen::Matrix3Xd r;     // foot contact points
  Eigen::Matrix2Xd cop0;  // initial COPs (on the ground, under the feet)
  Eigen::Vector3d base, com;
};

inline Humanoid make_humanoid(std::uint64_t seed, double com_fraction = 0.4) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Humanoid h;
  h.base = Eigen::Vector3d(0.02 * uni(rng), 0.02 * uni(rng), 0.9);
  // Feet 0.2 m apart (±0.1 in y), ankles 0.08 m above the ground.
  h.r.resize(3, kNc);
  h.r.col(0) = Eigen::Vector3d(0.03 * uni(rng), 0.1, 0.08);
  h.r.col(1) = Eigen::Vector3d(0.03 * uni(rng), -0.1, 0.08);
  h.cop0.resize(2, kNc);
  for (int i = 0; i < kNc; ++i) h.cop0.col(i) = h.r.col(i).head<2>() + Eigen::Vector2d(0.02 * uni(rng), 0.01 * uni(rng));
  // COM above a point of the segment between the initial COPs.
  const Eigen::Vector2d c_xy = com_fraction * h.cop0.col(0) + (1 - com_fraction) * h.cop0.col(1);
  h.com = Eigen::Vector3d(c_xy.x(), c_xy.y(), 0.85 + 0.05 * uni(rng));
  const Eigen::Vector3d d = h.com - h.base;
  Eigen::MatrixXd Mb(6, 6);
  const Eigen::Matrix3d inertia_c = Eigen::Vector3d(8.0, 7.0, 2.0).asDiagonal();
  Mb.topLeftCorner<3, 3>() = inertia_c + kMass * skew(d).transpose() * skew(d);
  Mb.topRightCorner<3, 3>() = -kMass * skew(d);
  Mb.bottomLeftCorner<3, 3>() = Mb.topRightCorner<3, 3>().transpose();
  Mb.bottomRightCorner<3, 3>() = kMass * Eigen::Matrix3d::Identity();
  Eigen::MatrixXd G(kNj, kNj);
  for (int i = 0; i < kNj; ++i)
    for (int j = 0; j < kNj; ++j) G(i, j) = n01(rng);
  h.M.setZero(kNu, kNu);
  h.M.topLeftCorner(6, 6) = Mb;
  h.M.bottomRightCorner(kNj, kNj) = 0.02 * G * G.transpose() + 0.3 * Eigen::MatrixXd::Identity(kNj, kNj);
  Eigen::MatrixXd coupling(6, kNj);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < kNj; ++j) coupling(i, j) = 0.05 * n01(rng);
  h.M.topRightCorner(6, kNj) = coupling;
  h.M.bottomLeftCorner(kNj, 6) = coupling.transpose();
  // Jacobians: leg i drives foot i through joints 7i .. 7i + 6.
  h.Jc.setZero(kM, kNu);
  for (int i = 0; i < kNc; ++i) {
    auto J = h.Jc.middleRows(6 * i, 6);
    J.block<3, 3>(0, 0) = -skew(h.r.col(i) - h.base);  // v + ω × (r_i − p_b)
    J.block<3, 3>(0, 3).setIdentity();
    J.block<3, 3>(3, 0).setIdentity();
    for (int a = 0; a < 6; ++a)
      for (int j = 0; j < 7; ++j) J(a, 6 + 7 * i + j) = 0.4 * n01(rng);
  }
  // Gravity: F_g = −m g0 ẑ at the COM; g = −J_comᵀ F_g.
  const Eigen::Vector3d fg(0, 0, -kMass * kG0);
  h.g.setZero(kNu);
  h.g.head<3>() = -d.cross(fg);
  h.g.segment<3>(3) = -fg;
  for (int j = 6; j < kNu; ++j) h.g(j) = 20.0 * n01(rng);
  return h;
}

// Wrench (force, moment) of contact i about a ground point p (x, y, 0).
inline Eigen::Vector3d moment_about(const Eigen::Vector3d& r_i, const Eigen::VectorXd& f6, const Eigen::Vector2d& p) {
  const Eigen::Vector3d d = r_i - Eigen::Vector3d(p.x(), p.y(), 0.0);
  return f6.tail<3>() + d.cross(f6.head<3>());
}

inline void fill_input(const Humanoid& h, WboInput& in) {
  in.mass_matrix = h.M;
  in.bias = h.g;
  in.external_force.setZero();
  in.contact_jacobian = h.Jc;
  in.contact_points = h.r;
  in.initial_cops = h.cop0;
  in.desired_cop = h.com.head<2>();
  in.desired_acceleration.setZero();
  in.measured_wrenches.setZero();
  in.dt = 0.0;
  in.fallback_torque.setZero();
}

}  // namespace skinwbc::whole_body::fixtures
