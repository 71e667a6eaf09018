#pragma once
/// @file
/// Dynamic obstacles the simulated arm pushes: free rigid bodies (a bottle,
/// a bin) standing on a table, and the scene that puts them next to the arm.
///
/// @verbatim
///                 ┌────────────────────────────────────────┐
///   tau (N m) ──▶ │                ArmScene                │ ──▶ q, qd (arm)
///                 │ ArmModel + table half-space + N free   │ ──▶ obstacle_pose(i)
///                 │ obstacles, penalty contact (capsule vs │ ──▶ contact(i): ContactInfo
///                 │ cylinder/box, obstacle vs table)       │
///                 └────────────────────────────────────────┘
/// @endverbatim
///
/// Contact model (one Force::Custom per obstacle, see obstacle.cc):
///  * forearm vs obstacle: the forearm (link 3 plus the lumped hand) is a
///    capsule of radius r_c around the segment z ∈ [0, L] of its DH frame
///    (z is the forearm's long axis). With d the signed distance from the
///    segment to the obstacle's solid (cylinder or box), the penetration is
///    δ = r_c − d and the normal force is Hunt–Crossley,
///      f_n = k δ (1 + c δ̇)  (f_n ≥ 0),
///    plus regularized Coulomb friction (Simbody HuntCrossleyForce's law)
///      f_t = −f_n μ(|v_t|) v_t/|v_t|,
///      μ(v) = min(v/v_tr, 1) (μ_d + 2 (μ_s − μ_d) / (1 + (v/v_tr)²)).
///    The force acts at one world point (the capsule's surface point on the
///    line of closest approach), equal and opposite on the two bodies.
///  * obstacle vs table: the table is the fixed half-space z ≤ table_height
///    (world); the same Hunt–Crossley + friction law acts at each vertex of
///    the obstacle's support polygon (8 box corners, or 2 × 8 points on the
///    cylinder's bottom and top rims), so the obstacle slides and can tip.
///
/// Only the forearm touches obstacles (the upper arm and shoulder do not);
/// obstacles do not touch each other.
///
/// Not thread-safe (the ArmModel is not).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "sim/arm_model.h"
#include "sim/arm_params.h"

namespace SimTK {
class GeneralForceSubsystem;
class MobilizedBody;
class SimbodyMatterSubsystem;
class State;
}  // namespace SimTK

