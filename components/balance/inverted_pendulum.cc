#include "components/balance/inverted_pendulum.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace skinwbc::balance {
namespace {

void require_positive_finite(double v, const char* field) {
  if (!std::isfinite(v) || v <= 0.0) {
    std::ostringstream os;
    os << "InvertedPendulumParams." << field << ": expected a finite value > 0, got " << v;
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

void validate(const InvertedPendulumParams& params) {
  require_positive_finite(params.length, "length");
  require_positive_finite(params.gravity, "gravity");
}

LinearPendulum linearize(const InvertedPendulumParams& params) {
  validate(params);
  const double L = params.length, g = params.gravity;
  LinearPendulum m;
  m.A.setZero();
  m.B.setZero();
  // Positions integrate rates.
  m.A.topRightCorner<4, 4>().setIdentity();
  // L θ̈ = g θ − u  (Yamane sec. III-A model, linearised about upright).
  m.A(kTheta1Dot, kTheta1) = g / L;
  m.A(kTheta2Dot, kTheta2) = g / L;
  m.B(kXDot, 0) = 1.0;
  m.B(kYDot, 1) = 1.0;
  m.B(kTheta1Dot, 0) = -1.0 / L;
  m.B(kTheta2Dot, 1) = -1.0 / L;
  return m;
}

Eigen::Vector3d com_offset(double theta1, double theta2, double length) {
  const double s1 = std::sin(theta1), c1 = std::cos(theta1);
  const double s2 = std::sin(theta2), c2 = std::cos(theta2);
  return length * Eigen::Vector3d(s1 * c2, s2, c1 * c2);
}

void angles_from_offset(const Eigen::Vector3d& d, const Eigen::Vector3d& d_dot,
                        Eigen::Vector2d& theta, Eigen::Vector2d& theta_dot) {
  if (!d.allFinite() || !d_dot.allFinite()) {
    throw std::invalid_argument("angles_from_offset: COM offset or its rate is not finite");
  }
  if (!(d.z() > 0.0)) {
    std::ostringstream os;
    os << "angles_from_offset: the COM must be above the COP (offset z > 0), got z = " << d.z();
    throw std::invalid_argument(os.str());
  }
  const double h2 = d.x() * d.x() + d.z() * d.z();  // > 0 since d_z > 0
  const double h = std::sqrt(h2);
  const double n2 = h2 + d.y() * d.y();
  theta.x() = std::atan2(d.x(), d.z());
  theta.y() = std::atan2(d.y(), h);  // = asin(d_y / |d|), better conditioned
  theta_dot.x() = (d.z() * d_dot.x() - d.x() * d_dot.z()) / h2;
  theta_dot.y() = (d_dot.y() * n2 - d.y() * d.dot(d_dot)) / (n2 * h);
}

NonlinearPendulum::NonlinearPendulum(const InvertedPendulumParams& params)
    : length_(params.length), gravity_(params.gravity) {
  validate(params);
  rho_ = Eigen::Vector3d(0.0, 0.0, length_);
  rho_dot_.setZero();
}

void NonlinearPendulum::set_state(const PendulumState& s) {
  if (!s.allFinite()) throw std::invalid_argument("NonlinearPendulum::set_state: state is not finite");
  base_ = s.segment<2>(kX);
  base_velocity_ = s.segment<2>(kXDot);
  const double t1 = s(kTheta1), t2 = s(kTheta2);
  const double s1 = std::sin(t1), c1 = std::cos(t1), s2 = std::sin(t2), c2 = std::cos(t2);
  rho_ = com_offset(t1, t2, length_);
  // ρ̇ = L (∂ρ̂/∂θ1 θ̇1 + ∂ρ̂/∂θ2 θ̇2)
  rho_dot_ = length_ * (Eigen::Vector3d(c1 * c2, 0.0, -s1 * c2) * s(kTheta1Dot) +
                        Eigen::Vector3d(-s1 * s2, c2, -c1 * s2) * s(kTheta2Dot));
}

void NonlinearPendulum::push(const Eigen::Vector3d& delta_com_velocity) {
  const Eigen::Vector3d n = rho_ / rho_.norm();
  rho_dot_ += delta_com_velocity - n * n.dot(delta_com_velocity);
}

Eigen::Matrix<double, 6, 1> NonlinearPendulum::derivative(const Eigen::Matrix<double, 6, 1>& y,
                                                          const Eigen::Vector2d& a) const {
  const Eigen::Vector3d rho = y.head<3>();
  const Eigen::Vector3d rho_dot = y.tail<3>();
  // Gravity minus the base's acceleration, in the base's (translating) frame.
  const Eigen::Vector3d f(-a.x(), -a.y(), -gravity_);
  const double lambda = -(rho_dot.squaredNorm() + rho.dot(f)) / rho.squaredNorm();
  Eigen::Matrix<double, 6, 1> dy;
  dy.head<3>() = rho_dot;
  dy.tail<3>() = f + lambda * rho;
  return dy;
}

void NonlinearPendulum::step(double dt, const Eigen::Vector2d& base_acceleration, int substeps) {
  if (!std::isfinite(dt) || dt <= 0.0 || substeps < 1 || !base_acceleration.allFinite()) {
    throw std::invalid_argument("NonlinearPendulum::step: need finite dt > 0, substeps >= 1, finite acceleration");
  }
  const double h = dt / substeps;
  Eigen::Matrix<double, 6, 1> y;
  y << rho_, rho_dot_;
  for (int k = 0; k < substeps; ++k) {
    const Eigen::Matrix<double, 6, 1> k1 = derivative(y, base_acceleration);
    const Eigen::Matrix<double, 6, 1> k2 = derivative(y + 0.5 * h * k1, base_acceleration);
    const Eigen::Matrix<double, 6, 1> k3 = derivative(y + 0.5 * h * k2, base_acceleration);
    const Eigen::Matrix<double, 6, 1> k4 = derivative(y + h * k3, base_acceleration);
    y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  // Re-project onto the constraint manifold (|ρ| = L, ρ·ρ̇ = 0) against drift.
  rho_ = y.head<3>() * (length_ / y.head<3>().norm());
  const Eigen::Vector3d n = rho_ / length_;
  rho_dot_ = y.tail<3>() - n * n.dot(y.tail<3>());
  // The base is a double integrator under constant acceleration: exact.
  base_ += base_velocity_ * dt + 0.5 * dt * dt * base_acceleration;
  base_velocity_ += dt * base_acceleration;
}

Eigen::Vector3d NonlinearPendulum::com() const {
  return Eigen::Vector3d(base_.x(), base_.y(), 0.0) + rho_;
}

Eigen::Vector3d NonlinearPendulum::com_velocity() const {
  return Eigen::Vector3d(base_velocity_.x(), base_velocity_.y(), 0.0) + rho_dot_;
}

PendulumState NonlinearPendulum::state() const {
  Eigen::Vector2d theta, theta_dot;
  angles_from_offset(rho_, rho_dot_, theta, theta_dot);
  PendulumState s;
  s << base_, theta, base_velocity_, theta_dot;
  return s;
}

}  // namespace skinwbc::balance
