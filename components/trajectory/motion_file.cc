#include "components/trajectory/motion_file.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

namespace skinwbc::trajectory {

namespace {

const char* const kMagic = "skinwbc-motion";

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_ws(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  std::string tok;
  while (in >> tok) out.push_back(tok);
  return out;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// Whole-token strtod: false if `tok` is not a number.
bool parse_number(const std::string& tok, double& v) {
  errno = 0;
  char* end = nullptr;
  v = std::strtod(tok.c_str(), &end);
  return !tok.empty() && end != nullptr && *end == '\0' && errno != ERANGE;
}

std::string list_names(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : " ") + n;
  return s;
}

[[noreturn]] void fail(const std::string& origin, int line, const std::string& what) {
  throw MotionError(origin + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + what);
}

/// Shape and value checks for a Motion built by hand as well as loaded.
void check_motion(const Motion& m) {
  const auto n = static_cast<Eigen::Index>(m.joint_names.size());
  if (n == 0) fail(m.source, m.joints_line, "motion lists no joints");
  if (m.times.size() < 2) {
    fail(m.source, 0, "a motion needs at least 2 samples, got " + std::to_string(m.times.size()));
  }
  if (m.positions.rows() != m.times.size()) {
    fail(m.source, 0,
         "positions have " + std::to_string(m.positions.rows()) + " rows, expected one per time (" +
             std::to_string(m.times.size()) + ")");
  }
  if (m.positions.cols() != n) {
    fail(m.source, m.joints_line,
         "positions have " + std::to_string(m.positions.cols()) +
             " columns, expected one per joint (" + std::to_string(n) + ")");
  }
  if (!m.times.allFinite() || !m.positions.allFinite()) {
    fail(m.source, 0, "motion holds a non-finite time or position");
  }
  for (Eigen::Index i = 1; i < m.times.size(); ++i) {
    if (!(m.times[i] > m.times[i - 1])) {
      fail(m.source, 0,
           "times must strictly increase: sample " + std::to_string(i) + " at " + fmt(m.times[i]) +
               " s follows " + fmt(m.times[i - 1]) + " s");
    }
  }
}

}  // namespace

Motion parse_motion(const std::string& text, const std::string& origin) {
  Motion m;
  m.source = origin;
  std::istringstream in(text);
  std::string raw;
  int line = 0;

  // Line 1: the magic and the version.
  if (!std::getline(in, raw)) fail(origin, 1, "empty file, expected 'skinwbc-motion 1'");
  line = 1;
  {
    const auto tok = split_ws(raw);
    if (tok.size() != 2 || tok[0] != kMagic) {
      fail(origin, 1,
           std::string("expected first line '") + kMagic + " " +
               std::to_string(kMotionFormatVersion) + "', got '" + trim(raw) + "'");
    }
    if (tok[1] != std::to_string(kMotionFormatVersion)) {
      fail(origin, 1,
           "unsupported format version '" + tok[1] + "', expected " +
               std::to_string(kMotionFormatVersion));
    }
  }

  // Header: "key: value" lines up to "data".
  std::map<std::string, int> seen;  // key -> line
  std::string units;
  double rate = 0.0;
  bool time_column = false;
  bool in_data = false;
  while (!in_data && std::getline(in, raw)) {
    ++line;
    const std::string s = trim(raw.substr(0, raw.find('#')));
    if (s.empty()) continue;
    if (s == "data") {
      in_data = true;
      break;
    }
    const auto colon = s.find(':');
    if (colon == std::string::npos) {
      fail(origin, line, "expected a header line 'key: value' or 'data', got '" + s + "'");
    }
    const std::string key = trim(s.substr(0, colon));
    const std::string value = trim(s.substr(colon + 1));
    if (seen.count(key) != 0) {
      fail(
          origin, line,
          "header key '" + key + "' given twice (first on line " + std::to_string(seen[key]) + ")");
    }
    seen[key] = line;
    if (key == "description") {
      m.description = value;
    } else if (key == "units") {
      if (value != "rad") fail(origin, line, "units: expected 'rad', got '" + value + "'");
      units = value;
    } else if (key == "joints") {
      m.joint_names = split_ws(value);
      m.joints_line = line;
      if (m.joint_names.empty()) fail(origin, line, "joints: expected at least one joint name");
    } else if (key == "sample_rate") {
      if (!parse_number(value, rate) || !std::isfinite(rate) || !(rate > 0.0)) {
        fail(origin, line, "sample_rate: expected a positive number of Hz, got '" + value + "'");
      }
    } else if (key == "times") {
      if (value != "column") fail(origin, line, "times: expected 'column', got '" + value + "'");
      time_column = true;
    } else {
      fail(origin, line,
           "unknown header key '" + key +
               "' (known: description, units, joints, sample_rate, times)");
    }
  }
  if (!in_data) fail(origin, line, "no 'data' line: the header must end with a line 'data'");
  if (units.empty()) fail(origin, line, "missing header 'units: rad'");
  if (m.joint_names.empty()) fail(origin, line, "missing header 'joints: <names>'");
  if (time_column == (rate > 0.0)) {
    fail(origin, line, "give exactly one of 'sample_rate: <Hz>' and 'times: column'");
  }

  // Rows.
  const std::size_t nj = m.joint_names.size();
  const std::size_t width = nj + (time_column ? 1 : 0);
  const std::string width_text =
      std::to_string(width) +
      (time_column ? " (t + " + std::to_string(nj) + " joints)" : " (one per joint)");
  std::vector<double> t_rows, q_rows;
  std::vector<double> row(width);
  int previous_line = 0;
  std::string previous_t;  // as written, for the message
  while (std::getline(in, raw)) {
    ++line;
    const std::string s = trim(raw.substr(0, raw.find('#')));
    if (s.empty()) continue;
    const auto tok = split_ws(s);
    if (tok.size() != width) {
      fail(origin, line,
           "row has " + std::to_string(tok.size()) + " values, expected " + width_text);
    }
    for (std::size_t c = 0; c < width; ++c) {
      const bool is_t = time_column && c == 0;
      const std::string col =
          "column " + std::to_string(c + 1) +
          (is_t ? " (t)" : " (joint '" + m.joint_names[c - (time_column ? 1 : 0)] + "')");
      if (!parse_number(tok[c], row[c])) {
        fail(origin, line, col + ": expected a number, got '" + tok[c] + "'");
      }
      if (!std::isfinite(row[c])) {
        fail(origin, line, col + ": expected a finite number, got '" + tok[c] + "'");
      }
    }
    const double t = time_column ? row[0] : static_cast<double>(t_rows.size()) / rate;
    if (time_column && !t_rows.empty() && !(t > t_rows.back())) {
      fail(origin, line,
           "column 1 (t): times must strictly increase, got " + tok[0] + " s after " + previous_t +
               " s on line " + std::to_string(previous_line));
    }
    t_rows.push_back(t);
    q_rows.insert(q_rows.end(), row.begin() + (time_column ? 1 : 0), row.end());
    previous_line = line;
    if (time_column) previous_t = tok[0];
  }
  if (t_rows.size() < 2) {
    fail(origin, line, "expected at least 2 data rows, got " + std::to_string(t_rows.size()));
  }
  const auto n = static_cast<Eigen::Index>(t_rows.size());
  m.times = Eigen::Map<const Eigen::VectorXd>(t_rows.data(), n);
  m.positions =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          q_rows.data(), n, static_cast<Eigen::Index>(nj));
  return m;
}

