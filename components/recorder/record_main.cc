/// skinwbc_record: records topics of a running graph to files.
///
/// Reads:  every topic listed in `topics` (any topic type of idl/skinwbc.idl)
/// Writes: files only — `<out>/<topic>.skrec` per topic and `<out>/run.txt`
///         (docs/RECORDING.md)
///
/// Parameters:
///   out            run directory, created (with parents) if missing
///   topics         comma list of topic:Type, e.g.
///                  "joint_state:JointState,control_terms:ControlTerms";
///                  each must be one of the component's <input>s in the
///                  graph (docs/GRAPHS.md). Default: all of its <input>s
///   overwrite      replace a recording already in `out`            (false)
///   poll_period    s, how often the writer thread empties the queues (0.01)
///   flush_period   s, how often samples are written through to the files,
///                  i.e. what a SIGKILL can lose at most               (0.5)
///
/// Each topic is read through a runtime::Inbox (Fast DDS's
/// receive thread copies the sample into a preallocated ring and returns),
/// so file I/O never runs in a DDS callback and a slow disk never holds up a
/// writer in the graph; this component's own thread empties the rings into
/// the files. Per topic and source (expert_id,
/// patch_id, sensor_id), cycle indices are tracked: a re-sent sample (same
/// cycle as the previous one, e.g. the sim's lock-step re-send) is skipped
/// and counted; cycles that never came are counted as gaps (samples lost),
/// also reported as missed cycles on the status topic. Periodic reports
/// (ComponentStatus, TrackingReport) are recorded as they come. Counts are
/// printed at exit and written to run.txt.
///
/// Status: `cycle` is the newest cycle written, `cycles` counts the polls
/// that wrote samples, `missed` the gaps.
///
/// The recorder requires no peer: it is active as soon as its readers exist
/// and never holds up the graph. A topic matched late misses what was
/// written before (the control topics are volatile): start it with the
/// graph, or have the sim wait for it (its expect_readers). SIGINT/SIGTERM
/// drain the queues, close every file (final sample count in the header)
/// and rewrite run.txt.
#include <array>
#include <atomic>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "components/recorder/recording.h"
#include "components/recorder/topic_recorder.h"
#include "components/runtime/msg_text.h"
#include "components/runtime/clock.h"
#include "components/runtime/inbox.h"
#include "components/runtime/node.h"

using namespace skinwbc;
using runtime::monotonic_ns;

