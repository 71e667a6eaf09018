#include "sim/ft_sensor.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Simbody.h>

namespace skinwbc::sim {
namespace {
[[noreturn]] void bad(const std::string& what, const char* expected, double got) {
  std::ostringstream os;
  os << "FtSensorConfig: " << what << " must be " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}
}  // namespace

FtSensorConfig icub_ft_sensor_config() {
  FtSensorConfig c;
  c.bias = {1.5, -2.0, 0.8, 0.05, -0.08, 0.03};
  c.noise_std = {0.1, 0.1, 0.1, 0.005, 0.005, 0.005};
  return c;
}

FtNoiseModel::FtNoiseModel(const FtSensorConfig& config)
    : bias_(config.bias), noise_std_(config.noise_std), rng_(config.seed) {
  for (int k = 0; k < 6; ++k) {
    if (!std::isfinite(bias_[k])) bad("bias[" + std::to_string(k) + "]", "finite", bias_[k]);
    if (!(noise_std_[k] >= 0) || !std::isfinite(noise_std_[k])) {
      bad("noise_std[" + std::to_string(k) + "]", "finite and >= 0", noise_std_[k]);
    }
  }
}

Wrench FtNoiseModel::apply(const Wrench& truth) {
  Wrench w = truth;
  for (int k = 0; k < 6; ++k) {
    w[k] += bias_[k];
    if (noise_std_[k] > 0) w[k] += noise_std_[k] * normal_(rng_);
  }
  return w;
}

FtSensor::FtSensor(const ArmScene& scene, const FtSensorConfig& config)
    : scene_(scene), config_(config), noise_(config) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(config_.position_in_upper_arm[k])) {
      bad("position_in_upper_arm[" + std::to_string(k) + "]", "finite",
          config_.position_in_upper_arm[k]);
    }
  }
  const ArmParams& p = scene_.arm().params();
  distal_mass_ = p.links[2].mass + p.links[3].mass;
}

Wrench cut_wrench(const SimTK::MultibodySystem& system, const SimTK::State& s,
                  const SimTK::MobilizedBody* const* distal, int n_distal,
                  const SimTK::MobilizedBody& sensor_body, const Vec3& position_in_sensor_body) {
  const SimTK::Vector_<SimTK::SpatialVec>& applied =
      system.getRigidBodyForces(s, SimTK::Stage::Dynamics);
  const SimTK::Transform& X_G2 = sensor_body.getBodyTransform(s);
  const SimTK::Vec3 p_S = X_G2 * SimTK::Vec3(position_in_sensor_body[0], position_in_sensor_body[1],
                                             position_in_sensor_body[2]);
  // Wrench (about p_S, world) that the proximal part exerts on the distal one.
  SimTK::Vec3 f_pd(0), m_pd(0);
  for (int i = 0; i < n_distal; ++i) {
    const SimTK::MobilizedBody& b = *distal[i];
    const SimTK::Transform& X_GB = b.getBodyTransform(s);
    const SimTK::MassProperties& mp = b.getBodyMassProperties(s);
    const double m = mp.getMass();
    const SimTK::Vec3 c_G = X_GB.R() * mp.getMassCenter();  // COM offset from origin, world axes
    const SimTK::Vec3& w = b.getBodyAngularVelocity(s);
    const SimTK::SpatialVec& A = b.getBodyAcceleration(s);  // (α, a_origin)
    const SimTK::Vec3 a_com = A[1] + A[0] % c_G + w % (w % c_G);
    const SimTK::Inertia I_c_B = mp.calcCentralInertia();
    const SimTK::Inertia I_c_G = I_c_B.reexpress(~X_GB.R());
    const SimTK::Vec3 f_in = m * a_com;
    const SimTK::Vec3 m_in = I_c_G * A[0] + w % (I_c_G * w) + (X_GB.p() + c_G - p_S) % f_in;
    const SimTK::SpatialVec& F = applied[b.getMobilizedBodyIndex()];  // (moment about origin, force)
    const SimTK::Vec3 m_app = F[0] + (X_GB.p() - p_S) % F[1];
    f_pd += f_in - F[1];
    m_pd += m_in - m_app;
  }
  // Distal on proximal = −(proximal on distal); express in sensor axes.
  const SimTK::Vec3 f_S = ~X_G2.R() * (-f_pd);
  const SimTK::Vec3 m_S = ~X_G2.R() * (-m_pd);
  return Wrench{f_S[0], f_S[1], f_S[2], m_S[0], m_S[1], m_S[2]};
}

Wrench FtSensor::true_wrench() const {
  const ArmModel& arm = scene_.arm();
  const SimTK::State& s = arm.state();
  arm.system().realize(s, SimTK::Stage::Acceleration);
  const SimTK::MobilizedBody* distal[kArmDof - 2] = {&arm.link(2), &arm.link(3)};
  return cut_wrench(arm.system(), s, distal, kArmDof - 2, arm.upper_arm(), config_.position_in_upper_arm);
}

Wrench FtSensor::read() { return noise_.apply(true_wrench()); }

}  // namespace skinwbc::sim
