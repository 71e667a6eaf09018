#include "sim/arm_hardware.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace skinwbc::sim {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sim hardware: " + what);
}
}  // namespace

ArmHardware::ArmHardware(const ArmParams& params, const HardwareConfig& config,
                         const std::vector<ObstacleParams>& obstacles)
    : scene_(params, obstacles), config_(config), rng_(config.seed) {
  require(config.dt > 0.0 && config.dt <= 0.1, "dt must be in (0, 0.1] s");
  require(config.encoder_noise >= 0.0 && config.velocity_noise >= 0.0 &&
              config.torque_noise >= 0.0,
          "noise levels must be >= 0");
  require(config.watchdog_timeout > 0.0, "watchdog_timeout must be > 0");
  for (int j = 0; j < kArmDof; ++j) {
    require(config.damping[j] >= 0.0, "damping must be >= 0");
    tau_max_[j] = params.joints[j].tau_max;
  }
}

CommandVerdict ArmHardware::submit(const double* tau, std::uint32_t n) {
  if (n != static_cast<std::uint32_t>(kArmDof)) {
    ++rejected_;
    return CommandVerdict::kRejectedSize;
  }
  for (int j = 0; j < kArmDof; ++j) {
    if (!std::isfinite(tau[j])) {
      ++rejected_;
      return CommandVerdict::kRejectedNonFinite;
    }
  }
  bool clamped = false;
  for (int j = 0; j < kArmDof; ++j) {
    command_[j] = std::clamp(tau[j], -tau_max_[j], tau_max_[j]);
    clamped = clamped || command_[j] != tau[j];
  }
  if (clamped) ++clamped_;
  since_valid_ = 0.0;
  damping_ = false;
  return clamped ? CommandVerdict::kClamped : CommandVerdict::kAccepted;
}

void ArmHardware::step() {
  if (since_valid_ > config_.watchdog_timeout) damping_ = true;
  if (damping_) {
    const auto qd = scene_.arm().velocity();
    for (int j = 0; j < kArmDof; ++j) {
      applied_[j] = std::clamp(-config_.damping[j] * qd[j], -tau_max_[j], tau_max_[j]);
    }
  } else {
    applied_ = command_;
  }
  scene_.arm().set_torque(applied_);
  scene_.step(config_.dt);
  since_valid_ += config_.dt;
  ++steps_;
}

void ArmHardware::read(SensorReading& out) {
  const auto& arm = scene_.arm();
  const auto q = arm.position();
  const auto qd = arm.velocity();
  const auto tau = arm.joint_torque();
  for (int j = 0; j < kArmDof; ++j) {
    out.q[j] = q[j] + config_.encoder_noise * normal_(rng_);
    out.qd[j] = qd[j] + config_.velocity_noise * normal_(rng_);
    out.tau[j] = tau[j] + config_.torque_noise * normal_(rng_);
  }
}

}  // namespace skinwbc::sim
