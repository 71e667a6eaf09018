#include "components/trajectory/motion_file.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/alloc_counter.h"

namespace traj = skinwbc::trajectory;
// bind() is called qualified: unqualified, ADL would also find std::bind
// (through the std::vector argument), which wins for a non-const Motion.
using skinwbc::trajectory::load_motion;
using skinwbc::trajectory::Motion;
using skinwbc::trajectory::MotionError;
using skinwbc::trajectory::MotionTrajectory;
using skinwbc::trajectory::parse_motion;
using skinwbc::trajectory::write_motion;

namespace {

// A small motion: 3 joints, non-uniform times, not at rest at the ends.
Motion small_motion() {
  Motion m;
  m.source = "small.motion";
  m.description = "three joints";
  m.joint_names = {"a", "b", "c"};
  m.times.resize(6);
  m.times << 0.0, 0.1, 0.25, 0.3, 0.5, 0.8;
  m.positions.resize(6, 3);
  m.positions << 0.0, 1.0, -0.5,  //
      0.2, 0.9, -0.4,             //
      0.1, 0.7, -0.1,             //
      -0.3, 0.8, 0.2,             //
      0.0, 1.1, 0.1,              //
      0.4, 1.0, 0.0;
  return m;
}

const std::vector<std::string> kRobot3 = {"a", "b", "c"};
const std::vector<std::string> kRobot5 = {"x", "c", "a", "y", "b"};  // x, y not in the file

// The 28 revolute joints of Atlas v4, in the order of the task description.
const std::vector<std::string> kAtlas = {
    "back_bkz",  "back_bky",  "back_bkx",  "neck_ry",   "l_arm_shz", "l_arm_shx", "l_arm_ely",
    "l_arm_elx", "l_arm_wry", "l_arm_wrx", "r_arm_shz", "r_arm_shx", "r_arm_ely", "r_arm_elx",
    "r_arm_wry", "r_arm_wrx", "l_leg_hpz", "l_leg_hpx", "l_leg_hpy", "l_leg_kny", "l_leg_aky",
    "l_leg_akx", "r_leg_hpz", "r_leg_hpx", "r_leg_hpy", "r_leg_kny", "r_leg_aky", "r_leg_akx"};

// The message of the MotionError `f` throws ("" and a test failure if none).
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const MotionError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no MotionError thrown";
  return "";
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "message: " << (text)

const char* const kGood =
    "skinwbc-motion 1\n"
    "# a comment line\n"
    "description: test motion\n"
    "units: rad\n"
    "joints: a b c\n"
    "times: column\n"
    "data\n"
    "0.0  0.0 1.0 -0.5   # trailing comment\n"
    "\n"
    "0.1  0.2 0.9 -0.4\n"
    "0.25 0.1 0.7 -0.1\n";

std::string replace_line(const std::string& text, int line, const std::string& with) {
  std::istringstream in(text);
  std::string out, l;
  for (int i = 1; std::getline(in, l); ++i) out += (i == line ? with : l) + "\n";
  return out;
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "motion_file_test_" + std::to_string(::getpid()) + "_" + name;
}

struct Sample {
  std::vector<double> q, qd, qdd;
  explicit Sample(std::size_t n) : q(n), qd(n), qdd(n) {}
};

Sample at(const MotionTrajectory& tr, double t) {
  Sample s(tr.size());
  tr.sample(t, s.q.data(), s.qd.data(), s.qdd.data());
  return s;
}

}  // namespace

// ---------------------------------------------------------------- format ----

TEST(MotionFile, ParsesHeaderCommentsAndRows) {
  const Motion m = parse_motion(kGood, "good.motion");
  EXPECT_EQ(m.description, "test motion");
  EXPECT_EQ(m.joint_names, kRobot3);
  EXPECT_EQ(m.joints_line, 5);
  ASSERT_EQ(m.times.size(), 3);
  EXPECT_DOUBLE_EQ(m.times[2], 0.25);
  EXPECT_DOUBLE_EQ(m.positions(1, 2), -0.4);
}

