// Unit tests of the URDF loader (sim/humanoid/urdf_robot.h): the shipped
// Atlas v4 model and every error the brief names.

#include "sim/humanoid/urdf_robot.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <regex>
#include <string>

namespace skinwbc::sim {
namespace {

// The message of the UrdfError that `f` throws ("" if none is thrown).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const UrdfError& e) {
    return e.what();
  }
  return "";
}

// A minimal two-link robot; `extra` is spliced in before </robot>.
std::string tiny_urdf(const std::string& joint_parent = "base", const std::string& extra = "") {
  return R"(<?xml version="1.0"?>
<robot name="tiny">
  <link name="base">
    <inertial><mass value="2"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.3"/></inertial>
  </link>
  <link name="arm">
    <inertial><mass value="1"/><origin xyz="0.5 0 0" rpy="0 0 1.5707963267948966"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link=")" + joint_parent + R"("/><child link="arm"/>
    <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 2 0"/>
    <limit lower="-1" upper="2" effort="30" velocity="4"/><dynamics damping="0.5" friction="0.1"/>
  </joint>
)" + extra + "</robot>\n";
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(UrdfRobot, AtlasLoads28RevoluteJointsAndAFreePelvis) {
  const RobotDescription atlas = load_urdf(kDefaultAtlasUrdf);
  EXPECT_EQ(atlas.name, "atlas");
  EXPECT_EQ(atlas.base_link, "pelvis");
  EXPECT_TRUE(atlas.base_floating);
  EXPECT_EQ(atlas.world_joint, "attach_pelvis_to_ground");
  EXPECT_NEAR(atlas.initial_base_pose.translation().z(), 0.7, 1e-12);
  EXPECT_TRUE(atlas.initial_base_pose.linear().isIdentity(1e-12));

  int revolute = 0, actuated = 0, fixed = 0, continuous = 0;
  for (const UrdfJoint& j : atlas.joints) {
    revolute += j.type == UrdfJointType::kRevolute;
    fixed += j.type == UrdfJointType::kFixed;
    continuous += j.type == UrdfJointType::kContinuous;
    actuated += j.actuated_rotary();
    EXPECT_NE(j.type, UrdfJointType::kFloating) << j.name;
  }
  EXPECT_EQ(revolute, 28);
  EXPECT_EQ(actuated, 28);  // the lidar's continuous joint has no motor
  EXPECT_EQ(continuous, 1);
  EXPECT_EQ(fixed, 17);
  // "world" is not a link; every other link of the file is.
  EXPECT_EQ(atlas.find_link("world"), -1);
  EXPECT_EQ(atlas.links.size(), atlas.joints.size() + 1);

  // Total mass = the sum of the file's 42 <mass> values, summed from the
  // file with grep/awk: 159.854574 kg (including the 1e-5 kg sensor frames).
  EXPECT_NEAR(atlas.total_mass(), 159.854574, 1e-9);

  // Spot checks against the file.
  const UrdfJoint& knee = atlas.require_joint("l_leg_kny", "test");
  EXPECT_EQ(knee.parent, "l_uleg");
  EXPECT_EQ(knee.child, "l_lleg");
  EXPECT_NEAR(knee.origin.translation().x(), -0.05, 1e-12);
  EXPECT_NEAR(knee.origin.translation().z(), -0.374, 1e-12);
  EXPECT_TRUE(knee.axis.isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_DOUBLE_EQ(knee.lower, 0.0);
  EXPECT_DOUBLE_EQ(knee.upper, 2.35637);
  EXPECT_DOUBLE_EQ(knee.effort, 246);
  EXPECT_DOUBLE_EQ(knee.velocity, 12);
  EXPECT_DOUBLE_EQ(knee.damping, 0.1);
  const UrdfLink& foot = atlas.require_link("l_foot", "test");
  EXPECT_DOUBLE_EQ(foot.mass, 2.05);
  EXPECT_TRUE(foot.com.isApprox(Eigen::Vector3d(0.027, 0, -0.067)));

  // Tree order: every joint's parent link is the base or the child of an
  // earlier joint.
  std::vector<bool> placed(atlas.links.size(), false);
  placed[atlas.base] = true;
  for (const UrdfJoint& j : atlas.joints) {
    EXPECT_TRUE(placed[j.parent_link]) << j.name;
    placed[j.child_link] = true;
  }
}

TEST(UrdfRobot, InertialOriginRotationIsAppliedAndAxisNormalized) {
  const RobotDescription r = parse_urdf(tiny_urdf(), "tiny.urdf");
  ASSERT_EQ(r.joints.size(), 1u);
  EXPECT_EQ(r.base_link, "base");
  EXPECT_TRUE(r.base_floating);  // no world joint: a free root
  EXPECT_TRUE(r.joints[0].axis.isApprox(Eigen::Vector3d::UnitY()));
  // rpy = (0, 0, 90 deg) swaps ixx and iyy in the link frame.
  const UrdfLink& arm = r.require_link("arm", "test");
  EXPECT_NEAR(arm.inertia(0, 0), 0.02, 1e-12);
  EXPECT_NEAR(arm.inertia(1, 1), 0.01, 1e-12);
  EXPECT_NEAR(arm.inertia(2, 2), 0.03, 1e-12);
  EXPECT_DOUBLE_EQ(r.total_mass(), 3.0);
}

TEST(UrdfRobot, WorldParentIsHandledAndFixedWorldJointFixesTheBase) {
  const std::string extra = R"(<joint name="to_world" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="1 2 3" rpy="0 0 0"/></joint>
)";
  const RobotDescription r = parse_urdf(tiny_urdf("base", extra), "fixed.urdf");
  EXPECT_FALSE(r.base_floating);
  EXPECT_EQ(r.world_joint, "to_world");
  EXPECT_TRUE(r.initial_base_pose.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_EQ(r.joints.size(), 1u);
}

TEST(UrdfRobot, MissingFileSaysFileNotFound) {
  const std::string msg = error_of([] { load_urdf("/nonexistent/robot.urdf"); });
  EXPECT_NE(msg.find("/nonexistent/robot.urdf"), std::string::npos) << msg;
  EXPECT_NE(msg.find("file not found"), std::string::npos) << msg;
}

TEST(UrdfRobot, MalformedXmlGivesTheLine) {
  const std::string path = write_temp("malformed.urdf", "<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n");
  const std::string msg = error_of([&] { load_urdf(path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_TRUE(std::regex_search(msg, std::regex("malformed XML at line [0-9]+"))) << msg;
}

TEST(UrdfRobot, PlainUrdfFileLoadsLikeTheGzippedAtlas) {
  const std::string path = write_temp("tiny.urdf", tiny_urdf());
  const RobotDescription a = load_urdf(path);
  EXPECT_EQ(a.joints.size(), 1u);
  EXPECT_EQ(a.source, path);
}

TEST(UrdfRobot, UnknownParentOtherThanWorldIsNamed) {
  const std::string msg = error_of([] { parse_urdf(tiny_urdf("torso"), "bad.urdf"); });
  EXPECT_NE(msg.find("bad.urdf"), std::string::npos) << msg;
  EXPECT_NE(msg.find("joint 'shoulder'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("parent link 'torso'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("links: base, arm"), std::string::npos) << msg;
}

TEST(UrdfRobot, WorldJointOfAMovingTypeIsRejected) {
  const std::string extra = R"(<joint name="slide" type="prismatic"><parent link="world"/><child link="base"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
)";
  const std::string msg = error_of([&] { parse_urdf(tiny_urdf("base", extra), "w.urdf"); });
  EXPECT_NE(msg.find("'world'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("got 'prismatic'"), std::string::npos) << msg;
}

TEST(UrdfRobot, RequireLinkNamesTheContextAndTheLinks) {
  const RobotDescription r = parse_urdf(tiny_urdf(), "tiny.urdf");
  EXPECT_EQ(&r.require_link("arm", "x"), &r.links[1]);
  const std::string msg = error_of([&] { r.require_link("l_foot", "HumanoidParams.feet.left_link"); });
  EXPECT_NE(msg.find("link 'l_foot' named in HumanoidParams.feet.left_link is not in the URDF (links: base, arm)"),
            std::string::npos)
      << msg;
}

TEST(UrdfRobot, UrdfdomRejectionsAreReported) {
  // A revolute joint without <limit>: urdfdom's own check; its reason is
  // captured from console_bridge.
  std::string text = tiny_urdf();
  text = std::regex_replace(text, std::regex("<limit[^>]*/>"), "");
  const std::string msg = error_of([&] { parse_urdf(text, "nolimit.urdf"); });
  EXPECT_NE(msg.find("nolimit.urdf: urdfdom rejected the file"), std::string::npos) << msg;
}

}  // namespace
}  // namespace skinwbc::sim
