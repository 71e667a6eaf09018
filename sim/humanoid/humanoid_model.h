#pragma once
/// @file
/// The humanoid PLANT (Atlas v4 from URDF, in Simbody): what the sim process
/// steps. It knows nothing about DDS.
///
/// @verbatim
///                         ┌──────────────────────────────────────┐
///   τ (28, N m) ────────▶ │             HumanoidModel            │ ──▶ truth: pelvis pose/twist, q, q̇,
///   push(body, F, p, T) ─▶ │ Free pelvis + 28 Pins, gravity,      │          COM, foot contact force + COP
///   set_external_force ──▶ │ joint damping + compliant limit stops│ ──▶ encoders q + noise
///                         │ compliant foot-ground contact with   │ ──▶ joint torque sensors τ_J + noise
///                         │ friction (16 spheres on the soles)   │ ──▶ ankle 6-axis F/T (bias + noise)
///                         └──────────────────────────────────────┘
/// @endverbatim
///
/// Dynamics (Yamane eq. (3) plus the plant's own terms):
///   M(q) u̇ + c + g = S (τ − b q̇ + τ_stop(q, q̇)) + Σ J_iᵀ f_contact,i + Jᵀ F_push
/// with τ clamped to ±torque_limit_scale · effort (URDF <limit effort>), b the
/// viscous joint damping (URDF <dynamics damping> unless overridden), τ_stop
/// a compliant stop (Simbody MobilityLinearStop) that is zero inside the URDF
/// [lower, upper], and f_contact from Simbody's SmoothSphereHalfSpaceForce
/// (Hunt-Crossley normal force + Stribeck-like friction) between spheres at
/// the sole's corners and edge midpoints and the ground half-space z < 0.
/// The body tree is built exactly as HumanoidDynamics builds it
/// (build_humanoid_tree), so the joint order, u layout and link lumping are
/// the same: u = [ω_pelvis (world); v_pelvis (world); q̇ in joint_names()].
///
/// Sensors, sampled once at the end of every step() (deterministic for a
/// given seed and call sequence):
///  - encoders: q + N(0, encoder_noise_std²) per joint;
///  - joint torque sensors: τ_J = τ − b q̇ (the torque the transmission
///    carries; the end-stop reaction is not included) + N(0, torque_noise_std²);
///  - ankle F/T, per foot: the wrench the foot exerts on the talus through
///    the ankle (i.e. what a load cell between them reads with the foot as the
///    load), at the ankle joint centre (foot frame origin), expressed in the
///    foot frame, [force (N); moment (N m)]. Statically it equals the
///    ground's contact wrench on the foot plus the foot's weight (so F_z ≈
///    +(foot load − foot weight) when flat). Truth = Simbody's mobilizer
///    reaction of the akx joint; measured = truth + bias + white noise.
///
/// Contact truth per foot: the total ground force on the foot (world), the
/// centre of pressure on the ground plane (world) and the free moment about
/// it; in_contact when F_z > 1 N.
///
/// Right forearm and arm F/T (the 4-DoF arm's sensors on Atlas; layout and
/// placement in docs/SIM_SENSORS.md, readings with noise in
/// sim/humanoid/forearm_sensors.h):
///  - obstacle (HumanoidParams::obstacle, none by default): one of the arm's
///    obstacles (sim/obstacle.h) as a free Simbody body on a stand (the
///    half-space z <= obstacle_stand_height, which only the obstacle
///    touches), with the arm's contact law (Hunt–Crossley + regularized
///    Coulomb, obstacle.h) against a capsule on the forearm link. With no
///    obstacle nothing is added to the system: the plant is the same as
///    without this feature, bit for bit.
///  - the forearm skin frame S: origin at the forearm link origin (the
///    r_arm_wry joint), z_S along the forearm towards the hand (link −y),
///    x_S = link x, y_S = link z. The capsule is z_S ∈ [0, forearm_length],
///    radius forearm_radius (Atlas's r_farm collision cylinder:
///    0.125 m × 0.045 m). forearm_contact() reports point and normal in S.
///  - arm F/T truth: the wrench the distal part (arm_ft_link and every body
///    below it: r_uarm, r_larm, r_farm, r_hand, plus the obstacle contact)
///    exerts on the proximal part, about arm_ft_position (arm_ft_link
///    frame), in that link's axes — the Newton–Euler cut of sim/ft_sensor.h
///    (ASSUMPTION, as on the arm: all of arm_ft_link's mass is distal).
///
/// Not thread-safe. step() does not allocate in our code; Simbody's
/// integrator and realize calls allocate small temporaries internally.

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/humanoid/humanoid_dynamics.h"
#include "sim/humanoid/urdf_robot.h"
#include "sim/obstacle.h"

