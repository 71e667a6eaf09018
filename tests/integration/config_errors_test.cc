// Bad input at start-up: every executable must refuse a broken graph with a
// message naming file, line and field, exit non-zero, and leave nothing
// running.
#include <gtest/gtest.h>

#include "tests/integration/harness.h"

#ifndef SKINWBC_DEPLOY_FOR_TESTS
#error "SKINWBC_DEPLOY_FOR_TESTS must be defined by the build"
#endif

using namespace skinwbc;

namespace {

struct Case {
  const char* executable;
  const char* component_xml;  // the component element
  const char* expect;         // in the message
  int line;                   // reported line
  // Add the executable's <input>/<output> declarations (after everything
  // else, so the reported lines stay): false for the cases about wiring.
  bool ports = true;
};

// Every topic each executable may read or write, inputs optional: nothing
// else runs, and the wiring must not stop a component before its
// parameters are checked.
std::string ports_of(const std::string& exe) {
  auto in = [](const char* t, const char* type) {
    return std::string("  <input topic=\"") + t + "\" type=\"" + type + "\" optional=\"true\"/>\n";
  };
  auto out = [](const char* t, const char* type) {
    return std::string("  <output topic=\"") + t + "\" type=\"" + type + "\"/>\n";
  };
  if (exe == "skinwbc_sim") {
    return in("torque_command", "TorqueCommand") + in("push", "PushCommand") +
           out("joint_state", "JointState") + out("skin_raw", "SkinFrame") +
           out("ft_raw", "Wrench") + out("contact_truth", "ContactTruth") +
           out("foot_ft", "FootWrenches") + out("humanoid_truth", "HumanoidTruth");
  }
  if (exe == "skinwbc_wbo") {
    return in("joint_state", "JointState") + in("reference", "ReferenceSample") +
           in("tau_id", "JointTorques") + in("tau_cm", "ContactTorque") +
           in("dynamics", "DynamicsTerms") + in("balance", "BalanceCommand") +
           out("torque_command", "TorqueCommand") + out("tracking", "TrackingReport") +
           out("control_terms", "ControlTerms") + out("contact_forces", "ContactForces");
  }
  if (exe == "skinwbc_trajectory_source") {
    return in("joint_state", "JointState") + out("reference", "ReferenceSample");
  }
  if (exe == "skinwbc_gating_classifier") {
    return in("skin", "SkinActivation") + in("ft", "Wrench") + out("experts", "ExpertActivation");
  }
  if (exe == "skinwbc_ft_reader") return in("ft_raw", "Wrench") + out("ft", "Wrench");
  if (exe == "skinwbc_humanoid_id") {
    return in("joint_state", "JointState") + in("foot_ft", "FootWrenches") +
           in("reference", "ReferenceSample") + out("dynamics", "DynamicsTerms");
  }
  if (exe == "skinwbc_balance") return in("dynamics", "DynamicsTerms") + out("balance", "BalanceCommand");
  ADD_FAILURE() << "no ports for " << exe;
  return "";
}

class ConfigErrors : public ::testing::TestWithParam<Case> {};

TEST_P(ConfigErrors, ExitWithFileLineAndField) {
  const Case c = GetParam();
  test::TempDir dir;
  std::string component = c.component_xml;
  const auto close = component.rfind("</component>");
  if (c.ports && close != std::string::npos) component.insert(close, ports_of(c.executable));
  const std::string path = dir.write("bad.xml", std::string("<graph name=\"bad\">\n") +
                                                   component + "\n</graph>\n");
  std::string out;
  const int rc = test::run_capture(test::bin_dir() + "/" + c.executable + " --graph " + path +
                                       " --name c --domain 35",
                                   out);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find(path + ":" + std::to_string(c.line) + ":"), std::string::npos) << out;
  EXPECT_NE(out.find(c.expect), std::string::npos) << out;
}