TEST(MotionFile, SampleRateGivesUniformTimes) {
  const Motion m = parse_motion(
      "skinwbc-motion 1\nunits: rad\njoints: a\nsample_rate: 50\ndata\n0\n1\n2\n3\n", "r.motion");
  ASSERT_EQ(m.times.size(), 4);
  EXPECT_DOUBLE_EQ(m.times[3], 3.0 / 50.0);
  EXPECT_DOUBLE_EQ(m.positions(3, 0), 3.0);
}

TEST(MotionFile, RoundTripThroughAFileIsExact) {
  const Motion m = small_motion();
  const std::string path = temp_path("round_trip.motion");
  {
    std::ofstream f(path);
    f << write_motion(m);
  }
  const Motion r = load_motion(path);
  std::remove(path.c_str());
  EXPECT_EQ(r.source, path);
  EXPECT_EQ(r.description, m.description);
  EXPECT_EQ(r.joint_names, m.joint_names);
  EXPECT_EQ(r.times, m.times);  // bit-exact (%.17g)
  EXPECT_EQ(r.positions, m.positions);
}

TEST(MotionFile, MissingFileIsNamed) {
  const std::string msg = error_of([] { load_motion("/nonexistent/dir/x.motion"); });
  EXPECT_CONTAINS(msg, "/nonexistent/dir/x.motion");
  EXPECT_CONTAINS(msg, "cannot open motion file");
}

TEST(MotionFile, WrongVersionNamesLineOne) {
  const std::string msg =
      error_of([] { parse_motion(replace_line(kGood, 1, "skinwbc-motion 2"), "v.motion"); });
  EXPECT_CONTAINS(msg, "v.motion:1: unsupported format version '2', expected 1");
}

TEST(MotionFile, WrongMagicNamesLineOne) {
  const std::string msg =
      error_of([] { parse_motion(replace_line(kGood, 1, "motion 1"), "w.motion"); });
  EXPECT_CONTAINS(msg, "w.motion:1: expected first line 'skinwbc-motion 1', got 'motion 1'");
}

TEST(MotionFile, NonNumericValueNamesLineColumnAndJoint) {
  const std::string msg =
      error_of([] { parse_motion(replace_line(kGood, 10, "0.1 0.2 abc -0.4"), "n.motion"); });
  EXPECT_CONTAINS(msg, "n.motion:10: column 3 (joint 'b'): expected a number, got 'abc'");
}

TEST(MotionFile, NanIsRejected) {
  const std::string msg =
      error_of([] { parse_motion(replace_line(kGood, 11, "0.25 0.1 0.7 nan"), "nan.motion"); });
  EXPECT_CONTAINS(msg, "nan.motion:11: column 4 (joint 'c'): expected a finite number, got 'nan'");
}

TEST(MotionFile, RaggedRowGivesCounts) {
  const std::string msg =
      error_of([] { parse_motion(replace_line(kGood, 10, "0.1 0.2 0.9"), "g.motion"); });
  EXPECT_CONTAINS(msg, "g.motion:10: row has 3 values, expected 4 (t + 3 joints)");
}

TEST(MotionFile, NonIncreasingTimesNameBothLines) {
  const std::string msg =
      error_of([] { parse_motion(replace_line(kGood, 11, "0.1 0.1 0.7 -0.1"), "t.motion"); });
  EXPECT_CONTAINS(msg,
                  "t.motion:11: column 1 (t): times must strictly increase, got 0.1 s after 0.1 s "
                  "on line 10");
}

TEST(MotionFile, OtherHeaderErrors) {
  EXPECT_CONTAINS(error_of([] { parse_motion(replace_line(kGood, 4, "units: deg"), "u"); }),
                  "u:4: units: expected 'rad', got 'deg'");
  EXPECT_CONTAINS(error_of([] { parse_motion(replace_line(kGood, 4, "speed: 3"), "k"); }),
                  "k:4: unknown header key 'speed'");
  EXPECT_CONTAINS(error_of([] { parse_motion(replace_line(kGood, 6, "sample_rate: 0"), "s"); }),
                  "s:6: sample_rate: expected a positive number of Hz, got '0'");
  EXPECT_CONTAINS(error_of([] {
                    parse_motion("skinwbc-motion 1\nunits: rad\njoints: a\nsample_rate: 10\n", "d");
                  }),
                  "d:4: no 'data' line");
  EXPECT_CONTAINS(error_of([] {
                    parse_motion(
                        "skinwbc-motion 1\nunits: rad\njoints: a\nsample_rate: 10\n"
                        "data\n0.5\n",
                        "one");
                  }),
                  "expected at least 2 data rows, got 1");
}

