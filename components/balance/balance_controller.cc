#include "components/balance/balance_controller.h"

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "components/balance/lqr.h"
#include "components/balance/pole_placement.h"

namespace skinwbc::balance {
namespace {

void require_finite(const Eigen::Ref<const Eigen::VectorXd>& v, const char* field) {
  if (!v.allFinite()) {
    std::ostringstream os;
    os << field << ": expected finite values, got (" << v.transpose() << ")";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

PendulumPoles yamane_poles() {
  PendulumPoles p;
  p << -70.0, -69.5, -69.3, -69.8, -5.0, -4.8, -4.7, -4.9;
  return p;
}

PendulumA default_lqr_q() {
  PendulumState d;
  d << 100, 100, 100, 100, 1, 1, 1, 1;
  return d.asDiagonal();
}

Eigen::Matrix2d default_lqr_r() { return 0.01 * Eigen::Matrix2d::Identity(); }

BalanceController::BalanceController(const BalanceControllerConfig& config) : config_(config) {
  model_ = linearize(config.pendulum);  // validates L, g
  if (!std::isfinite(config.dt) || config.dt <= 0) {
    std::ostringstream os;
    os << "BalanceControllerConfig.dt: expected a finite period > 0 s, got " << config.dt;
    throw std::invalid_argument(os.str());
  }
  if (config.clamp_cop) {
    if (!config.cop_min.allFinite() || !config.cop_max.allFinite() ||
        !(config.cop_min.array() < config.cop_max.array()).all()) {
      std::ostringstream os;
      os << "BalanceControllerConfig.cop_min/cop_max: expected finite bounds with min < max on both axes, got min ("
         << config.cop_min.transpose() << "), max (" << config.cop_max.transpose() << ")";
      throw std::invalid_argument(os.str());
    }
  }

  const Eigen::MatrixXd A = model_.A, B = model_.B;
  switch (config.design) {
    case GainDesign::kPolePlacement: {
      const PolePlacementResult r = place_poles(A, B, config.poles);
      K_ = r.K;
      eigenvector_condition_ = r.eigenvector_condition;
      break;
    }
    case GainDesign::kLqr: {
      const LqrResult r = lqr(A, B, config.lqr_q, config.lqr_r);
      K_ = r.K;
      break;
    }
  }

  // Zero-order hold: exp([A B; 0 0] dt) = [A_d B_d; 0 I].
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(kPendulumStates + kPendulumInputs, kPendulumStates + kPendulumInputs);
  aug.topLeftCorner(kPendulumStates, kPendulumStates) = A * config.dt;
  aug.topRightCorner(kPendulumStates, kPendulumInputs) = B * config.dt;
  const Eigen::MatrixXd E = aug.exp();
  Ad_ = E.topLeftCorner(kPendulumStates, kPendulumStates);
  Bd_ = E.topRightCorner(kPendulumStates, kPendulumInputs);

  const Eigen::MatrixXd closed = Ad_ - Bd_ * K_;
  Eigen::EigenSolver<Eigen::MatrixXd> es(closed, /*computeEigenvectors=*/false);
  spectral_radius_ = es.eigenvalues().cwiseAbs().maxCoeff();
  if (!(spectral_radius_ < 1.0)) {
    std::ostringstream os;
    os << "BalanceControllerConfig.dt: the sampled closed loop is unstable at dt = " << config.dt
       << " s (spectral radius " << spectral_radius_ << ", expected < 1): shorten the period or slow the poles";
    throw std::invalid_argument(os.str());
  }
}

void BalanceController::reset(const Eigen::Vector2d& base_velocity) {
  require_finite(base_velocity, "BalanceController::reset: base_velocity");
  base_velocity_ = base_velocity;
}

void check_pendulum_input(const BalanceInput& in) {
  require_finite(in.com_reference, "BalanceInput.com_reference");
  require_finite(in.com, "BalanceInput.com");
  require_finite(in.com_velocity, "BalanceInput.com_velocity");
  if (!(in.com.z() > 0.0)) {
    std::ostringstream os;
    os << "BalanceInput.com: expected the COM above the floor (z > 0), got z = " << in.com.z();
    throw std::invalid_argument(os.str());
  }
}

void BalanceController::update(const BalanceInput& in, BalanceOutput& out) {
  check_pendulum_input(in);
  require_finite(in.cop, "BalanceInput.cop");

  // 1. Model state (Yamane sec. III-A, Fig. 3): angles from the COM relative to the COP.
  const Eigen::Vector3d d(in.com.x() - in.cop.x(), in.com.y() - in.cop.y(), in.com.z());
  const Eigen::Vector3d d_dot(in.com_velocity.x() - base_velocity_.x(),
                              in.com_velocity.y() - base_velocity_.y(), in.com_velocity.z());
  Eigen::Vector2d theta, theta_dot;
  angles_from_offset(d, d_dot, theta, theta_dot);
  PendulumState s;
  s << in.cop, theta, base_velocity_, theta_dot;

  // 2.–3. u = −K (s − s_ref), s_ref = base under the reference COM, upright, still.
  PendulumState err = s;
  err(kX) -= in.com_reference.x();
  err(kY) -= in.com_reference.y();
  const Eigen::Vector2d u = -(K_ * err);

  // 4. One zero-order-hold step of the linear model.
  const PendulumState next = Ad_ * s + Bd_ * u;
  Eigen::Vector2d cop = next.segment<2>(kX);
  Eigen::Vector2d vel = next.segment<2>(kXDot);
  const Eigen::Vector3d com_pred =
      Eigen::Vector3d(next(kX), next(kY), 0.0) + com_offset(next(kTheta1), next(kTheta2), config_.pendulum.length);

  // 5. Support box.
  bool clamped = false;
  if (config_.clamp_cop) {
    for (int i = 0; i < 2; ++i) {
      if (cop(i) < config_.cop_min(i) || cop(i) > config_.cop_max(i)) {
        cop(i) = std::min(std::max(cop(i), config_.cop_min(i)), config_.cop_max(i));
        vel(i) = 0.0;
        clamped = true;
      }
    }
  }

  if (!u.allFinite() || !next.allFinite() || !com_pred.allFinite()) {
    throw std::runtime_error("BalanceController::update: non-finite result (state " +
                             std::string(s.allFinite() ? "finite" : "non-finite") + "); state kept");
  }
  base_velocity_ = vel;
  out.cop_desired = cop;
  out.com_predicted = com_pred;
  out.base_acceleration = u;
  out.state = s;
  out.state_predicted = next;
  out.cop_clamped = clamped;
}

}  // namespace skinwbc::balance
