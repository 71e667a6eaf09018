#pragma once
/// @file
/// The humanoid's right-forearm skin and right-arm F/T sensor: the 4-DoF
/// arm's sensor models (sim/skin_model.h, sim/ft_sensor.h) read off the
/// Atlas plant's forearm contact and arm cut wrench (HumanoidModel, see
/// sim/humanoid/humanoid_model.h and docs/SIM_SENSORS.md).
///
/// @verbatim
///                       ┌─────────────────────────────────┐
///   HumanoidModel ────▶ │          ForearmSensors         │ ──▶ taxels[384] (uint8, counts)
///   (after each step:   │ SkinModel (384 taxels on r_farm)│ ──▶ ft (f, m), arm_ft_link axes
///    forearm_contact,   │ FtNoiseModel (bias + noise)     │ ──▶ contact_truth (force, point,
///    arm_ft_truth)      │                                 │          normal force, mask)
///   dt (s) ───────────▶ └─────────────────────────────────┘
/// @endverbatim
///
/// sample(dt) once after every HumanoidModel::step() (dt = that step's
/// length): the skin integrates its lag and noise over dt. The sensors draw
/// from their own generators (skin.seed, ft.seed), never the plant's, so
/// adding them leaves the plant's trajectory and its other sensors
/// unchanged. sample() allocates nothing. Keeps a reference to the model,
/// which must outlive it. Not thread-safe.

#include <cstdint>

#include "sim/ft_sensor.h"
#include "sim/humanoid/humanoid_model.h"
#include "sim/skin_model.h"

namespace skinwbc::sim {

/// The arm's skin on Atlas's bigger forearm: the same 16 × 24 layout and
/// noise model over the capsule (radius 0.045 m) in the skin frame S, rings
/// from z_S = 0.01 to 0.115 m (r_farm runs 0 … 0.119 m to the r_arm_wrx
/// joint), σ = 0.012 m (the arm's 0.01 m scaled to the ≈ 12 mm taxel pitch).
SkinConfig atlas_forearm_skin_config();
/// The arm's F/T figures (icub_ft_sensor_config(): bias and noise); its
/// position_in_upper_arm is not used (HumanoidParams::arm_ft_position
/// places the humanoid's sensor).
FtSensorConfig atlas_arm_ft_config();

struct ForearmSensorsConfig {
  SkinConfig skin = atlas_forearm_skin_config();
  FtSensorConfig ft = atlas_arm_ft_config();
};

/// The forearm contact's ground truth, as the arm's contact_truth topic
/// carries it (labels and evaluation only).
struct ForearmContactTruth {
  Vec3 force{0, 0, 0};        ///< obstacle on forearm, world, N
  Vec3 point{0, 0, 0};        ///< contact point, skin frame S, m (0 without contact)
  double normal_force = 0;    ///< N
  std::uint32_t mask = 0;     ///< bit 0: the obstacle touches the forearm
  std::uint32_t n_obstacles = 0;  ///< 0 or 1
};

class ForearmSensors {
 public:
  static constexpr int kNumTaxels = SkinModel::kNumTaxels;

  /// Throws std::invalid_argument (SkinConfig / FtSensorConfig field) and,
  /// when the URDF lacks HumanoidParams::forearm_link or arm_ft_link,
  /// UrdfError naming it.
  explicit ForearmSensors(const HumanoidModel& model, const ForearmSensorsConfig& config = {});

  /// Samples the model's current state; dt > 0 s (throws otherwise).
  void sample(double dt);

  const std::uint8_t (&taxels() const)[kNumTaxels] { return taxels_; }
  const Wrench& ft() const { return ft_; }             ///< truth + bias + noise
  const Wrench& ft_truth() const { return ft_truth_; }
  const ContactInfo& contact() const { return contact_; }  ///< point, normal in S
  const ForearmContactTruth& contact_truth() const { return truth_; }
  const SkinModel& skin() const { return skin_; }

 private:
  const HumanoidModel& model_;
  SkinModel skin_;
  FtNoiseModel noise_;
  ContactInfo contact_{};
  ForearmContactTruth truth_{};
  Wrench ft_{}, ft_truth_{};
  std::uint8_t taxels_[kNumTaxels] = {};
};

}  // namespace skinwbc::sim