INSTANTIATE_TEST_SUITE_P(
    AllComponents, ConfigErrors,
    ::testing::Values(
        Case{"skinwbc_sim",
             "<component name=\"c\" executable=\"skinwbc_sim\">\n"
             "  <param name=\"dtt\" value=\"0.001\"/>\n</component>",
             "unknown parameter 'dtt'", 3},
        Case{"skinwbc_sim",
             "<component name=\"c\" executable=\"skinwbc_sim\">\n"
             "  <param name=\"mode\" value=\"fast\"/>\n</component>",
             "parameter 'mode': expected one of lockstep | realtime, got 'fast'", 3},
        Case{"skinwbc_sim",
             "<component name=\"c\" executable=\"skinwbc_sim\">\n"
             "  <param name=\"dt\" value=\"nan\"/>\n</component>",
             "parameter 'dt': expected a number in", 3},
        Case{"skinwbc_wbo",
             "<component name=\"c\" executable=\"skinwbc_wbo\">\n"
             "  <param name=\"kp\" value=\"1 2 3\"/>\n</component>",
             "parameter 'kp': expected 4 numbers", 3},
        Case{"skinwbc_wbo",
             "<component name=\"c\" executable=\"skinwbc_wbo\">\n"
             "  <param name=\"kp\" value=\"1 2 3 4\"/>\n</component>",
             "missing required parameter 'kd'", 2},
        Case{"skinwbc_trajectory_source",
             "<component name=\"c\" executable=\"skinwbc_trajectory_source\">\n"
             "  <param name=\"center\" value=\"0 0 0 0\"\n</component>",
             "malformed XML", 3, false},
        Case{"skinwbc_wbo",
             "<component name=\"c\" executable=\"skinwbc_wbo\">\n"
             "  <param name=\"cpus\" value=\"0,x\"/>\n</component>",
             "parameter 'cpus': expected CPU numbers", 3},
        Case{"skinwbc_gating_classifier",
             "<component name=\"c\" executable=\"skinwbc_gating_classifier\">\n"
             "  <param name=\"mode\" value=\"svm\"/>\n</component>",
             "mode 'svm' needs parameter 'model'", 2},
        Case{"skinwbc_gating_classifier",
             "<component name=\"c\" executable=\"skinwbc_gating_classifier\">\n"
             "  <param name=\"mode\" value=\"svm\"/>\n"
             "  <param name=\"model\" value=\"/nonexistent/gating.model\"/>\n</component>",
             "/nonexistent/gating.model", 4},
        Case{"skinwbc_gating_classifier",
             "<component name=\"c\" executable=\"skinwbc_gating_classifier\">\n"
             "  <param name=\"n_experts\" value=\"2\"/>\n"
             "  <param name=\"on_threshold\" value=\"1 1\"/>\n"
             "  <param name=\"off_threshold\" value=\"2 0.5\"/>\n</component>",
             "parameter 'off_threshold': expected values <= on_threshold", 5},
        Case{"skinwbc_ft_reader",
             "<component name=\"c\" executable=\"skinwbc_ft_reader\">\n"
             "  <param name=\"cutoff\" value=\"600\"/>\n</component>",
             "cutoff", 2},
        // The humanoid's components.
        Case{"skinwbc_sim",
             "<component name=\"c\" executable=\"skinwbc_sim\">\n"
             "  <param name=\"robot\" value=\"atlas\"/>\n"
             "  <param name=\"urdf\" value=\"/nonexistent/atlas.urdf\"/>\n</component>",
             "parameter 'urdf': expected a loadable humanoid URDF (/nonexistent/atlas.urdf", 4},
        Case{"skinwbc_sim",
             "<component name=\"c\" executable=\"skinwbc_sim\">\n"
             "  <param name=\"robot\" value=\"atlas\"/>\n"
             "  <param name=\"pushes\" value=\"3 utorso 100 0\"/>\n</component>",
             "parameter 'pushes': expected items 'start body fx fy fz duration [px py pz]'", 4},
        Case{"skinwbc_sim",
             "<component name=\"c\" executable=\"skinwbc_sim\">\n"
             "  <param name=\"robot\" value=\"atlas\"/>\n"
             "  <param name=\"pushes\" value=\"3 no_such_link 100 0 0 0.2\"/>\n</component>",
             "no_such_link", 4},
        Case{"skinwbc_humanoid_id",
             "<component name=\"c\" executable=\"skinwbc_humanoid_id\">\n"
             "  <param name=\"urdf\" value=\"/nonexistent/atlas.urdf\"/>\n</component>",
             "parameter 'urdf'", 3},
        Case{"skinwbc_balance",
             "<component name=\"c\" executable=\"skinwbc_balance\">\n"
             "  <param name=\"poles\" value=\"-70 -69.5 -69.3 -69.8 -5 -4.8 -4.7\"/>\n</component>",
             "parameter 'poles': expected 8 numbers", 3},
        Case{"skinwbc_wbo",
             "<component name=\"c\" executable=\"skinwbc_wbo\">\n"
             "  <param name=\"mode\" value=\"floating_base\"/>\n</component>",
             "missing required parameter 'tau_max'", 2},
        Case{"skinwbc_trajectory_source",
             "<component name=\"c\" executable=\"skinwbc_trajectory_source\">\n"
             "  <param name=\"source\" value=\"motion\"/>\n"
             "  <param name=\"motion_file\" value=\"" SKINWBC_DEPLOY_FOR_TESTS "/motions/teapot.motion\"/>\n"
             "  <param name=\"joint_names\" value=\"back_bkz,back_bky\"/>\n</component>",
             "motion lists 23 joints, the robot has only 2 (back_bkz back_bky)", 4},
        // The robot's list with back_bkx misnamed: the motion's back_bkx has no joint.
        Case{"skinwbc_trajectory_source",
             "<component name=\"c\" executable=\"skinwbc_trajectory_source\">\n"
             "  <param name=\"source\" value=\"motion\"/>\n"
             "  <param name=\"motion_file\" value=\"" SKINWBC_DEPLOY_FOR_TESTS "/motions/teapot.motion\"/>\n"
             "  <param name=\"joint_names\" value=\"back_bkz,back_bky,back_roll,l_arm_shz,l_arm_shx,l_arm_ely,l_arm_elx,l_arm_wry,l_arm_wrx,neck_ry,r_arm_shz,r_arm_shx,r_arm_ely,r_arm_elx,r_arm_wry,r_arm_wrx,l_leg_hpz,l_leg_hpx,l_leg_hpy,l_leg_kny,l_leg_aky,l_leg_akx,r_leg_hpz,r_leg_hpx,r_leg_hpy,r_leg_kny,r_leg_aky,r_leg_akx\"/>\n</component>",
             "'back_bkx'", 4},
        // The wiring: a component may only read and write what its graph
        // entry declares, with the type it really uses.
        Case{"skinwbc_ft_reader",
             "<component name=\"c\" executable=\"skinwbc_ft_reader\">\n"
             "  <output topic=\"ft\" type=\"Wrench\"/>\n</component>",
             "component 'c' reads topic 'ft_raw' (Wrench) but its graph entry declares no such "
             "<input>: add <input topic=\"ft_raw\" type=\"Wrench\"/>", 2, false},
        Case{"skinwbc_ft_reader",
             "<component name=\"c\" executable=\"skinwbc_ft_reader\">\n"
             "  <input topic=\"ft_raw\" type=\"SkinFrame\" optional=\"true\"/>\n"
             "  <output topic=\"ft\" type=\"Wrench\"/>\n</component>",
             "<input topic='ft_raw'> declares type 'SkinFrame', but the component reads 'Wrench'", 3,
             false},
        Case{"skinwbc_ft_reader",
             "<component name=\"c\" executable=\"skinwbc_ft_reader\">\n"
             "  <input topic=\"ft_raw\" type=\"Wrench\" optional=\"true\"/>\n</component>",
             "writes topic 'ft' (Wrench) but its graph entry declares no such <output>", 2, false}));

TEST(ConfigErrors, MissingGraphFile) {
  std::string out;
  const int rc = test::run_capture(test::bin_dir() + "/skinwbc_sim --graph /nonexistent.xml", out);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("/nonexistent.xml: cannot open graph file"), std::string::npos) << out;
}

TEST(ConfigErrors, LauncherNamesTheComponentThatFailedAndStopsTheRest) {
  test::TempDir dir;
  std::string xml = test::arm_graph_xml(1.0, "", "<param name=\"kp_typo\" value=\"1\"/>");
  const std::string path = dir.write("arm.xml", xml);
  std::string out;
  const int rc = test::run_capture(
      test::bin_dir() + "/skinwbc_launch --graph " + path + " --domain 36 --start-timeout 30", out);
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(out.find("unknown parameter 'kp_typo'"), std::string::npos) << out;
  EXPECT_NE(out.find("'wbo'"), std::string::npos) << out;
  EXPECT_NE(out.find("exited with code 2"), std::string::npos) << out;
  // Nothing half-started: the launcher stopped sim and trajectory too.
  std::string ps;
  test::run_capture("pgrep -f -- '[-]-domain 36' || true", ps);
  EXPECT_TRUE(ps.empty()) << ps;
}

}  // namespace