namespace SimTK {
class MultibodySystem;
class State;
}  // namespace SimTK

namespace skinwbc::sim {

/// Fixed-step explicit integrators offered for the plant (Simbody's); see
/// HumanoidParams::max_step and the measurements in humanoid_model.cc.
enum class PlantIntegrator { kRungeKutta3, kRungeKutta2, kSemiExplicitEuler2, kRungeKuttaMerson };

/// A slightly crouched double-support stance with the feet flat and parallel
/// to the pelvis (hip pitch + knee + ankle pitch = 0), arms down at the sides.
std::map<std::string, double> atlas_crouched_stance();

/// Top of Atlas's obstacle stand, world z, m: the default placement (see
/// place_beside_atlas_right_arm()).
inline constexpr double kAtlasObstacleStandHeight = 1.30;

/// One of the arm's obstacles moved to where Atlas's right forearm meets it
/// in the teapot's "spout" move (deploy/motions/teapot.motion, 3 s to 5 s:
/// r_arm_shx 1.3 → 0.25, r_arm_elx −0.3 → −1.4; measured sweep in
/// humanoid_model.cc): centred at x = 0.20 m, inner face (towards the robot)
/// at y = −0.74 m, on the stand at kAtlasObstacleStandHeight. Mass, size,
/// stiffness, damping and friction are the arm's.
ObstacleParams place_beside_atlas_right_arm(ObstacleParams p);
/// "none" → nullopt; "water_bottle_1l", "bin_2l", "bin_1_3l" → the arm's
/// preset, placed by place_beside_atlas_right_arm(). Throws
/// std::invalid_argument naming the choices for anything else.
std::optional<ObstacleParams> atlas_obstacle(const std::string& name);

struct HumanoidParams {
  std::string urdf_path = kDefaultAtlasUrdf;
  FootGeometry feet;

  /// @name Foot-ground contact (SmoothSphereHalfSpaceForce per sphere)
  /// @{
  /// Plane-strain modulus E, Pa: ≈ 1 mm penetration per sphere under the
  /// standing robot's weight (see humanoid_model.cc for the stability sizing).
  double contact_stiffness = 5e7;
  double contact_dissipation = 2.0;  ///< Hunt-Crossley c, s/m
  double static_friction = 0.9;
  double dynamic_friction = 0.8;
  double viscous_friction = 0.0;     ///< s/m
  /// Slip speed at which full static friction develops, m/s (no stiction in
  /// this model: it bounds the creep speed under a tangential load).
  double transition_velocity = 0.1;
  double contact_sphere_radius = 0.02;  ///< m; spheres touch the sole plane from above
  /// @}

  /// @name Joints
  /// @{
  /// Viscous joint damping, N m s/rad; unset: each joint's URDF value.
  std::optional<double> joint_damping;
  double limit_stiffness = 1e3;   ///< end stop, N m/rad
  double limit_dissipation = 1.0; ///< end stop Hunt-Crossley-like, s/rad
  double torque_limit_scale = 1.0;  ///< τ is clamped to ± this · URDF effort
  /// Reflected rotor inertia per joint, kg m^2 (see kDefaultJointArmature;
  /// HumanoidDynamicsOptions::joint_armature should match to model it).
  double joint_armature = kDefaultJointArmature;
  /// @}

  double gravity = 9.81;  ///< m/s^2, along −z

