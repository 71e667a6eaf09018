#pragma once
/// @file
/// Reference whole-body motions stored as text files, bound to a robot's
/// joint order and sampled as a C2 joint reference (q_ref, q̇_ref, q̈_ref) for
/// the tracking controller, Yamane eq. (1):
///
///   q̈ = q̈_ref + k_d (q̇_ref − q̇) + k_p (q_ref − q)                 Yamane eq. (1)
///
/// The file format (docs/MOTION.md has the full description and an example):
///
///     skinwbc-motion 1
///     description: I'm a little teapot            (optional, free text)
///     units: rad                                  (required; only rad)
///     joints: back_bkx l_arm_shx r_arm_shx        (required; a subset of the robot's)
///     sample_rate: 100                            (Hz, rows are q only)
///       or  times: column                         (each row starts with t in s)
///     data
///     0.00 -1.30 1.30
///     ...
///
/// '#' starts a comment to the end of the line; blank lines are ignored.
/// Every loader error is a MotionError "file:line: what" naming the column /
/// joint and the expected against the found value.
///
/// Binding (bind()) maps each file column onto the robot's joint order.
/// Joints the file does not list are held at their initial angle: Yamane
/// Sec. V-A gives references to 26 of 34 joints (not the wrists or the neck).
///
/// MotionTrajectory interpolates every listed joint with a clamped cubic
/// spline through the samples: C2 (q, q̇, q̈ continuous at the knots), q̇ and
/// q̈ the spline's exact derivatives, q̇ = 0 at both ends. Before the first
/// and after the last sample it holds the end pose with q̇ = q̈ = 0 (q̈ is
/// continuous there only if the motion rests at its ends, as the shipped
/// files do: the spline's end curvature is then ~0).
///
/// set_offsets(initial_pose) adds a constant per-joint offset so the t = 0
/// reference equals the actual initial pose (Yamane Sec. V-A: "We add
/// constant offsets to the reference joint angles so that the initial
/// reference pose matches the actual initial pose").
///
/// Real time: load_motion(), bind() and the constructor allocate; sample()
/// and set_offsets() never do (all Eigen storage is sized at construction).

#include <Eigen/Core>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace skinwbc::trajectory {

/// A malformed motion file or a motion that does not fit the robot.
class MotionError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A motion as read from a file: samples of the listed joints over time.
struct Motion {
  std::string source = "<memory>";       ///< file name, for messages
  int joints_line = 0;                   ///< line of the 'joints:' header
  std::string description;               ///< free text, may be empty
  std::vector<std::string> joint_names;  ///< the file's columns, in file order
  Eigen::VectorXd times;                 ///< s, strictly increasing, size N >= 2
  Eigen::MatrixXd positions;             ///< rad, N x joint_names.size()
};

inline constexpr int kMotionFormatVersion = 1;

/// Read a motion file. Throws MotionError ("file:line: ...") on any problem:
/// missing file, wrong first line / version, unknown or missing header key,
/// units other than rad, non-numeric or non-finite value (naming the column
/// and its joint), a row with the wrong number of values, times that do not
/// strictly increase, fewer than 2 rows.
Motion load_motion(const std::string& path);
/// The same, from text held in memory; `origin` names it in messages.
Motion parse_motion(const std::string& text, const std::string& origin);

/// Write `m` in the format above (explicit times column, %.17g), so that
/// parse_motion(write_motion(m)) reproduces m exactly.
std::string write_motion(const Motion& m);

/// Where each file column goes in the robot's joint order.
struct MotionBinding {
  std::vector<std::string> robot_joint_names;
  std::vector<int> robot_index;  ///< per file column: index into robot_joint_names
};

/// Map the motion's joints onto `robot_joint_names`. Throws MotionError if the
/// motion lists more joints than the robot has (with both counts), a row's
/// width differs from the joint count (with both counts), a joint name is not
/// the robot's (naming it and listing the robot's names), or a joint appears
/// twice (in the file or in the robot list, naming it and both columns).
/// Call it qualified (trajectory::bind): unqualified, argument-dependent
/// lookup also finds std::bind, which wins for a non-const Motion.
MotionBinding bind(const Motion& motion, const std::vector<std::string>& robot_joint_names);

class MotionTrajectory {
 public:
  /// Fits the splines. `binding` must come from bind(motion, ...).
  MotionTrajectory(const Motion& motion, const MotionBinding& binding);

  /// Number of robot joints (the width of every sample()).
  std::size_t size() const { return offset_.size(); }
  double start_time() const { return times_[0]; }
  double end_time() const { return times_[times_.size() - 1]; }
  /// Whether robot joint j is driven by the file (else held).
  bool listed(std::size_t j) const { return column_of_[j] >= 0; }

  /// Offset every listed joint so that q_ref(start_time()) = initial_pose,
  /// and hold every unlisted joint at its initial angle (q̇ = q̈ = 0).
  /// `initial_pose` has size() finite angles (rad), robot order; throws
  /// std::invalid_argument otherwise. Without a call: zero offsets, unlisted
  /// joints held at 0. No allocation.
  void set_offsets(const Eigen::Ref<const Eigen::VectorXd>& initial_pose);
  const Eigen::VectorXd& offsets() const { return offset_; }

  /// Fill q, q̇, q̈ (each of size(), robot order) at motion time t (s).
  /// Throws std::invalid_argument if t is not finite. No allocation.
  void sample(double t, double* q, double* qd, double* qdd) const;

 private:
  Eigen::VectorXd times_;       // N knots
  Eigen::MatrixXd y_;           // N x listed joints: samples
  Eigen::MatrixXd m_;           // N x listed joints: spline second derivatives
  std::vector<int> column_of_;  // per robot joint: file column or -1
  Eigen::VectorXd offset_;      // per robot joint; for held joints, the held angle
};

}  // namespace skinwbc::trajectory
