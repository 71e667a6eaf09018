#pragma once
/// @file
/// The test controller that holds the simulated Atlas standing, for the
/// plant's unit tests (humanoid_model_test.cc, humanoid_skin_test.cc).
#include <Eigen/Core>
#include <algorithm>
#include <string>

#include "sim/humanoid/humanoid_dynamics.h"
#include "sim/humanoid/humanoid_model.h"

namespace skinwbc::sim::testing {

// Joint PD about a target (the initial stance unless moved) plus the static
// torque S (g − Σ J_cᵀ w_c) for a model contact distribution: the weight split between the feet by the
// COM's lateral position, each foot's COP under the COM in x (cf. Yamane
// eq. (3) at rest). Using the *measured* wrenches instead would be neutrally
// stable in the COP (the feed-forward holds whatever COP it sees). Stiff
// legs and back (the ankles must exceed m g h ≈ 1.6e3 N m/rad together).
class StandController {
 public:
  explicit StandController(const HumanoidModel& plant)
      : dyn_(plant.robot(), HumanoidDynamicsOptions{}), target_(plant.initial_joint_positions()),
        tau_(plant.n_joints()) {
    const int n = plant.n_joints();
    kp_.resize(n);
    kd_.resize(n);
    for (int i = 0; i < n; ++i) {
      const std::string& name = plant.joint_names()[i];
      if (name.find("_leg_") != std::string::npos || name.find("back_") != std::string::npos) {
        kp_[i] = 2000;
        kd_[i] = 40;
      } else if (name == "neck_ry") {
        kp_[i] = 20;
        kd_[i] = 0.5;
      } else {
        kp_[i] = 300;
        kd_[i] = 5;
      }
    }
  }

  void set_target(int joint, double q) { target_[joint] = q; }

  const Eigen::VectorXd& torque(const HumanoidModel& p) {
    dyn_.set_state(p.base_position(), p.base_orientation(), p.base_angular_velocity(), p.base_linear_velocity(),
                   p.encoder_positions(), p.joint_velocities());
    Eigen::VectorXd gen = dyn_.gravity();
    const double mg = dyn_.total_mass() * 9.81;
    const Eigen::Vector3d com = dyn_.com_position();
    const Eigen::Vector3d pl = dyn_.contact_point(Foot::kLeft), pr = dyn_.contact_point(Foot::kRight);
    const double left = std::clamp((com.y() - pr.y()) / (pl.y() - pr.y()), 0.0, 1.0);
    for (Foot f : {Foot::kLeft, Foot::kRight}) {
      const double fz = (f == Foot::kLeft ? left : 1.0 - left) * mg;
      const Eigen::Vector3d sole = dyn_.contact_point(f);
      const Eigen::Vector3d cop(com.x(), sole.y(), sole.z());
      Eigen::Matrix<double, 6, 1> w;
      w << 0, 0, fz, (cop - sole).cross(Eigen::Vector3d(0, 0, fz));
      gen -= dyn_.contact_jacobian(f).transpose() * w;
    }
    tau_ = gen.tail(p.n_joints()) + kp_.cwiseProduct(target_ - p.encoder_positions()) -
           kd_.cwiseProduct(p.joint_velocities());
    return tau_;
  }

 private:
  HumanoidDynamics dyn_;
  Eigen::VectorXd target_, kp_, kd_, tau_;
};

}  // namespace skinwbc::sim::testing