// --------------------------------------------------------------- binding ----

TEST(MotionBind, MapsColumnsOntoTheRobotOrder) {
  const Motion m = small_motion();
  const auto b = traj::bind(m, kRobot5);
  EXPECT_EQ(b.robot_index, (std::vector<int>{2, 4, 1}));
}

TEST(MotionBind, UnknownJointIsNamedWithTheRobotsNames) {
  Motion m = small_motion();
  m.joint_names[1] = "elbow";
  m.joints_line = 4;
  const std::string msg = error_of([&] { traj::bind(m, kRobot5); });
  EXPECT_CONTAINS(msg,
                  "small.motion:4: unknown joint 'elbow' (column 2); the robot's joints are: "
                  "x c a y b");
}

TEST(MotionBind, DuplicateJointIsNamed) {
  const std::string text = replace_line(kGood, 5, "joints: a b a");
  const Motion m = parse_motion(text, "dup.motion");
  const std::string msg = error_of([&] { traj::bind(m, kRobot3); });
  EXPECT_CONTAINS(msg, "dup.motion:5: joint 'a' is listed twice (columns 1 and 3");
  EXPECT_CONTAINS(error_of([&] {
                    traj::bind(small_motion(), {"a", "b", "c", "b"});
                  }),
                  "robot joint 'b' is listed twice (positions 2 and 4)");
}

TEST(MotionBind, TooManyJointsGivesBothCounts) {
  const std::string msg = error_of([] { traj::bind(small_motion(), {"a", "b"}); });
  EXPECT_CONTAINS(msg, "motion lists 3 joints, the robot has only 2 (a b)");
}

TEST(MotionBind, ColumnCountNotMatchingTheNamesGivesBothCounts) {
  Motion m = small_motion();
  m.joint_names.pop_back();  // 2 names, 3 columns
  const std::string msg = error_of([&] { traj::bind(m, kRobot3); });
  EXPECT_CONTAINS(msg, "motion has 3 position columns but 2 joint names");
}

// ---------------------------------------------------------------- spline ----

TEST(MotionTrajectory, PassesThroughTheSamples) {
  const Motion m = small_motion();
  const MotionTrajectory tr(m, traj::bind(m, kRobot3));
  for (Eigen::Index i = 0; i < m.times.size(); ++i) {
    const Sample s = at(tr, m.times[i]);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(s.q[j], m.positions(i, j), 1e-12) << i << "," << j;
  }
}

TEST(MotionTrajectory, DerivativesMatchFiniteDifferences) {
  const Motion m = small_motion();
  const MotionTrajectory tr(m, traj::bind(m, kRobot3));
  const double h = 1e-6;
  for (double t : {0.03, 0.17, 0.26, 0.41, 0.7}) {
    const Sample s = at(tr, t), p = at(tr, t + h), n = at(tr, t - h);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(s.qd[j], (p.q[j] - n.q[j]) / (2 * h), 1e-6) << "t=" << t << " j=" << j;
      EXPECT_NEAR(s.qdd[j], (p.qd[j] - n.qd[j]) / (2 * h), 1e-5) << "t=" << t << " j=" << j;
    }
  }
}

TEST(MotionTrajectory, IsC2AtTheKnots) {
  const Motion m = small_motion();
  const MotionTrajectory tr(m, traj::bind(m, kRobot3));
  const double e = 1e-9;
  double max_qdd = 0.0;
  for (Eigen::Index i = 1; i + 1 < m.times.size(); ++i) {
    const Sample l = at(tr, m.times[i] - e), r = at(tr, m.times[i] + e);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(l.q[j], r.q[j], 1e-7);
      EXPECT_NEAR(l.qd[j], r.qd[j], 1e-6);
      EXPECT_NEAR(l.qdd[j], r.qdd[j], 1e-4);
      max_qdd = std::max(max_qdd, std::abs(l.qdd[j]));
    }
  }
  EXPECT_GT(max_qdd, 10.0);  // the knots' q̈ are large: a jump in q̈ would show
}

