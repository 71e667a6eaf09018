#pragma once
/// @file
/// Physical parameters of the 4-DoF iCub-like arm emulated by the sim process.
///
/// Everything here is plain data (no Simbody types) so that controllers and
/// tests can read the figures without pulling in Simbody. Units are SI:
/// metres, kilograms, radians, seconds, newton metres.
///
/// The model follows iCub's own kinematic convention (iKin, standard
/// Denavit–Hartenberg): link i carries DH frame i, joint i rotates link i
/// about the z axis of frame i−1, and the joint angle q_i is exactly the
/// iCub joint angle (the DH offset is added internally). Where each figure
/// comes from is recorded in docs/ICUB_ARM.md.

#include <array>
#include <string>

namespace skinwbc::sim {

/// Shoulder pitch, shoulder roll, shoulder yaw, elbow.
inline constexpr int kArmDof = 4;

/// Rigid transform X_AB: pose of frame B measured and expressed in frame A.
/// A point p_B maps to p_A = R * p_B + p.
struct Pose {
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< rotation, row-major
  std::array<double, 3> p{0, 0, 0};                    ///< translation, m
};

/// Standard DH row of one joint: X_{i-1,i} = Rz(q + offset) Tz(d) Tx(a) Rx(alpha).
struct DhParams {
  double a = 0;       ///< m
  double d = 0;       ///< m
  double alpha = 0;   ///< rad
  double offset = 0;  ///< rad, added to the joint angle q
};

/// Central inertia matrix entries (matrix elements, i.e. Ixy = −∫xy dm, the
/// iDyn/URDF convention), about the centre of mass, in link-frame axes.
struct Inertia {
  double xx = 0, yy = 0, zz = 0;  ///< kg m^2
  double xy = 0, xz = 0, yz = 0;  ///< kg m^2
};

/// Mass properties of one rigid link, expressed in its DH frame.
struct LinkParams {
  std::string name;                   ///< for messages and docs
  double mass = 0;                    ///< kg, > 0
  std::array<double, 3> com{0, 0, 0}; ///< centre of mass in the link frame, m
  Inertia inertia;                    ///< about the COM, link-frame axes
};

/// Per-joint limits and joint-level forces.
struct JointParams {
  double q_min = 0;             ///< rad, lower position limit
  double q_max = 0;             ///< rad, upper position limit (> q_min)
  double tau_max = 0;           ///< N m, > 0; |tau| bound the caller clamps to
  double viscous_friction = 0;  ///< N m s/rad, >= 0
  /// Reflected motor-rotor inertia, kg m^2, >= 0, modelled as a massless
  /// disk coaxial with the joint and carried by the driven link (the usual
  /// "armature" term: exact on joint 0, approximate further out). Besides
  /// being physical (100:1 harmonic drives), it keeps M(q) well conditioned:
  /// without it the shoulder's gimbal mode at roll = 90° (pitch and yaw
  /// axes aligned) has ~6e-5 kg m^2 and friction alone makes it stiff.
  double rotor_inertia = 0;
  /// Stiffness of the compliant end stop acting beyond [q_min, q_max],
  /// N m/rad, > 0. Chosen so that tau_max pushes ~0.02 rad past the limit.
  double limit_stiffness = 0;
  /// Hunt–Crossley dissipation of the end stop, s/rad, >= 0 (the stop torque
  /// is k x (1 + c qdot); it never pulls the joint back into the stop).
  double limit_dissipation = 0;
};

/// All the parameters of the arm model. Index i of every array is joint i /
/// link i in the order of kJointNames.
struct ArmParams {
  static constexpr std::array<const char*, kArmDof> kJointNames{
      "shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow"};
  static constexpr const std::array<const char*, kArmDof>& joint_names() { return kJointNames; }

  /// Pose of the arm base frame (DH frame "−1", fixed to the chest with the
  /// torso joints at zero) in the world frame, which is iCub's root frame
  /// (origin at the waist, x backwards, y to the robot's right, z up).
  Pose base;
  std::array<DhParams, kArmDof> dh;
  /// links[0..2]: shoulder_1, shoulder_2, upper arm; links[3] is the forearm
  /// with elbow link, wrist and hand lumped in (wrist joints frozen at 0).
  std::array<LinkParams, kArmDof> links;
  std::array<JointParams, kArmDof> joints;
  /// Palm frame (iCub end-effector, DH frame 6 with the wrist at 0) in the
  /// forearm (DH frame 3) frame: where a hand/skin model will attach.
  Pose hand_in_forearm;
  std::array<double, 3> gravity{0, 0, -9.81};  ///< world frame, m/s^2
  std::array<double, kArmDof> q0{0, 0, 0, 0};  ///< initial posture, rad
};

/// The left arm of iCub v1 (the model in iDyn's iCubArmNoTorsoDyn("left") and
/// iKin's iCubArm("left")), torso fixed at zero. See docs/ICUB_ARM.md.
ArmParams icub_left_arm();
/// Scales every link's mass and inertia by `s` (a wrong CAD, as a real
/// robot's is); the rotor inertias, the motors', are left alone.
void scale_link_masses(ArmParams& arm, double s);

/// Throws std::invalid_argument naming the first bad field, the expected
/// range and the value found ("links[2].mass must be > 0, got -1").
void validate(const ArmParams& params);

}  // namespace skinwbc::sim
