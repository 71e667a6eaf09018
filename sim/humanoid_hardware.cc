#include "sim/humanoid_hardware.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace skinwbc::sim {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("humanoid hardware: " + what);
}
bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }
}  // namespace

HumanoidHardware::HumanoidHardware(const HumanoidParams& params,
                                   const HumanoidHardwareConfig& config)
    : model_(params), config_(config), rng_(config.seed) {
  require(config.dt > 0.0 && config.dt <= 0.1, "dt must be in (0, 0.1] s, got " + std::to_string(config.dt));
  require(config.velocity_noise >= 0.0, "velocity_noise must be >= 0");
  require(config.watchdog_timeout > 0.0, "watchdog_timeout must be > 0");
  require(config.damping >= 0.0, "damping must be >= 0");
  for (std::size_t i = 0; i < config.pushes.size(); ++i) {
    const auto& p = config.pushes[i];
    const std::string which = "push " + std::to_string(i) + ": ";
    try {
      model_.robot().require_link(p.body, which + "body");
    } catch (const UrdfError& e) {
      throw std::invalid_argument("humanoid hardware: " + which + "no link '" + p.body + "' to push (" + e.what() + ")");
    }
    require(std::isfinite(p.start) && p.start >= 0.0, which + "start must be >= 0 s");
    require(std::isfinite(p.duration) && p.duration > 0.0, which + "duration must be > 0 s");
    require(finite(p.force) && finite(p.point), which + "force and point must be finite");
  }
  const int n = model_.n_joints();
  command_ = Vector::Zero(n);
  applied_ = Vector::Zero(n);
  push_started_.assign(config.pushes.size(), false);
  push_end_.reserve(config.pushes.size() + 64);
  push_forces_.reserve(config.pushes.size() + 64);
}

CommandVerdict HumanoidHardware::submit(const double* tau, std::uint32_t n) {
  const int nj = model_.n_joints();
  if (n != static_cast<std::uint32_t>(nj)) {
    ++rejected_;
    return CommandVerdict::kRejectedSize;
  }
  for (int j = 0; j < nj; ++j) {
    if (!std::isfinite(tau[j])) {
      ++rejected_;
      return CommandVerdict::kRejectedNonFinite;
    }
  }
  const auto& lim = model_.torque_limits();
  bool clamped = false;
  for (int j = 0; j < nj; ++j) {
    command_[j] = std::clamp(tau[j], -lim[j], lim[j]);
    clamped = clamped || command_[j] != tau[j];
  }
  if (clamped) ++clamped_;
  since_valid_ = 0.0;
  damping_ = false;
  return clamped ? CommandVerdict::kClamped : CommandVerdict::kAccepted;
}

void HumanoidHardware::push(const std::string& body, const Eigen::Vector3d& force,
                            const Eigen::Vector3d& point, double duration) {
  model_.push(body, force, point, duration);  // validates, throws
  if (push_end_.size() == push_end_.capacity()) {  // keep the loop allocation-free
    for (std::size_t i = push_end_.size(); i-- > 0;) {
      if (push_end_[i] <= model_.time()) {
        push_end_.erase(push_end_.begin() + static_cast<long>(i));
        push_forces_.erase(push_forces_.begin() + static_cast<long>(i));
      }
    }
  }
  push_end_.push_back(model_.time() + duration);
  push_forces_.push_back(force);
}

void HumanoidHardware::step() {
  const double t0 = model_.time();
  for (std::size_t i = 0; i < config_.pushes.size(); ++i) {
    const auto& p = config_.pushes[i];
    // A push starts at the first step that begins at or after its start.
    if (!push_started_[i] && t0 + 1e-12 >= p.start) {
      push_started_[i] = true;
      push(p.body, p.force, p.point, p.duration);
    }
  }
  push_force_.setZero();
  for (std::size_t i = 0; i < push_end_.size(); ++i) {
    if (push_end_[i] > t0 + 1e-12) push_force_ += push_forces_[i];
  }
  if (since_valid_ > config_.watchdog_timeout) damping_ = true;
  if (damping_) {
    const auto& qd = model_.joint_velocities();
    const auto& lim = model_.torque_limits();
    for (int j = 0; j < model_.n_joints(); ++j) {
      applied_[j] = std::clamp(-config_.damping * qd[j], -lim[j], lim[j]);
    }
  } else {
    applied_ = command_;
  }
  model_.step(applied_.data(), config_.dt);
  since_valid_ += config_.dt;
  ++steps_;
}

void HumanoidHardware::read(Vector& q, Vector& qd, Vector& tau) {
  q = model_.encoder_positions();
  qd = model_.joint_velocities();
  for (Eigen::Index j = 0; j < qd.size(); ++j) qd[j] += config_.velocity_noise * normal_(rng_);
  tau = model_.joint_torque_sensors();
}

}  // namespace skinwbc::sim
