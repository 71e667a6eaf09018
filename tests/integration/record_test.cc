// Recording a run and training the gating from it: the bottle graph
// (deploy/arm_pd_bottle.xml, 6 s of sim time in lock-step) with a
// skinwbc_record component recording joint_state, skin, ft and
// contact_truth. The files must hold about one sample per cycle, with gaps
// reported as the files show them, be closed cleanly by the SIGTERM that
// stops the graph, show the contact with the bottle in the ground truth,
// and train an SVM gating (skinwbc_train svm) that beats a constant answer
// on held-out cycles and that skinwbc_gating_classifier loads. A recorder
// asked for an unknown type refuses to start, naming it and the known ones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "components/gating/gating.h"
#include "components/gp/gp_model_file.h"
#include "components/recorder/recording.h"
#include "tests/integration/harness.h"

using namespace skinwbc;
using runtime::LifecycleState;

#ifndef SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif

namespace {

constexpr int kDomain = 48;
constexpr std::uint64_t kLastCycle = 6000;  // duration 6 s at dt 1 ms

// Set `name` of `component` in graph XML to `value`, replacing the
// parameter if it is there.
void set_param(std::string& xml, const std::string& component, const std::string& name,
               const std::string& value) {
  const auto begin = xml.find("<component name=\"" + component + "\"");
  ASSERT_NE(begin, std::string::npos) << "no component '" << component << "' in the shipped graph";
  const auto end = xml.find("</component>", begin);
  const std::string line = "<param name=\"" + name + "\" value=\"" + value + "\"/>";
  const auto at = xml.find("<param name=\"" + name + "\"", begin);
  if (at != std::string::npos && at < end) {
    xml.replace(at, xml.find("/>", at) + 2 - at, line);
  } else {
    xml.insert(end, "  " + line + "\n  ");
  }
}

// The shipped bottle graph, 6 s, with the recorder. Its readers should
// match before cycle 0 (a volatile topic matched late misses what went
// before): the sim and the skin and F/T readers wait for one more reader of
// their outputs, and the recorder comes first in the graph (started first,
// discovered early) for contact_truth, which nobody waits for.
std::string graph_xml(const std::string& out) {
  std::ifstream in(std::string(SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS) + "/arm_pd_bottle.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  set_param(xml, "sim", "duration", "6");
  set_param(xml, "sim", "expect_readers", "3");     // trajectory, wbo, recorder
  set_param(xml, "skin_reader", "expect_readers", "2");  // gating, recorder
  set_param(xml, "ft_reader", "expect_readers", "2");
  set_param(xml, "gating", "expect_readers", "1");        // recorder
  const auto wbo = xml.find("<param name=\"mode\" value=\"pd\"/>");
  EXPECT_NE(wbo, std::string::npos);
  xml.insert(wbo, "<param name=\"expect_terms_readers\" value=\"1\"/>\n    ");  // recorder
  const auto sim = xml.find("  <component name=\"sim\"");
  EXPECT_NE(sim, std::string::npos);
  xml.insert(sim,
             "  <component name=\"recorder\" executable=\"skinwbc_record\">\n"
             "    <input topic=\"joint_state\" type=\"JointState\" optional=\"true\"/>\n"
             "    <input topic=\"skin\" type=\"SkinActivation\" optional=\"true\"/>\n"
             "    <input topic=\"ft\" type=\"Wrench\" optional=\"true\"/>\n"
             "    <input topic=\"contact_truth\" type=\"ContactTruth\" optional=\"true\"/>\n"
             "    <input topic=\"control_terms\" type=\"ControlTerms\" optional=\"true\"/>\n"
             "    <input topic=\"experts\" type=\"ExpertActivation\" optional=\"true\"/>\n"
             "    <param name=\"out\" value=\"" + out + "\"/>\n"
             "    <param name=\"topics\" value=\"joint_state:JointState,skin:SkinActivation,"
             "ft:Wrench,contact_truth:ContactTruth,control_terms:ControlTerms,experts:ExpertActivation\"/>\n"
             "    <param name=\"status_period\" value=\"0.05\"/>\n"
             "  </component>\n");
  return xml;
}

// Cycles of one file: strictly increasing (duplicates were skipped), and
// the gaps the file shows.
struct FileCycles {
  std::uint64_t samples = 0, first = 0, last = 0, gaps = 0;
  bool increasing = true;
};

template <typename T>
FileCycles file_cycles(const std::string& path) {
  FileCycles c;
  const auto v = recording::read_all<T>(path);
  c.samples = v.size();
  if (v.empty()) return c;
  c.first = v.front().cycle();
  c.last = v.back().cycle();
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (v[i].cycle() <= v[i - 1].cycle()) c.increasing = false;
    else c.gaps += v[i].cycle() - v[i - 1].cycle() - 1;
  }
  return c;
}

double number_after(const std::string& text, const std::string& label) {
  const std::regex re(label + " ([0-9.]+)");
  std::smatch m;
  if (!std::regex_search(text, m, re)) return -1.0;
  return std::stod(m[1].str());
}

}  // namespace

