#pragma once
/// @file
/// Controller-side rigid-body model of the humanoid (Atlas v4), built from
/// the same URDF as the plant (humanoid_model.h): what the inverse-dynamics
/// process and the whole-body optimiser evaluate. No contact, no friction, no
/// joint stops: only the terms of the floating-base equation of motion
///
///     M(q) u̇ + c(q, u) + g(q) = S τ_J + J_cᵀ(q) f_c          (Yamane eq. (3))
///
/// and the contact kinematics J_c, J̇_c u of eq. (2).
///
/// @verbatim
///   set_state(base pose, base twist, q, q̇) ──▶ HumanoidDynamics ──▶ M (34x34), c+g, g (34)
///                                                                ──▶ J_c, J̇_c u per foot (6x34, 6)
///                                                                ──▶ COM, COM velocity, J_com (3x34)
///                                                                ──▶ sole corners, link poses
/// @endverbatim
///
/// Generalized velocity u (nu = 6 + n_joints = 34), Simbody's Free-mobilizer
/// layout: u = [ω_pelvis (3, world frame); v_pelvis origin (3, world);
/// q̇ (n_joints, in joint_names() order)]. Configuration: pelvis position
/// (world), pelvis orientation quaternion (w, x, y, z), q. The joint order is
/// the URDF tree order (depth first from the pelvis, children in file
/// order), identical to HumanoidModel::joint_names().
///
/// Model uncertainty (Yamane §IV-B): `mass_scale` multiplies every link's
/// mass and inertia and the joint armature (the "CAD is off" model; M and g
/// scale linearly), and
/// `com_offset` is added to the reported COM position (the paper's constant
/// COM correction; it does not change M, c or g).
///
/// Link lumping: links joined by fixed joints, and non-actuated joints (a
/// continuous joint without <limit effort>, Atlas's spinning `hokuyo_joint`,
/// locked at 0), are merged into one Simbody body; see build_humanoid_tree().
///
/// Allocation: after construction our code allocates nothing (Simbody
/// matrices/vectors and Eigen outputs are sized once; set_state() and the
/// COM position/velocity are allocation-free). Simbody's own operators
/// allocate small temporaries inside each call (measured, Simbody 3.7:
/// calcM ~106 blocks, calcResidualForceIgnoringConstraints ~10, Jᵀ products
/// ~4, calcFrameJacobian ~34); humanoid_dynamics_test checks that this does
/// not grow and prints it. Not thread-safe.

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/humanoid/urdf_robot.h"

namespace SimTK {
class SimbodyMatterSubsystem;
}  // namespace SimTK

namespace skinwbc::sim {

/// The feet and their soles (Atlas v4: the foot collision box 0.26 x
/// 0.124887 x 0.05 at xyz 0.048 0 -0.056119 in the foot frame; its bottom
/// face is the sole, at z = -0.081119).
struct FootGeometry {
  std::string left_link = "l_foot";
  std::string right_link = "r_foot";
  /// Sole centre in the foot frame, m: the contact point of the Jacobians.
  Eigen::Vector3d sole_center{0.048, 0.0, -0.081119};
  double sole_length = 0.26;      ///< along the foot x axis, m
  double sole_width = 0.124887;   ///< along the foot y axis, m
};

enum class Foot { kLeft = 0, kRight = 1 };

/// How a RobotDescription maps onto a Simbody tree; shared by the plant and
/// the controller-side model so both number bodies and joints identically.
struct HumanoidTree {
  std::vector<std::string> joint_names;  ///< mobilized joints, tree order
  std::vector<int> joint_urdf;           ///< index of each into RobotDescription::joints
  std::vector<int> joint_mobod;          ///< Simbody MobilizedBodyIndex of each joint's child body
  std::vector<int> link_mobod;           ///< per link: index of the body that carries it
  std::vector<Eigen::Isometry3d> link_in_body;  ///< per link: X_BL, link frame in its body frame
  int base_mobod = -1;                   ///< the Free-mobilized base body
  double total_mass = 0;                 ///< after mass_scale, kg
};

/// Adds the robot to `matter`: a Free mobilizer from Ground to the base
/// (which must be floating), a Pin about the URDF axis for each actuated
/// revolute/continuous joint (q = the URDF joint angle), and every other link
/// welded into its parent's body by lumping its mass, COM and inertia
/// (parallel-axis theorem) into that body. Masses and inertias are
/// multiplied by mass_scale (> 0). Each Pin's child body also gets the
/// joint's armature (reflected rotor inertia, kg m^2, >= 0): a massless thin
/// disk about the joint axis (axial J, transverse J/2), also multiplied by
/// mass_scale so that M scales exactly (Yamane §IV-B scales M). Throws
/// UrdfError for joint types the humanoid models do not support (actuated
/// prismatic/planar/floating).
HumanoidTree build_humanoid_tree(const RobotDescription& robot, double mass_scale, double armature,
                                 SimTK::SimbodyMatterSubsystem& matter);

/// Default reflected rotor inertia per joint, kg m^2 (both models): it keeps
/// the light feet's rocking and friction modes inside the plant's explicit
/// integrator's stability region (humanoid_model.cc) and is the same in the
/// controller-side model unless set otherwise.
inline constexpr double kDefaultJointArmature = 0.05;

struct HumanoidDynamicsOptions {
  std::string urdf_path = kDefaultAtlasUrdf;
  double mass_scale = 1.0;                               ///< > 0
  Eigen::Vector3d com_offset = Eigen::Vector3d::Zero();  ///< added to com_position(), m
  double gravity = 9.81;                                 ///< m/s^2, along -z of the world
  double joint_armature = kDefaultJointArmature;         ///< kg m^2 per joint, >= 0
  FootGeometry feet;
};

class HumanoidDynamics {
 public:
  static constexpr int kBaseDofs = 6;
  using Matrix = Eigen::MatrixXd;
  using Vector = Eigen::VectorXd;
  using Matrix6N = Eigen::Matrix<double, 6, Eigen::Dynamic>;
  using Matrix3N = Eigen::Matrix<double, 3, Eigen::Dynamic>;
  using Vector6 = Eigen::Matrix<double, 6, 1>;
  using Corners = std::array<Eigen::Vector3d, 4>;