TEST(MotionTrajectory, EndsAtRestAndHoldsTheEndPoses) {
  const Motion m = small_motion();
  const MotionTrajectory tr(m, traj::bind(m, kRobot3));
  const double e = 1e-7;
  const Sample s0 = at(tr, e), s1 = at(tr, 0.8 - e);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(s0.qd[j], 0.0, 1e-4);  // clamped: q̇ = 0 at both ends
    EXPECT_NEAR(s1.qd[j], 0.0, 1e-4);
  }
  for (double t : {-5.0, 0.0}) {
    const Sample s = at(tr, t);
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(s.q[j], m.positions(0, j));
      EXPECT_EQ(s.qd[j], 0.0);
      EXPECT_EQ(s.qdd[j], 0.0);
    }
  }
  for (double t : {0.8, 100.0}) {
    const Sample s = at(tr, t);
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(s.q[j], m.positions(5, j));
      EXPECT_EQ(s.qd[j], 0.0);
      EXPECT_EQ(s.qdd[j], 0.0);
    }
  }
}

TEST(MotionTrajectory, OffsetsMakeTheStartEqualTheInitialPoseAndHoldUnlistedJoints) {
  const Motion m = small_motion();
  MotionTrajectory tr(m, traj::bind(m, kRobot5));  // robot: x c a y b
  ASSERT_EQ(tr.size(), 5u);
  EXPECT_FALSE(tr.listed(0));
  EXPECT_TRUE(tr.listed(1));
  Eigen::VectorXd init(5);
  init << 0.7, -0.2, 0.35, -1.1, 0.5;
  tr.set_offsets(init);
  const Sample s0 = at(tr, 0.0);
  for (int j = 0; j < 5; ++j) EXPECT_NEAR(s0.q[j], init[j], 1e-15) << j;
  // Later: reference + constant offset for listed joints, held for x and y.
  const Sample s = at(tr, 0.3);
  EXPECT_NEAR(s.q[2], m.positions(3, 0) + (0.35 - m.positions(0, 0)), 1e-12);  // a
  EXPECT_NEAR(s.q[4], m.positions(3, 1) + (0.5 - m.positions(0, 1)), 1e-12);   // b
  EXPECT_NEAR(s.q[1], m.positions(3, 2) + (-0.2 - m.positions(0, 2)), 1e-12);  // c
  for (double t : {-1.0, 0.13, 0.3, 0.77, 9.0}) {
    const Sample h = at(tr, t);
    for (int j : {0, 3}) {
      EXPECT_EQ(h.q[j], init[j]);
      EXPECT_EQ(h.qd[j], 0.0);
      EXPECT_EQ(h.qdd[j], 0.0);
    }
  }
}

TEST(MotionTrajectory, RejectsBadInitialPoseAndTime) {
  const Motion m = small_motion();
  MotionTrajectory tr(m, traj::bind(m, kRobot3));
  EXPECT_THROW(tr.set_offsets(Eigen::VectorXd::Zero(2)), std::invalid_argument);
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(3);
  bad[1] = std::nan("");
  EXPECT_THROW(tr.set_offsets(bad), std::invalid_argument);
  double q[3], qd[3], qdd[3];
  EXPECT_THROW(tr.sample(std::nan(""), q, qd, qdd), std::invalid_argument);
}