Motion load_motion(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw MotionError(path + ": cannot open motion file (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_motion(ss.str(), path);
}

std::string write_motion(const Motion& m) {
  check_motion(m);
  std::ostringstream out;
  out << kMagic << ' ' << kMotionFormatVersion << '\n';
  if (!m.description.empty()) out << "description: " << m.description << '\n';
  out << "units: rad\njoints: " << list_names(m.joint_names) << "\ntimes: column\ndata\n";
  for (Eigen::Index i = 0; i < m.times.size(); ++i) {
    out << fmt(m.times[i]);
    for (Eigen::Index j = 0; j < m.positions.cols(); ++j) out << ' ' << fmt(m.positions(i, j));
    out << '\n';
  }
  return out.str();
}

MotionBinding bind(const Motion& motion, const std::vector<std::string>& robot_joint_names) {
  const std::string& src = motion.source;
  const std::size_t n_file = motion.joint_names.size();
  const std::size_t n_robot = robot_joint_names.size();
  if (n_robot == 0) throw MotionError(src + ": bind: the robot has no joint names");
  for (std::size_t a = 0; a < n_robot; ++a) {
    for (std::size_t b = a + 1; b < n_robot; ++b) {
      if (robot_joint_names[a] == robot_joint_names[b]) {
        throw MotionError(src + ": bind: robot joint '" + robot_joint_names[a] +
                          "' is listed twice (positions " + std::to_string(a + 1) + " and " +
                          std::to_string(b + 1) + ")");
      }
    }
  }
  if (n_file > n_robot) {
    fail(src, motion.joints_line,
         "motion lists " + std::to_string(n_file) + " joints, the robot has only " +
             std::to_string(n_robot) + " (" + list_names(robot_joint_names) + ")");
  }
  if (motion.positions.cols() != static_cast<Eigen::Index>(n_file)) {
    fail(src, motion.joints_line,
         "motion has " + std::to_string(motion.positions.cols()) + " position columns but " +
             std::to_string(n_file) + " joint names");
  }
  MotionBinding b;
  b.robot_joint_names = robot_joint_names;
  b.robot_index.assign(n_file, -1);
  for (std::size_t c = 0; c < n_file; ++c) {
    const std::string& name = motion.joint_names[c];
    for (std::size_t c0 = 0; c0 < c; ++c0) {
      if (motion.joint_names[c0] == name) {
        fail(src, motion.joints_line,
             "joint '" + name + "' is listed twice (columns " + std::to_string(c0 + 1) + " and " +
                 std::to_string(c + 1) + " of the joints)");
      }
    }
    const auto it = std::find(robot_joint_names.begin(), robot_joint_names.end(), name);
    if (it == robot_joint_names.end()) {
      fail(src, motion.joints_line,
           "unknown joint '" + name + "' (column " + std::to_string(c + 1) +
               "); the robot's joints are: " + list_names(robot_joint_names));
    }
    b.robot_index[c] = static_cast<int>(it - robot_joint_names.begin());
  }
  check_motion(motion);
  return b;
}

MotionTrajectory::MotionTrajectory(const Motion& motion, const MotionBinding& binding) {
  check_motion(motion);
  const auto n_file = motion.joint_names.size();
  const auto n_robot = binding.robot_joint_names.size();
  if (binding.robot_index.size() != n_file || n_robot < n_file) {
    throw std::invalid_argument(motion.source + ": MotionTrajectory: binding has " +
                                std::to_string(binding.robot_index.size()) + " columns, expected " +
                                std::to_string(n_file) + " (use bind() on the same motion)");
  }
  column_of_.assign(n_robot, -1);
  for (std::size_t c = 0; c < n_file; ++c) {
    const int r = binding.robot_index[c];
    if (r < 0 || static_cast<std::size_t>(r) >= n_robot ||
        column_of_[static_cast<std::size_t>(r)] >= 0) {
      throw std::invalid_argument(motion.source + ": MotionTrajectory: binding index " +
                                  std::to_string(r) + " of column " + std::to_string(c + 1) +
                                  " is out of range or repeated");
    }
    column_of_[static_cast<std::size_t>(r)] = static_cast<int>(c);
  }
  times_ = motion.times;
  y_ = motion.positions;
  offset_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n_robot));

  // Clamped cubic spline (q̇ = 0 at both ends) through the samples: solve the
  // symmetric positive definite tridiagonal system for the knots' second
  // derivatives M, all joints at once (one right-hand side per joint):
  //   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
  //       = 6 [(y_{i+1} − y_i)/h_i − (y_i − y_{i-1})/h_{i-1}],
  //   2 h_0 M_0 + h_0 M_1 = 6 (y_1 − y_0)/h_0,
  //   h_{N-2} M_{N-2} + 2 h_{N-2} M_{N-1} = −6 (y_{N-1} − y_{N-2})/h_{N-2}.
  const Eigen::Index N = times_.size();
  std::vector<Eigen::Triplet<double>> a;
  a.reserve(static_cast<std::size_t>(3 * N));
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(N, y_.cols());
  for (Eigen::Index i = 0; i < N; ++i) {
    double diag = 0.0;
    if (i > 0) {
      const double h = times_[i] - times_[i - 1];
      diag += 2.0 * h;
      a.emplace_back(i, i - 1, h);
      rhs.row(i) -= 6.0 * (y_.row(i) - y_.row(i - 1)) / h;
    }
    if (i + 1 < N) {
      const double h = times_[i + 1] - times_[i];
      diag += 2.0 * h;
      a.emplace_back(i, i + 1, h);
      rhs.row(i) += 6.0 * (y_.row(i + 1) - y_.row(i)) / h;
    }
    a.emplace_back(i, i, diag);
  }
  Eigen::SparseMatrix<double> A(N, N);
  A.setFromTriplets(a.begin(), a.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  if (ldlt.info() != Eigen::Success) {
    throw std::invalid_argument(motion.source + ": spline system could not be factorised");
  }
  m_ = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success || !m_.allFinite()) {
    throw std::invalid_argument(motion.source + ": spline fit produced non-finite values");
  }
}