  /// @name Sensors
  /// @{
  double encoder_noise_std = 1e-4;  ///< rad
  double torque_noise_std = 0.2;    ///< N m
  /// Constant bias per foot (left, right), [force N; moment N m], sensor frame.
  std::array<Eigen::Matrix<double, 6, 1>, 2> ankle_ft_bias{Eigen::Matrix<double, 6, 1>::Zero(),
                                                           Eigen::Matrix<double, 6, 1>::Zero()};
  double ankle_ft_force_noise_std = 1.0;    ///< N
  double ankle_ft_moment_noise_std = 0.05;  ///< N m
  std::uint64_t seed = 1;
  /// @}

  /// @name Right forearm obstacle and arm F/T (see the file comment)
  /// @{
  /// None (default): no obstacle body and no contact force are built.
  std::optional<ObstacleParams> obstacle;
  double obstacle_stand_height = kAtlasObstacleStandHeight;  ///< m, world z of the stand top
  std::string forearm_link = "r_farm";  ///< carries the capsule and the skin
  double forearm_radius = 0.045;        ///< m, capsule radius (URDF collision cylinder)
  double forearm_length = 0.125;        ///< m, capsule segment z_S ∈ [0, L]
  std::string arm_ft_link = "r_uarm";   ///< the link the arm F/T sensor sits in
  /// Sensor origin in arm_ft_link's frame, m: 2 cm below the r_arm_ely
  /// joint (the shoulder end of the upper arm; the elbow is at y = −0.119).
  Eigen::Vector3d arm_ft_position{0.0, -0.02, 0.0};
  /// @}

  /// Initial joint angles by name (others 0). Checked against joint_names().
  std::map<std::string, double> initial_joint_angles = atlas_crouched_stance();
  /// Initial pelvis x, y and orientation come from the URDF's world joint;
  /// the height is computed in reset() so that the lowest sole points carry
  /// the weight at their static Hertz penetration, plus this offset (m; > 0
  /// starts in the air, e.g. for drop or free-floating tests).
  double initial_height_offset = 0.0;

  /// @name Integration
  /// @{
  PlantIntegrator integrator = PlantIntegrator::kRungeKutta3;
  /// Largest internal step, s: step(dt) takes ceil(dt / max_step) fixed steps.
  double max_step = 5e-4;
  /// @}
};

class HumanoidModel {
 public:
  using Vector = Eigen::VectorXd;
  using Vector6 = Eigen::Matrix<double, 6, 1>;

  struct FootContact {
    Eigen::Vector3d force = Eigen::Vector3d::Zero();        ///< ground on foot, world, N
    Eigen::Vector3d cop = Eigen::Vector3d::Zero();          ///< on z = 0, world, m (sole centre if no contact)
    Eigen::Vector3d moment_at_cop = Eigen::Vector3d::Zero();///< about the COP, world (≈ (0, 0, free moment))
    bool in_contact = false;                                ///< force.z() > 1 N
  };

  /// Loads the URDF, builds the system and calls reset(). Throws UrdfError
  /// (file, links, joint names) or std::invalid_argument (a parameter,
  /// naming it and the expected range).
  explicit HumanoidModel(const HumanoidParams& params = {});
  ~HumanoidModel();
  HumanoidModel(HumanoidModel&&) noexcept;
  HumanoidModel& operator=(HumanoidModel&&) noexcept;
  HumanoidModel(const HumanoidModel&) = delete;
  HumanoidModel& operator=(const HumanoidModel&) = delete;

  int n_joints() const;  ///< 28 for Atlas
  /// URDF tree order (depth first from the pelvis, children in file order);
  /// identical to HumanoidDynamics::joint_names(). For Atlas v4: back_bkz,
  /// back_bky, back_bkx, l_arm_{shz, shx, ely, elx, wry, wrx}, neck_ry,
  /// r_arm_{shz, shx, ely, elx, wry, wrx}, l_leg_{hpz, hpx, hpy, kny, aky,
  /// akx}, r_leg_{hpz, hpx, hpy, kny, aky, akx}.
  const std::vector<std::string>& joint_names() const;
  int joint_index(const std::string& name) const;  ///< throws UrdfError
  const HumanoidParams& params() const;
  const RobotDescription& robot() const;
  /// ±torque_limit_scale · effort, per joint, N m.
  const Vector& torque_limits() const;
  /// The joint angles reset() starts from (joint_names() order).
  const Vector& initial_joint_positions() const;