namespace skinwbc::sim {

using Vec3 = std::array<double, 3>;

enum class ObstacleShape { kCylinder, kBox };

/// A rigid, upright obstacle. Its body frame is at the geometric centre,
/// axes parallel to the world's at rest; the centre of mass is the
/// geometric centre (a uniform solid: water sloshing is not modelled).
struct ObstacleParams {
  std::string name;
  double mass = 0;                        ///< kg, > 0 (content + container)
  ObstacleShape shape = ObstacleShape::kCylinder;
  double radius = 0;                      ///< m, cylinder only, > 0
  double height = 0;                      ///< m, cylinder only, > 0
  Vec3 half_sizes{0, 0, 0};               ///< m, box only, each > 0
  /// Centre of the obstacle's footprint on the table, world x and y, m. The
  /// scene puts the centre at z = table_height + half height (resting).
  std::array<double, 2> position_xy{0, 0};
  /// Yaw about world z at rest, rad (upright always).
  double yaw = 0;
  double contact_stiffness = 2e4;   ///< N/m, forearm vs obstacle, > 0
  double table_stiffness = 1.5e4;   ///< N/m per support point, > 0
  double dissipation = 5.0;         ///< s/m, Hunt–Crossley c, >= 0 (both contacts)
  double static_friction = 0.5;     ///< μ_s, >= μ_d
  double dynamic_friction = 0.4;    ///< μ_d, >= 0
  double transition_velocity = 0.02;  ///< m/s, v_tr, > 0
};

/// Throws std::invalid_argument naming the field, expected vs got.
void validate(const ObstacleParams& p);

/// 1 L PET bottle full of water (Calandra et al., Sec. IV-C): 1.0 kg water +
/// 0.035 kg bottle, radius 0.04 m, height 0.25 m. Placed where the forearm
/// sweeps (see obstacle.cc, kObstacleX / kObstacleInnerY).
ObstacleParams water_bottle_1l();
/// Plastic bin (0.18 × 0.14 × 0.15 m outside, 0.2 kg) with 2 L of water
/// (Sec. IV-D): 2.2 kg. Same placement rule as the bottle.
ObstacleParams bin_2l();
/// The same bin with 1.3 L of water (Sec. IV-D, the novel obstacle): 1.5 kg.
ObstacleParams bin_1_3l();

/// Scene-level settings.
struct SceneOptions {
  /// Table top, world z, m. Below the forearm capsule over the whole
  /// reference trajectory (lowest capsule point −0.045 m; see obstacle.cc).
  double table_height = -0.06;
  double forearm_radius = 0.03;   ///< m, capsule radius r_c, > 0
  double forearm_length = 0.19;   ///< m, capsule segment z ∈ [0, L] in frame 3 (palm at 0.1998)
};

/// The forearm–obstacle contact at the current state.
struct ContactInfo {
  bool in_contact = false;
  /// Contact point on the capsule surface, forearm (DH frame 3) coordinates, m.
  Vec3 point_in_forearm_frame{0, 0, 0};
  /// Unit contact normal, pointing from the obstacle into the forearm, forearm frame.
  Vec3 normal_in_forearm_frame{0, 0, 0};
  /// Total contact force the obstacle exerts on the forearm, world frame, N.
  Vec3 force_on_forearm_in_world{0, 0, 0};
  double normal_force = 0;  ///< f_n ≥ 0, N
  double penetration = 0;   ///< δ ≥ 0 when in contact, m
};

/// A capsule fixed on a limb body: the points within `radius` of the
/// segment from a to b (limb body frame, m). The arm's forearm is
/// {(0, 0, 0), (0, 0, forearm_length), forearm_radius} in DH frame 3.
struct Capsule {
  Vec3 a{0, 0, 0};
  Vec3 b{0, 0, 0};
  double radius = 0;  ///< m, > 0
};

/// @name Simbody seams shared by ArmScene and the humanoid plant
/// (sim/humanoid/humanoid_model.h): the obstacle body and its contact law,
/// exactly as described at the top of this file. Call before
/// realizeTopology(); the MobilizedBody handles must outlive the system.
/// @{
/// Validates p and adds a free body for it to `matter`, resting upright on
/// the half-space z <= table_height at p.position_xy, p.yaw. Throws
/// std::invalid_argument (validate()).
SimTK::MobilizedBody add_obstacle_body(SimTK::SimbodyMatterSubsystem& matter, const ObstacleParams& p,
                                       double table_height);
/// Adds one Force::Custom to `forces`: capsule on `limb` vs the obstacle,
/// and obstacle vs the table half-space z <= table_height. Throws
/// std::invalid_argument for a capsule with non-finite points or radius <= 0.
void add_obstacle_contact_force(SimTK::GeneralForceSubsystem& forces, const SimTK::MobilizedBody& limb,
                                const Capsule& capsule, const SimTK::MobilizedBody& obstacle,
                                const ObstacleParams& p, double table_height);
/// The limb–obstacle contact in s (realized to Stage::Velocity): point and
/// normal in the limb's body frame, force in world. No allocation.
ContactInfo capsule_contact(const SimTK::State& s, const SimTK::MobilizedBody& limb, const Capsule& capsule,
                            const SimTK::MobilizedBody& obstacle, const ObstacleParams& p);
/// @}

/// The arm plus a table and 0..N obstacles; owns the ArmModel.
///
/// Inputs: the joint torque (arm().set_torque()), held over step(dt).
/// Outputs: the arm's state (arm()), each obstacle's pose and the current
/// forearm contact with it.
class ArmScene {
 public:
  /// Adds the table and obstacles through ArmModel's seams and calls
  /// finalize_topology(). Throws std::invalid_argument on bad parameters.
  ArmScene(const ArmParams& arm_params, const std::vector<ObstacleParams>& obstacles,
           const SceneOptions& options = {}, const ArmSimOptions& sim_options = {});
  ~ArmScene();
  ArmScene(const ArmScene&) = delete;
  ArmScene& operator=(const ArmScene&) = delete;

  ArmModel& arm() { return arm_; }
  const ArmModel& arm() const { return arm_; }
  const SceneOptions& options() const { return options_; }
  int num_obstacles() const { return static_cast<int>(obstacles_.size()); }
  const ObstacleParams& obstacle(int i) const;

  /// arm().step(dt): advances arm and obstacles together, then realizes the
  /// state to Stage::Acceleration (Simbody allocates while doing so), so
  /// that sensor sampling afterwards (FtSensor::read) allocates nothing.
  void step(double dt);

  /// Pose of obstacle i's body frame (its centre) in world.
  Pose obstacle_pose(int i) const;
  /// Linear velocity of obstacle i's centre, world, m/s.
  Vec3 obstacle_velocity(int i) const;
  /// Forearm contact with obstacle i at the current state. No allocation.
  ContactInfo contact(int i) const;
  /// Same, at arbitrary arm joint angles q (obstacles where they are now,
  /// zero velocities): for placing obstacles along a trajectory. Uses a
  /// scratch state; allocates nothing after the first call.
  ContactInfo contact_at(int i, const ArmModel::Vec& q) const;

 private:
  struct Impl;
  ArmModel arm_;
  SceneOptions options_;
  std::vector<ObstacleParams> obstacles_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinwbc::sim