namespace {

using recording::TopicRecorder;
using recording::valid_topic_name;

struct TopicSpec {
  std::string topic, type;
};

std::vector<TopicSpec> parse_topics(runtime::ParamSet& p, const std::string& list) {
  std::vector<TopicSpec> out;
  std::set<std::string> seen;
  std::size_t start = 0;
  while (start <= list.size()) {
    auto end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    std::string item = list.substr(start, end - start);
    item.erase(0, item.find_first_not_of(" \t\n"));
    item.erase(item.find_last_not_of(" \t\n") + 1);
    start = end + 1;
    if (item.empty()) continue;
    const auto colon = item.find(':');
    if (colon == std::string::npos) {
      p.reject("topics", "a comma list of topic:Type (entry '" + item + "' has no ':Type')");
    }
    TopicSpec s{item.substr(0, colon), item.substr(colon + 1)};
    if (!valid_topic_name(s.topic)) {
      p.reject("topics", "topic names of letters, digits, '_', '-', '.' (they name files; entry '" +
                             item + "')");
    }
    if (recording::find_layout(s.type) == nullptr) {
      p.reject("topics", "a known type for topic '" + s.topic + "' (got '" + s.type +
                             "'; known types: " + recording::known_type_names() + ")");
    }
    if (!seen.insert(s.topic).second) p.reject("topics", "each topic once (topic '" + s.topic + "' twice)");
    out.push_back(s);
  }
  if (out.empty()) p.reject("topics", "at least one topic:Type");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "record", [](runtime::Node& node) {
    auto& p = node.params();
    const std::string dir = p.get_string("out", "");
    if (dir.empty()) p.reject("out", "a run directory (created if missing)");
    // Default: every topic the graph declares as this component's <input>
    // (the wiring refuses a reader of anything else; graph_edit.h's
    // add_recorder declares them).
    std::string declared;
    for (const auto& in : node.spec().inputs) {
      declared += (declared.empty() ? "" : ",") + in.topic + ":" + in.type;
    }
    const auto topics = parse_topics(p, p.get_string("topics", declared));
    const bool overwrite = p.get_bool("overwrite", false);
    const double poll_s = p.get_double("poll_period", 0.01, 1e-4, 1.0);
    const double flush_s = p.get_double("flush_period", 0.5, 1e-3, 3600.0);
    p.finish();

    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) {
      p.reject("out", "a directory this process can create or write (" +
                          (ec ? ec.message() : std::string("not a directory")) + ")");
    }
    if (!overwrite && fs::exists(fs::path(dir) / recording::kManifestName)) {
      p.reject("out", "a directory without a recording in it (it has " +
                          std::string(recording::kManifestName) + "; set overwrite=true to replace it)");
    }

    std::vector<std::unique_ptr<TopicRecorder>> recorders;
    for (const auto& s : topics)
      recorders.push_back(recording::make_topic_recorder(node.participant(), s.topic, s.type, nullptr, dir));

    recording::RunManifest manifest;
    manifest.graph = node.graph().name;
    manifest.component = node.name();
    manifest.started_unix_ns = runtime::realtime_ns();
    auto summarise = [&] {
      manifest.topics.clear();
      for (const auto& r : recorders) manifest.topics.push_back(r->summary());
    };
    summarise();
    recording::write_manifest(dir, manifest);  // a killed recorder still leaves the topic list

    // No peers to wait for: a recorder must never hold up the graph.
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    const auto poll = std::chrono::microseconds(static_cast<std::int64_t>(poll_s * 1e6));
    const auto flush_ns = static_cast<std::int64_t>(flush_s * 1e9);
    std::int64_t next_flush = monotonic_ns() + flush_ns;
    std::uint64_t gaps_reported = 0;
    while (node.ok()) {
      std::this_thread::sleep_for(poll);
      const auto t0 = monotonic_ns();
      std::size_t n = 0;
      std::uint64_t cycle = 0;
      double sim_time = 0.0;
      for (auto& r : recorders) n += r->drain(&cycle, &sim_time);
      std::uint64_t gaps = 0;
      for (auto& r : recorders) gaps += r->gaps();
      if (gaps > gaps_reported) {
        node.count_missed(gaps - gaps_reported);
        gaps_reported = gaps;
      }
      const auto t1 = monotonic_ns();
      if (t1 >= next_flush) {
        for (auto& r : recorders) r->flush();
        next_flush = t1 + flush_ns;
      }
      if (n > 0) node.cycle_done(cycle, sim_time, t1 - t0);
      node.tick();
    }

    for (auto& r : recorders) r->finish();
    summarise();
    manifest.stopped_unix_ns = runtime::realtime_ns();
    recording::write_manifest(dir, manifest);

    std::printf("record '%s': %zu topic(s) -> %s\n", node.name().c_str(), recorders.size(), dir.c_str());
    std::printf("  %-20s %-18s %10s %21s %8s %10s %8s\n", "topic", "type", "samples", "cycles", "gaps",
                "duplicates", "dropped");
    for (const auto& t : manifest.topics) {
      char range[48];
      std::snprintf(range, sizeof range, "%llu..%llu", static_cast<unsigned long long>(t.first_cycle),
                    static_cast<unsigned long long>(t.last_cycle));
      std::printf("  %-20s %-18s %10llu %21s %8s %10llu %8llu\n", t.topic.c_str(), t.type.c_str(),
                  static_cast<unsigned long long>(t.samples), t.samples ? range : "-",
                  t.per_cycle ? std::to_string(t.gaps).c_str() : "-",
                  static_cast<unsigned long long>(t.duplicates),
                  static_cast<unsigned long long>(t.dropped));
    }
    std::fflush(stdout);
  });
}