void MotionTrajectory::set_offsets(const Eigen::Ref<const Eigen::VectorXd>& initial_pose) {
  if (initial_pose.size() != offset_.size()) {
    throw std::invalid_argument("MotionTrajectory::set_offsets: initial_pose has " +
                                std::to_string(initial_pose.size()) + " angles, expected " +
                                std::to_string(offset_.size()));
  }
  for (Eigen::Index j = 0; j < initial_pose.size(); ++j) {
    if (!std::isfinite(initial_pose[j])) {
      throw std::invalid_argument("MotionTrajectory::set_offsets: initial_pose[" +
                                  std::to_string(j) + "] is not finite");
    }
  }
  // Yamane Sec. V-A: offset = actual initial angle − reference initial angle;
  // a joint the file does not list is held where it is.
  for (std::size_t j = 0; j < column_of_.size(); ++j) {
    const int c = column_of_[j];
    const auto jj = static_cast<Eigen::Index>(j);
    offset_[jj] = initial_pose[jj] - (c >= 0 ? y_(0, c) : 0.0);
  }
}

void MotionTrajectory::sample(double t, double* q, double* qd, double* qdd) const {
  if (!std::isfinite(t)) throw std::invalid_argument("MotionTrajectory::sample: t is not finite");
  const Eigen::Index N = times_.size();
  const double* tb = times_.data();
  // Segment [t_i, t_{i+1}] holding t; outside the motion, hold the end pose.
  Eigen::Index i = -1;
  Eigen::Index hold = -1;
  if (t <= tb[0]) {
    hold = 0;
  } else if (t >= tb[N - 1]) {
    hold = N - 1;
  } else {
    i = (std::upper_bound(tb, tb + N, t) - tb) - 1;
  }
  for (std::size_t j = 0; j < column_of_.size(); ++j) {
    const int c = column_of_[j];
    const double off = offset_[static_cast<Eigen::Index>(j)];
    if (c < 0) {
      q[j] = off;
      qd[j] = 0.0;
      qdd[j] = 0.0;
      continue;
    }
    if (hold >= 0) {
      q[j] = y_(hold, c) + off;
      qd[j] = 0.0;
      qdd[j] = 0.0;
      continue;
    }
    const double h = tb[i + 1] - tb[i];
    const double A = tb[i + 1] - t, B = t - tb[i];
    const double m0 = m_(i, c), m1 = m_(i + 1, c);
    const double c0 = y_(i, c) / h - m0 * h / 6.0;
    const double c1 = y_(i + 1, c) / h - m1 * h / 6.0;
    q[j] = (m0 * A * A * A + m1 * B * B * B) / (6.0 * h) + c0 * A + c1 * B + off;
    qd[j] = (m1 * B * B - m0 * A * A) / (2.0 * h) - c0 + c1;
    qdd[j] = (m0 * A + m1 * B) / h;
  }
}

}  // namespace skinwbc::trajectory
