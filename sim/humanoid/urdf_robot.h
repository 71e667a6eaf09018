#pragma once
/// @file
/// URDF -> RobotDescription: the links (mass, COM, inertia), joints (type,
/// axis, origin, limits, effort, velocity, damping) and tree of a robot, as
/// plain data with no Simbody in it. The humanoid plant (humanoid_model.h)
/// and the controller-side model (humanoid_dynamics.h) are both built from
/// one RobotDescription, so they agree on every parameter.
///
/// @verbatim
///   file.urdf / file.urdf.gz ──▶ zlib ──▶ tinyxml2 pre-pass ──▶ urdfdom ──▶ RobotDescription
///                                        (line-numbered XML errors,
///                                         links named by joints exist,
///                                         "world" parent handled)
/// @endverbatim
///
/// The "world" link. URDFs written for Gazebo attach the base with a joint
/// whose parent is a link named "world" that the file never defines (Atlas
/// v4's `attach_pelvis_to_ground`, type floating, xyz 0 0 0.7); urdfdom
/// rejects such a file. The pre-pass removes every joint whose parent is an
/// undefined "world" and records it: its child becomes the base link, its
/// origin the initial base pose, and its type whether the base is free
/// (`floating`) or welded to the world (`fixed`). Any other joint type to
/// "world", or a second one, is an error; so is a joint naming any other
/// link that does not exist. Without a world joint the root link is a free
/// base at the identity pose.
///
/// Conventions. Lengths m, masses kg, angles rad. A joint's `origin` is the
/// pose of the joint frame (= child link frame at q = 0) in the parent link
/// frame; revolute/continuous joints rotate the child about `axis` (unit,
/// in the joint frame) by q, right-handed. A link's `inertia` is about its
/// COM, expressed in the link frame (the URDF <inertial><origin rpy> is
/// applied here).
///
/// Errors: UrdfError (a std::runtime_error) whose message starts with the
/// file name and says what is wrong, e.g. "file not found", "malformed XML
/// at line 12: ...", "joint 'j' names parent link 'x' that is not in the
/// URDF (links: ...)".

#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace skinwbc::sim {

#ifdef SKINWBC_ATLAS_URDF
/// Debian libsimbody-dev's Atlas v4 free-pelvis model (set by CMake).
inline constexpr const char* kDefaultAtlasUrdf = SKINWBC_ATLAS_URDF;
#else
inline constexpr const char* kDefaultAtlasUrdf =
    "/usr/share/doc/simbody/examples/src/TaskSpaceControl-Atlas/models/atlas_v4_free_pelvis.urdf.gz";
#endif

/// Every error of the URDF loader and of look-ups by name.
class UrdfError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class UrdfJointType { kRevolute, kContinuous, kPrismatic, kFixed, kFloating, kPlanar };

/// "revolute", "continuous", ... as written in URDF.
const char* to_string(UrdfJointType type);

struct UrdfLink {
  std::string name;
  double mass = 0;                                        ///< kg; 0 if no <inertial>
  Eigen::Vector3d com = Eigen::Vector3d::Zero();          ///< in the link frame, m
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();      ///< about the COM, link axes, kg m^2
  int parent_joint = -1;                                  ///< index into joints; -1 for the base
  std::vector<int> child_joints;                          ///< indices into joints, file order
};

struct UrdfJoint {
  std::string name;
  UrdfJointType type = UrdfJointType::kFixed;
  std::string parent;  ///< parent link name
  std::string child;   ///< child link name
  int parent_link = -1;
  int child_link = -1;
  /// Pose of the joint frame in the parent link frame.
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit, in the joint frame
  bool has_limits = false;  ///< a <limit> element was present
  double lower = 0, upper = 0;  ///< rad (m); meaningful for revolute/prismatic with has_limits
  double effort = 0;            ///< N m (N); 0 if no <limit>
  double velocity = 0;          ///< rad/s (m/s); 0 if no <limit>
  double damping = 0;           ///< viscous, N m s/rad; 0 if no <dynamics>
  double friction = 0;          ///< Coulomb, N m; 0 if no <dynamics>

  /// A 1-DoF rotary joint with a motor (effort > 0): what the humanoid
  /// models mobilize. A continuous joint without a <limit effort> (Atlas's
  /// spinning lidar `hokuyo_joint`) is not actuated and is locked there.
  bool actuated_rotary() const {
    return (type == UrdfJointType::kRevolute || type == UrdfJointType::kContinuous) && effort > 0;
  }
};

struct RobotDescription {
  std::string name;    ///< <robot name>
  std::string source;  ///< file it came from (for messages)
  std::vector<UrdfLink> links;    ///< file order
  /// Tree order: a depth-first walk from the base, each link's child joints
  /// in file order, so a joint's parent link is mobilized before its child.
  std::vector<UrdfJoint> joints;
  std::string base_link;
  int base = -1;  ///< index into links
  /// True if the base is a free body (a "floating" joint to world, or none).
  bool base_floating = true;
  /// Pose of the base link in the world from the world joint's origin
  /// (identity if there was none).
  Eigen::Isometry3d initial_base_pose = Eigen::Isometry3d::Identity();
  std::string world_joint;  ///< the removed joint to "world", "" if none

  /// Index of the link, or -1.
  int find_link(const std::string& link_name) const;
  int find_joint(const std::string& joint_name) const;
  /// The link; throws UrdfError "<source>: link '<name>' named in <context>
  /// is not in the URDF (links: a, b, ...)".
  const UrdfLink& require_link(const std::string& link_name, const std::string& context) const;
  const UrdfJoint& require_joint(const std::string& joint_name, const std::string& context) const;
  /// Sum of all link masses, kg.
  double total_mass() const;
  /// "a, b, c" of all link names (for messages).
  std::string link_list() const;
};

/// Reads a .urdf or gzip-compressed .urdf.gz (detected from the content).
RobotDescription load_urdf(const std::string& path);

/// Parses URDF text; `source` names it in error messages.
RobotDescription parse_urdf(const std::string& xml, const std::string& source);

}  // namespace skinwbc::sim