  /// Back to the initial stance at rest, t = 0, τ = 0, pushes and external
  /// force cleared, noise generator re-seeded with params().seed.
  void reset();

  /// Advances exactly dt (> 0) s holding τ (n_joints() values, clamped to
  /// ±torque_limits()) with ceil(dt / max_step) fixed steps; pushes end
  /// exactly at their end time. Throws std::invalid_argument on non-finite τ
  /// or bad dt, std::runtime_error if the state becomes non-finite.
  void step(const double* tau, double dt);
  void step(const Eigen::Ref<const Vector>& tau, double dt);
  double time() const;
  const Vector& applied_torque() const;  ///< τ after clamping, last step

  /// @name Truth
  /// @{
  Eigen::Vector3d base_position() const;          ///< pelvis origin, world
  Eigen::Quaterniond base_orientation() const;    ///< pelvis, (w, x, y, z)
  Eigen::Vector3d base_angular_velocity() const;  ///< world frame
  Eigen::Vector3d base_linear_velocity() const;   ///< pelvis origin, world frame
  const Vector& joint_positions() const;
  const Vector& joint_velocities() const;
  const Vector& joint_torques() const;  ///< τ_J = τ − b q̇, noise-free
  Eigen::Vector3d com_position() const;
  Eigen::Vector3d com_velocity() const;
  double total_mass() const;
  const FootContact& foot_contact(Foot foot) const;
  const Vector6& ankle_ft_truth(Foot foot) const;
  /// Pose of a link in the world; throws UrdfError for an unknown link.
  Eigen::Isometry3d link_pose(const std::string& link) const;
  /// @}

  /// @name Sensors (sampled at the end of the last step)
  /// @{
  const Vector& encoder_positions() const;
  const Vector& joint_torque_sensors() const;
  const Vector6& ankle_ft(Foot foot) const;
  /// @}

  /// @name Right forearm and arm F/T truth (at the current state; no allocation)
  /// @{
  bool has_obstacle() const;
  /// The obstacle's centre pose, world; throws std::logic_error without one.
  Eigen::Isometry3d obstacle_pose() const;
  /// The forearm skin frame S in the world.
  Eigen::Isometry3d forearm_skin_pose() const;
  /// Capsule–obstacle contact: point and normal in S, force (obstacle on
  /// forearm) in world. in_contact false without an obstacle.
  ContactInfo forearm_contact() const;
  /// (force N; moment N m) distal on proximal about arm_ft_position, in
  /// arm_ft_link axes.
  Vector6 arm_ft_truth() const;
  /// Σ mass of the bodies distal to the arm F/T cut, kg.
  double arm_ft_distal_mass() const;
  /// @}

  /// @name Disturbances
  /// @{
  /// Applies force_world (N) at point_in_body (m, in the URDF frame of link
  /// `body`) from now for `duration` s (impulse = force · duration). Up to
  /// kMaxPushes at once. Throws UrdfError for an unknown body,
  /// std::invalid_argument for non-finite values or duration <= 0,
  /// std::length_error when kMaxPushes are active.
  static constexpr int kMaxPushes = 8;
  void push(const std::string& body, const Eigen::Vector3d& force_world,
            const Eigen::Vector3d& point_in_body, double duration);
  /// A persistent force (topic-driven push) replacing the previous one,
  /// until clear_external_force().
  void set_external_force(const std::string& body, const Eigen::Vector3d& force_world,
                          const Eigen::Vector3d& point_in_body);
  void clear_external_force();
  int active_pushes() const;
  /// @}

  /// Seams for tests and visualisation.
  const SimTK::MultibodySystem& system() const;
  const SimTK::State& state() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinwbc::sim