  /// Loads options.urdf_path. Throws UrdfError (file, links) or
  /// std::invalid_argument (options).
  explicit HumanoidDynamics(const HumanoidDynamicsOptions& options = {});
  /// From an already loaded description (options.urdf_path is ignored).
  HumanoidDynamics(const RobotDescription& robot, const HumanoidDynamicsOptions& options);
  ~HumanoidDynamics();
  HumanoidDynamics(HumanoidDynamics&&) noexcept;
  HumanoidDynamics& operator=(HumanoidDynamics&&) noexcept;
  HumanoidDynamics(const HumanoidDynamics&) = delete;
  HumanoidDynamics& operator=(const HumanoidDynamics&) = delete;

  int n_joints() const;
  int nu() const { return kBaseDofs + n_joints(); }
  const std::vector<std::string>& joint_names() const;
  /// Index in joint_names() of a joint; throws UrdfError naming the list.
  int joint_index(const std::string& name) const;
  const RobotDescription& robot() const;
  const HumanoidDynamicsOptions& options() const;
  const HumanoidTree& tree() const;
  double total_mass() const;  ///< sum of (scaled) link masses, kg

  /// Sets the configuration and velocity all queries refer to. base_quat is
  /// (w, x, y, z), normalized here (|norm − 1| must be < 1e-2); q and qd have
  /// n_joints() entries. Throws std::invalid_argument on a wrong size or a
  /// non-finite value (naming the field and index).
  void set_state(const Eigen::Vector3d& base_pos, const Eigen::Quaterniond& base_quat,
                 const Eigen::Vector3d& base_angvel_world, const Eigen::Vector3d& base_linvel_world,
                 const Eigen::Ref<const Vector>& q, const Eigen::Ref<const Vector>& qd);

  /// M(q), nu x nu, symmetric positive definite (Simbody calcM).
  const Matrix& mass_matrix();
  /// c(q, u) + g(q): the generalized force that gives u̇ = 0 (eq. (3) with
  /// τ_J = 0, f_c = 0, moved to the right-hand side).
  const Vector& bias();
  /// g(q) = −Jᵀ F_gravity.
  const Vector& gravity();
  /// M u̇ + c + g for a given u̇ (nu): the inverse dynamics, no contact.
  const Vector& inverse_dynamics(const Eigen::Ref<const Vector>& udot);

  /// J_c of a foot, 6 x nu: rows = [linear velocity of the sole centre (3,
  /// world); angular velocity of the foot (3, world)].
  const Matrix6N& contact_jacobian(Foot foot);
  /// J̇_c u, same row layout (Yamane eq. (2)'s J̇_c q̇).
  const Vector6& contact_jacobian_bias(Foot foot);
  /// Sole centre in the world, m.
  Eigen::Vector3d contact_point(Foot foot) const;

  /// Model COM (world) + options.com_offset, m.
  Eigen::Vector3d com_position() const;
  Eigen::Vector3d com_velocity() const;
  /// d(COM)/du, 3 x nu (unchanged by com_offset); three Jᵀ products.
  const Matrix3N& com_jacobian();

  /// Sole corners (front-left, front-right, back-right, back-left in the
  /// foot frame), in the world and in the pelvis (base link) frame (Yamane
  /// §IV-A uses four corners per foot).
  Corners sole_corners_world(Foot foot) const;
  Corners sole_corners_base(Foot foot) const;
  /// Pose of a link in the world; throws UrdfError for an unknown link.
  Eigen::Isometry3d link_pose(const std::string& link) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinwbc::sim
