#include "sim/humanoid/forearm_sensors.h"

namespace skinwbc::sim {

SkinConfig atlas_forearm_skin_config() {
  SkinConfig c;
  c.radius = 0.045;  // = HumanoidParams::forearm_radius
  c.z_min = 0.01;
  c.z_max = 0.115;
  c.sigma = 0.012;
  return c;
}

FtSensorConfig atlas_arm_ft_config() { return icub_ft_sensor_config(); }

ForearmSensors::ForearmSensors(const HumanoidModel& model, const ForearmSensorsConfig& config)
    : model_(model), skin_(config.skin), noise_(config.ft) {
  // Both links must exist (UrdfError otherwise); sample once so that the
  // readings are valid before the first step.
  model_.forearm_skin_pose();
  model_.arm_ft_truth();
  truth_.n_obstacles = model_.has_obstacle() ? 1 : 0;
}

void ForearmSensors::sample(double dt) {
  contact_ = model_.forearm_contact();
  skin_.update(dt, &contact_, 1, taxels_);  // throws on a bad dt
  truth_.mask = contact_.in_contact ? 1u : 0u;
  truth_.force = contact_.in_contact ? contact_.force_on_forearm_in_world : Vec3{0, 0, 0};
  truth_.point = contact_.in_contact ? contact_.point_in_forearm_frame : Vec3{0, 0, 0};
  truth_.normal_force = contact_.in_contact ? contact_.normal_force : 0.0;
  const HumanoidModel::Vector6 w = model_.arm_ft_truth();
  for (int k = 0; k < 6; ++k) ft_truth_[k] = w[k];
  ft_ = noise_.apply(ft_truth_);
}

}  // namespace skinwbc::sim