TEST(Record, BottleRunIsRecordedAndTrainsTheGating) {
  test::TempDir dir;
  const std::string run = dir.path() + "/run";
  {
    test::GraphFixture fx(dir.write("record.xml", graph_xml(run)), kDomain);
    fx.runner().wait_active(std::chrono::seconds(60));
    ASSERT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::seconds(120)));
    // The recorder has written the last cycle (its status cycle is the newest
    // it wrote); the skin and F/T readers' last samples follow within a ms.
    std::string why;
    ASSERT_TRUE(fx.runner().wait_until(
        [](const launcher::StatusMap& st) {
          auto it = st.find("recorder");
          return it != st.end() && it->second.cycle() >= kLastCycle;
        },
        std::chrono::seconds(20), &why))
        << why;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    for (const auto& e : fx.runner().stop()) {
      if (e.name == "recorder") {
        EXPECT_EQ(e.exit_code, 0) << "the recorder did not stop cleanly on SIGTERM: " << e.describe();
      }
    }
  }

  // -- the files ---------------------------------------------------------------
  const recording::RunManifest m = recording::read_manifest(run);
  EXPECT_GT(m.stopped_unix_ns, m.started_unix_ns) << "run.txt not finalised at exit";
  ASSERT_EQ(m.topics.size(), 6u);
  struct Expect {
    const char* topic;
    std::uint64_t first;  // first cycle the writer publishes
  };
  // Every writer publishes every cycle from 0 (the skin and F/T readers
  // flag the cycles they calibrate and tare on).
  const Expect expect[] = {{"joint_state", 0},   {"skin", 0},          {"ft", 0},
                           {"contact_truth", 0}, {"control_terms", 0}, {"experts", 0}};
  std::map<std::string, FileCycles> cycles;
  cycles["joint_state"] = file_cycles<msg::JointState>(recording::topic_file(run, "joint_state"));
  cycles["skin"] = file_cycles<msg::SkinActivation>(recording::topic_file(run, "skin"));
  cycles["ft"] = file_cycles<msg::Wrench>(recording::topic_file(run, "ft"));
  cycles["contact_truth"] = file_cycles<msg::ContactTruth>(recording::topic_file(run, "contact_truth"));
  cycles["control_terms"] = file_cycles<msg::ControlTerms>(recording::topic_file(run, "control_terms"));
  cycles["experts"] = file_cycles<msg::ExpertActivation>(recording::topic_file(run, "experts"));
  for (const auto& e : expect) {
    SCOPED_TRACE(e.topic);
    const recording::TopicSummary* t = m.topic(e.topic);
    ASSERT_NE(t, nullptr);
    const FileCycles& c = cycles[e.topic];
    const std::string path = recording::topic_file(run, e.topic);
    recording::RecordingReader r(path);
    EXPECT_TRUE(r.complete()) << "not closed: " << path;
    EXPECT_EQ(r.count(), t->samples);
    EXPECT_EQ(c.samples, t->samples);
    EXPECT_TRUE(c.increasing) << "a duplicate or out-of-order cycle was written";
    // One sample per cycle the writer published, up to the last: nothing
    // lost but reported gaps and what went out before the recorder's reader
    // had matched the writer. The writers wait until they see the reader,
    // but the reader may see the writer some ms later and drops what comes
    // before (measured: 0 to 61 cycles at the start; contact_truth, which
    // nobody waits for, likewise).
    const std::uint64_t published = kLastCycle - e.first + 1;
    EXPECT_LE(c.samples, published);
    EXPECT_GE(c.samples, published * 75 / 100);
    EXPECT_LE(c.first, e.first + 180);
    EXPECT_GE(c.last, kLastCycle - 5);
    EXPECT_EQ(t->first_cycle, c.first);
    EXPECT_EQ(t->last_cycle, c.last);
    // The gaps run.txt reports are those in the file, and every cycle of
    // the range is either recorded or a gap. On a machine to itself
    // (RUN_SERIAL) none were measured; with another graph saturating both
    // cores the whole pipeline loses samples (the control QoS keeps 8 per
    // writer for retransmission), the skin reader and the recorder alike:
    // up to 12 % measured. The bound only catches a recorder that loses
    // samples wholesale.
    EXPECT_EQ(t->gaps, c.gaps);
    EXPECT_EQ(c.last - c.first + 1, c.samples + c.gaps);
    EXPECT_LE(c.gaps, published / 4);
    EXPECT_EQ(t->dropped, 0u) << "the recorder's own queue overflowed";
    std::printf("%-14s %5llu samples, cycles %llu..%llu, %llu gaps, %llu re-sent skipped, %llu dropped\n",
                e.topic, static_cast<unsigned long long>(c.samples), static_cast<unsigned long long>(c.first),
                static_cast<unsigned long long>(c.last), static_cast<unsigned long long>(c.gaps),
                static_cast<unsigned long long>(t->duplicates), static_cast<unsigned long long>(t->dropped));
  }

  // -- the ground truth saw the bottle -----------------------------------------
  const auto truth = recording::read_all<msg::ContactTruth>(recording::topic_file(run, "contact_truth"));
  std::uint64_t touching = 0, first_touch = 0;
  double max_force = 0.0;
  for (const auto& t : truth) {
    EXPECT_EQ(t.n_obstacles(), 1u);
    if ((t.mask() & 1u) == 0) continue;
    if (touching++ == 0) first_touch = t.cycle();
    max_force = std::max(max_force, t.normal_force());
  }
  std::printf("contact_truth: bottle touching on %llu cycles, first at %llu, normal force max %.2f N\n",
              static_cast<unsigned long long>(touching), static_cast<unsigned long long>(first_touch), max_force);
  EXPECT_GT(touching, 500u);       // measured 965 of 6001
  EXPECT_LT(touching, 3000u);      // and free most of the time
  EXPECT_GT(first_touch, 500u);    // the arm starts clear of it (ramp 1 s)
  EXPECT_GT(max_force, 1.0);

  // -- the command-line tools --------------------------------------------------
  std::string out;
  EXPECT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_recording info " + run, out), 0) << out;
  for (const auto& e : expect) EXPECT_NE(out.find(e.topic), std::string::npos) << out;
  const std::string csv = dir.path() + "/truth.csv";
  ASSERT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_recording csv " + run + " contact_truth --out " + csv, out),
            0)
      << out;
  {
    std::ifstream in(csv);
    std::string header;
    std::getline(in, header);
    EXPECT_EQ(header, "cycle,sim_time,stamp_ns,force_0,force_1,force_2,point_0,point_1,point_2,"
                      "normal_force,mask,n_obstacles");
    std::size_t rows = 0;
    for (std::string l; std::getline(in, l);) ++rows;
    EXPECT_EQ(rows, truth.size());
  }

  // -- train GP models straight from the recording ------------------------------
  // The contact expert: [q, F] -> u - tau_ID over the cycles the gating
  // selected expert 0 (the optimizer runs PD here, so tau_ID = 0): the tool
  // finds every selected cycle and writes a model of the expert's shape.
  {
    const std::string gp_file = dir.path() + "/expert0.gp";
    ASSERT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_train gp --recording " + run +
                                    " --target contact --expert 0 --max-samples 200 --restarts 1 --out " + gp_file,
                                out),
              0)
        << out;
    std::printf("%s", out.c_str());
    const gp::GpModel model = gp::load_model(gp_file, 7, 4);
    const auto experts = recording::read_all<msg::ExpertActivation>(recording::topic_file(run, "experts"));
    std::uint64_t selected = 0;
    for (const auto& e : experts) selected += (e.mask() & 1u) ? 1u : 0u;
    EXPECT_NE(out.find("expert 0 selected on " + std::to_string(selected) + " cycles"), std::string::npos) << out;
    EXPECT_GT(selected, 300u);
    EXPECT_NE(out.find("log marginal likelihood"), std::string::npos) << out;
    EXPECT_EQ(model.input_dim(), 7);
    EXPECT_EQ(model.output_dim(), 4);
  }
  // The learned ID model's table, [q, qd, qdd] -> u.
  {
    const std::string gp_file = dir.path() + "/id.gp";
    ASSERT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_train gp --recording " + run +
                                    " --target id --max-samples 150 --restarts 0 --out " + gp_file,
                                out),
              0)
        << out;
    EXPECT_NO_THROW(gp::load_model(gp_file, 12, 4)) << out;
  }
  // A topic the recording lacks: named, with the directory, nothing written.
  {
    const std::string gp_file = dir.path() + "/none.gp";
    EXPECT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_train gp --recording " + run +
                                    " --target contact --experts-topic gating_out --out " + gp_file,
                                out),
              2)
        << out;
    EXPECT_NE(out.find("gating_out"), std::string::npos) << out;
    EXPECT_FALSE(std::filesystem::exists(gp_file));
  }

  // -- train the gating --------------------------------------------------------
  // Bound: a constant answer ("no contact") scores the majority share in
  // accuracy and 0.5 in balanced accuracy (mean recall over the classes).
  // The skin responds on ~97 % of the contact cycles, but it also stays on
  // for 50-100 cycles after each release (the skin filter's lag): those
  // cycles are labelled "no contact" by the ground truth and no skin-based
  // classifier gets them right, which caps the plain accuracy near the
  // majority share on held-out sets rich in releases. Hence the bound is
  // on the balanced accuracy, with the plain accuracy merely above the
  // constant answer's. Six seconds hold three contact episodes, so one
  // split tests on a few of them and its figure varies with the split: the
  // bound is on the mean over three fixed-seed splits. Measured (C, gamma
  // by the tool's grid search), one split: balanced 0.88-0.995 over seeds
  // 1-8 on four recordings, 0.71 once on a machine loaded by another graph;
  // mean of seeds 1-3: 0.92-0.95.
  const std::string model = dir.path() + "/gating.svm";
  double accuracy = 0.0, majority = 0.0, balanced = 0.0;
  constexpr int kSplits = 3;
  for (int seed = 1; seed <= kSplits; ++seed) {
    ASSERT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_train svm --recording " + run + " --out " + model +
                                    " --n-regions 4 --seed " + std::to_string(seed),
                                out),
              0)
        << out;
    if (seed == 1) std::printf("%s", out.c_str());
    const double acc = number_after(out, "held-out accuracy");
    const double maj = number_after(out, "majority class");
    const double bal = number_after(out, "balanced accuracy");
    ASSERT_GT(acc, 0.0) << out;
    ASSERT_GT(maj, 0.0) << out;
    ASSERT_GT(bal, 0.0) << out;
    std::printf("split seed %d: held-out accuracy %.4f (majority %.4f), balanced %.4f\n", seed, acc, maj, bal);
    accuracy += acc / kSplits;
    majority += maj / kSplits;
    balanced += bal / kSplits;
  }
  EXPECT_GE(balanced, 0.85);
  EXPECT_GT(accuracy, majority);

  // The model is one the gating loads: the library call it makes, then the
  // component itself (it gets past its configuration and waits for peers,
  // which this test does not start).
  EXPECT_NO_THROW(gating::SvmGating::load(model, 2 * 4 + 2));
  const std::string gate_xml = dir.write("gate.xml", "<graph name=\"gate\">\n"
                                                     "  <component name=\"gating\" executable=\"skinwbc_gating_classifier\">\n"
                                                     "    <input topic=\"skin\" type=\"SkinActivation\" optional=\"true\"/>\n"
                                                     "    <input topic=\"ft\" type=\"Wrench\" optional=\"true\"/>\n"
                                                     "    <output topic=\"experts\" type=\"ExpertActivation\"/>\n"
                                                     "    <param name=\"mode\" value=\"svm\"/>\n"
                                                     "    <param name=\"model\" value=\"" + model + "\"/>\n"
                                                     "    <param name=\"n_regions\" value=\"4\"/>\n"
                                                     "    <param name=\"match_timeout\" value=\"0.3\"/>\n"
                                                     "  </component>\n"
                                                     "</graph>\n");
  const int rc = test::run_capture(test::bin_dir() + "/skinwbc_gating_classifier --graph " + gate_xml +
                                       " --name gating --domain " + std::to_string(kDomain),
                                   out);
  EXPECT_EQ(out.find("configuration error"), std::string::npos) << out;
  EXPECT_NE(out.find("peers missing"), std::string::npos) << out;
  EXPECT_EQ(rc, 1) << out;
}

TEST(Record, UnknownTypeIsAConfigurationErrorListingTheKnownOnes) {
  test::TempDir dir;
  const std::string xml = dir.write("bad.xml", "<graph name=\"bad\">\n"
                                               "  <component name=\"recorder\" executable=\"skinwbc_record\">\n"
                                               "    <param name=\"out\" value=\"" + dir.path() + "/run\"/>\n"
                                               "    <param name=\"topics\" value=\"joint_state:JointState,terms:ControlTerm\"/>\n"
                                               "  </component>\n"
                                               "</graph>\n");
  std::string out;
  const int rc = test::run_capture(test::bin_dir() + "/skinwbc_record --graph " + xml +
                                       " --name recorder --domain " + std::to_string(kDomain),
                                   out);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("bad.xml:4: component 'recorder', parameter 'topics'"), std::string::npos) << out;
  EXPECT_NE(out.find("topic 'terms' (got 'ControlTerm'; known types: JointState,"), std::string::npos) << out;
  EXPECT_NE(out.find("ControlTerms, ContactTruth"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir.path() + "/run/joint_state.skrec")) << "files made before the check";
}