TEST(MotionTrajectory, SampleAndSetOffsetsDoNotAllocate) {
  const Motion m = small_motion();
  MotionTrajectory tr(m, traj::bind(m, kRobot5));
  Eigen::VectorXd init = Eigen::VectorXd::Constant(5, 0.1);
  double q[5], qd[5], qdd[5];
  skinwbc::test::AllocationGuard guard;
  tr.set_offsets(init);
  double sum = 0.0;
  for (int i = -10; i < 100; ++i) {
    tr.sample(0.01 * i, q, qd, qdd);
    sum += q[0] + qd[1] + qdd[2];
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

// ---------------------------------------------------- the shipped teapot ----

namespace {

/// Joint limits of the Atlas URDF (decompressed with zcat, parsed by urdfdom).
std::map<std::string, std::pair<double, double>> atlas_limits() {
  std::map<std::string, std::pair<double, double>> out;
  const std::string cmd = std::string("zcat '") + SKINWBC_MOTION_TEST_ATLAS_URDF + "'";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  std::string xml;
  char buf[4096];
  for (std::size_t k; (k = std::fread(buf, 1, sizeof buf, p)) > 0;) xml.append(buf, k);
  ::pclose(p);
  // The free-pelvis file attaches the pelvis to a "world" link it does not
  // define; urdfdom needs it defined to build the tree.
  if (xml.find("<link name=\"world\"") == std::string::npos) {
    const auto end = xml.rfind("</robot>");
    if (end != std::string::npos) xml.insert(end, "<link name=\"world\"/>\n");
  }
  const auto model = urdf::parseURDF(xml);
  if (!model) return out;
  for (const auto& [name, joint] : model->joints_) {
    if (joint->type == urdf::Joint::REVOLUTE && joint->limits) {
      out[name] = {joint->limits->lower, joint->limits->upper};
    }
  }
  return out;
}

}  // namespace

TEST(TeapotMotion, LoadsAndBindsToAtlasWithoutWristsAndNeck) {
  const Motion m = load_motion(SKINWBC_TEAPOT_MOTION);
  EXPECT_FALSE(m.description.empty());
  EXPECT_EQ(m.joint_names.size(), 23u);
  const auto b = traj::bind(m, kAtlas);
  const MotionTrajectory tr(m, b);
  EXPECT_NEAR(tr.start_time(), 0.0, 1e-12);
  EXPECT_NEAR(tr.end_time(), 12.0, 1e-9);
  for (const char* held : {"neck_ry", "l_arm_wry", "l_arm_wrx", "r_arm_wry", "r_arm_wrx"}) {
    const auto j =
        static_cast<std::size_t>(std::find(kAtlas.begin(), kAtlas.end(), held) - kAtlas.begin());
    EXPECT_FALSE(tr.listed(j)) << held;
  }
}

TEST(TeapotMotion, StaysInsideTheUrdfLimitsAndIsSmooth) {
  const auto limits = atlas_limits();
  ASSERT_EQ(limits.size(), kAtlas.size()) << "could not read " << SKINWBC_MOTION_TEST_ATLAS_URDF;
  for (const auto& n : kAtlas) ASSERT_EQ(limits.count(n), 1u) << n;
  const Motion m = load_motion(SKINWBC_TEAPOT_MOTION);
  const MotionTrajectory tr(m, traj::bind(m, kAtlas));  // no offsets: the file's own angles
  double max_qd = 0.0, max_qdd = 0.0, max_step = 0.0;
  Sample prev = at(tr, 0.0);
  for (double t = 0.0; t <= 12.0 + 1e-9; t += 0.002) {
    const Sample s = at(tr, t);
    for (std::size_t j = 0; j < kAtlas.size(); ++j) {
      if (!tr.listed(j)) continue;
      const auto [lo, hi] = limits.at(kAtlas[j]);
      ASSERT_GE(s.q[j], lo) << kAtlas[j] << " at t=" << t;
      ASSERT_LE(s.q[j], hi) << kAtlas[j] << " at t=" << t;
      ASSERT_TRUE(std::isfinite(s.qd[j]) && std::isfinite(s.qdd[j]));
      max_qd = std::max(max_qd, std::abs(s.qd[j]));
      max_qdd = std::max(max_qdd, std::abs(s.qdd[j]));
      max_step = std::max(max_step, std::abs(s.qdd[j] - prev.qdd[j]));
    }
    prev = s;
  }
  // Minimum-jerk moves of <= 2.7 rad (the left elbow into the handle pose)
  // over 2 s: peak q̇ = 1.875 Δ/T = 2.53 rad/s, peak q̈ = 5.77 Δ/T² = 3.9
  // rad/s², peak jerk 60 Δ/T³ = 20 rad/s³, i.e. q̈ moves 0.04 rad/s² in a
  // 2 ms sample (the spline through the 100 Hz samples adds a little).
  std::printf("teapot: max |qd| = %.3f rad/s, max |qdd| = %.3f rad/s^2, max qdd step %.4f\n", max_qd, max_qdd,
              max_step);
  EXPECT_LT(max_qd, 2.7);
  EXPECT_LT(max_qdd, 4.5);
  EXPECT_GT(max_qdd, 0.5);    // it does move
  EXPECT_LT(max_step, 0.07);  // no jumps in q̈ between 2 ms samples
  // At rest at both ends (so the hold before / after is C2 as well).
  for (double t : {1e-6, 12.0 - 1e-6}) {
    const Sample s = at(tr, t);
    for (std::size_t j = 0; j < kAtlas.size(); ++j) {
      EXPECT_NEAR(s.qd[j], 0.0, 1e-6) << kAtlas[j];
      EXPECT_NEAR(s.qdd[j], 0.0, 1e-3) << kAtlas[j];
    }
  }
}

TEST(TeapotMotion, LegsKeepTheFeetLevelAndSymmetric) {
  const Motion m = load_motion(SKINWBC_TEAPOT_MOTION);
  const MotionTrajectory tr(m, traj::bind(m, kAtlas));
  auto idx = [](const char* n) {
    return static_cast<std::size_t>(std::find(kAtlas.begin(), kAtlas.end(), n) - kAtlas.begin());
  };
  double max_knee = 0.0, max_lean = 0.0;
  for (double t = 0.0; t <= 12.0; t += 0.05) {
    const Sample s = at(tr, t);
    for (const char* side : {"l", "r"}) {
      const std::string p = side;
      const double pitch = s.q[idx((p + "_leg_hpy").c_str())] + s.q[idx((p + "_leg_kny").c_str())] +
                           s.q[idx((p + "_leg_aky").c_str())];
      EXPECT_NEAR(pitch, 0.0, 1e-5) << side << " foot pitch at t=" << t;
    }
    for (const char* j : {"hpz", "hpx", "hpy", "kny", "aky", "akx"}) {
      EXPECT_NEAR(s.q[idx((std::string("l_leg_") + j).c_str())],
                  s.q[idx((std::string("r_leg_") + j).c_str())], 1e-9)
          << j << " at t=" << t;
    }
    max_knee = std::max(max_knee, s.q[idx("l_leg_kny")]);
    max_lean = std::max(max_lean, std::abs(s.q[idx("back_bkx")]));
  }
  EXPECT_NEAR(max_lean, 0.2, 1e-3);  // "tip me over": moderate torso lean
  EXPECT_GT(max_knee, 0.6);          // and a slight knee bend
}

TEST(TeapotMotion, OffsetsStartItAtTheRobotsPose) {
  const Motion m = load_motion(SKINWBC_TEAPOT_MOTION);
  MotionTrajectory tr(m, traj::bind(m, kAtlas));
  Eigen::VectorXd init(static_cast<Eigen::Index>(kAtlas.size()));
  for (Eigen::Index j = 0; j < init.size(); ++j) init[j] = 0.01 * static_cast<double>(j) - 0.1;
  tr.set_offsets(init);
  const Sample s = at(tr, 0.0);
  for (std::size_t j = 0; j < kAtlas.size(); ++j) {
    EXPECT_NEAR(s.q[j], init[static_cast<Eigen::Index>(j)], 1e-14) << kAtlas[j];
  }
}

TEST(TeapotMotion, CommittedFileIsTheScriptsOutput) {
  const std::string out = temp_path("teapot.motion");
  const std::string cmd =
      std::string("python3 '") + SKINWBC_TEAPOT_SCRIPT + "' --out '" + out + "' > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto slurp = [](const std::string& path) {
    std::ifstream f(path);
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  const std::string made = slurp(out), shipped = slurp(SKINWBC_TEAPOT_MOTION);
  std::remove(out.c_str());
  EXPECT_FALSE(made.empty());
  EXPECT_TRUE(made == shipped) << "deploy/motions/teapot.motion differs from "
                                  "scripts/make_teapot_motion.py's output: regenerate it";
}
