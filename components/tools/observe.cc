// `skinwbc topics | echo | hz | record | replay`: the command-line wiring
// (CLI11) and the bodies of topics, echo and hz. record and replay are in
// observe_record.cc. docs/CLI.md, "Observe", is the user's guide.
#include "components/tools/observe.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <thread>

#include "components/cli/commands.h"
#include "components/runtime/clock.h"
#include "components/runtime/inbox.h"

namespace skinwbc::observe {

namespace dds = eprosima::fastdds::dds;

namespace {

using SteadyClock = std::chrono::steady_clock;

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

std::string seconds_text(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", s);
  return b;
}

// What a command prints before its first sample: the topic's type from
// discovery, its writers and the QoS the reader takes (and why).
const char* describe_topic(const TopicInfo& t, const Target& target) {
  std::string why;
  const char* profile = t.reader_profile(&why);
  const bool graph_says_exclusive = target.exclusive_topics.count(t.name) != 0;
  std::printf("topic %s: type %s (%s), %zu writer(s) [%s], %zu reader(s); reader QoS %s (%s)\n",
              t.name.c_str(), t.type.c_str(), t.dds_type.c_str(), t.writers.size(),
              join(t.writer_participants()).c_str(), t.readers.size(), profile, why.c_str());
  if (!target.graph.empty() && graph_says_exclusive != (profile == runtime::qos::kControlExclusive)) {
    std::fprintf(stderr,
                 "warning: %s says topic '%s' is %sa swappable slot's output, but its writers are %s; "
                 "following the writers\n",
                 target.graph.c_str(), t.name.c_str(), graph_says_exclusive ? "" : "not ",
                 profile == runtime::qos::kControlExclusive ? "EXCLUSIVE" : "SHARED");
  }
  std::fflush(stdout);
  return profile;
}

void require_known_type(const TopicInfo& t) {
  if (recording::find_layout(t.type) == nullptr) {
    throw UsageError("topic '" + t.name + "' has type '" + t.dds_type +
                     "', which is not a skinwbc type (known: " + recording::known_type_names() + ")");
  }
}

}  // namespace

// ---------------------------------------------------------------------------
// topics
// ---------------------------------------------------------------------------

int run_topics(const CommonOptions& o) {
  const Target target = resolve_target(o.domain, o.graph);
  Discovery d("skinwbc topics", target.domain);
  auto& stop = stop_flag();
  const auto until = SteadyClock::now() + std::chrono::duration<double>(o.wait_s);
  while (!stop.load() && SteadyClock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto topics = d.topics();
  if (topics.empty()) {
    std::fprintf(stderr, "skinwbc topics: no topic seen on domain %d (%s) within %s s (--wait); is the graph running?\n",
                 target.domain, target.origin.c_str(), seconds_text(o.wait_s).c_str());
    return 1;
  }
  std::size_t wtopic = 5, wtype = 4;
  for (const auto& [name, t] : topics) {
    wtopic = std::max(wtopic, name.size());
    wtype = std::max(wtype, t.type.size());
  }
  std::printf("domain %d (%s): %zu topic(s)\n", target.domain, target.origin.c_str(), topics.size());
  std::printf("%-*s  %-*s  %7s  %7s  %-9s  %s\n", static_cast<int>(wtopic), "topic", static_cast<int>(wtype),
              "type", "writers", "readers", "ownership", "participants (writers -> readers)");
  for (const auto& [name, t] : topics) {
    bool exclusive = false;
    for (const auto& [g, w] : t.writers) exclusive = exclusive || w.exclusive;
    std::printf("%-*s  %-*s  %7zu  %7zu  %-9s  %s -> %s\n", static_cast<int>(wtopic), name.c_str(),
                static_cast<int>(wtype), t.type.c_str(), t.writers.size(), t.readers.size(),
                t.writers.empty() ? "-" : exclusive ? "exclusive" : "shared",
                t.writers.empty() ? "-" : join(t.writer_participants()).c_str(),
                t.readers.empty() ? "-" : join(t.reader_participants()).c_str());
  }
  return 0;
}

// ---------------------------------------------------------------------------
// echo
// ---------------------------------------------------------------------------

namespace {
template <typename T>
int echo_typed(Discovery& d, const TopicInfo& t, const char* profile, long count) {
  const auto& layout = recording::layout_of<T>();
  runtime::Reader<T> reader(d.participant(), t.name, profile);
  dds::WaitSet ws;
  ws.attach_condition(reader.data_condition());
  auto sample = std::make_unique<T>();
  auto& stop = stop_flag();
  long printed = 0;
  while (!stop.load() && (count <= 0 || printed < count)) {
    dds::ConditionSeq active;
    ws.wait(active, eprosima::fastrtps::Duration_t(0, 100'000'000));
    while ((count <= 0 || printed < count) && reader.take(*sample)) {
      ++printed;
      std::printf("--- %s #%ld (%s)\n%s", t.name.c_str(), printed, layout.name.c_str(),
                  format_sample(layout, sample.get()).c_str());
    }
    std::fflush(stdout);
  }
  ws.detach_condition(reader.data_condition());
  return 0;
}
}  // namespace

int run_echo(const CommonOptions& o, const std::string& topic, long count) {
  const Target target = resolve_target(o.domain, o.graph);
  Discovery d("skinwbc echo", target.domain);
  const TopicInfo t = d.wait_for_writer(topic, o.wait_s, stop_flag());
  require_known_type(t);
  const char* profile = describe_topic(t, target);
  int rc = 0;
  with_type(t.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    rc = echo_typed<T>(d, t, profile, count);
  });
  return rc;
}

// ---------------------------------------------------------------------------
// hz
// ---------------------------------------------------------------------------

namespace {

/// Arrival times over a sliding window and the statistics of their
/// intervals. Arrival is when Fast DDS's receive thread handed the sample
/// over (runtime::Inbox), not when this loop got to it.
/// Interval statistics of arrival times, accumulated one arrival at a time
/// (the total over a run of any length keeps nothing but these sums).
class Intervals {
 public:
  struct Stats {
    std::size_t n = 0;
    double span_s = 0, rate_hz = 0, mean_s = 0, min_s = 0, max_s = 0, std_s = 0;
  };
  void add(std::int64_t t_ns) {
    if (n_ > 0) {
      const double dt = static_cast<double>(t_ns - prev_) * 1e-9;
      sum_ += dt;
      sum2_ += dt * dt;
      min_ = std::min(min_, dt);
      max_ = std::max(max_, dt);
    }
    prev_ = t_ns;
    ++n_;
  }
  std::size_t count() const { return n_; }
  Stats stats() const {
    Stats s;
    s.n = n_;
    if (n_ < 2) return s;
    const double k = static_cast<double>(n_ - 1);
    s.span_s = sum_;
    s.mean_s = sum_ / k;
    s.rate_hz = sum_ > 0 ? k / sum_ : 0.0;
    s.min_s = min_;
    s.max_s = max_;
    s.std_s = std::sqrt(std::max(0.0, sum2_ / k - s.mean_s * s.mean_s));
    return s;
  }

 private:
  std::size_t n_ = 0;
  std::int64_t prev_ = 0;
  double sum_ = 0, sum2_ = 0, min_ = 1e300, max_ = 0;
};

/// The arrivals of the last `window` seconds.
class RateWindow {
 public:
  explicit RateWindow(double window_s) : window_ns_(static_cast<std::int64_t>(window_s * 1e9)) {}
  void add(std::int64_t t_ns) {
    arrivals_.push_back(t_ns);
    while (arrivals_.size() > 2 && arrivals_.back() - arrivals_.front() > window_ns_) arrivals_.pop_front();
  }
  Intervals::Stats stats() const {
    Intervals in;
    for (std::int64_t t : arrivals_) in.add(t);
    return in.stats();
  }

 private:
  std::int64_t window_ns_;
  std::deque<std::int64_t> arrivals_;
};

void print_stats(const char* what, const std::string& topic, const Intervals::Stats& s,
                 const recording::CycleTracker& cycles) {
  std::printf(
      "%s %s: rate %.1f Hz over %zu msgs in %.4f s; interval mean %.4f ms min %.4f ms max %.4f ms "
      "std dev %.4f ms; cycles %llu..%llu, cycle gaps %llu, re-sent %llu\n",
      what, topic.c_str(), s.rate_hz, s.n, s.span_s, s.mean_s * 1e3, s.min_s * 1e3, s.max_s * 1e3, s.std_s * 1e3,
      static_cast<unsigned long long>(cycles.first_cycle()), static_cast<unsigned long long>(cycles.last_cycle()),
      static_cast<unsigned long long>(cycles.gaps()), static_cast<unsigned long long>(cycles.duplicates()));
  std::fflush(stdout);
}

template <typename T>
int hz_typed(Discovery& d, const TopicInfo& t, const char* profile, double window_s, long count,
             double duration_s) {
  // 1024 queued samples: 0.1 s at 10 kHz between two passes of this loop.
  auto inbox = std::make_unique<runtime::Inbox<T, 1024>>(d.participant(), t.name, profile);
  const auto& layout = recording::layout_of<T>();
  RateWindow window(window_s);
  Intervals total;  // every arrival, for the final summary
  recording::CycleTracker cycles;
  auto sample = std::make_unique<T>();
  auto& stop = stop_flag();
  const std::int64_t start = runtime::monotonic_ns();
  const std::int64_t end = duration_s > 0 ? start + static_cast<std::int64_t>(duration_s * 1e9) : INT64_MAX;
  std::int64_t next_report = start + 1'000'000'000;
  while (!stop.load() && (count <= 0 || static_cast<long>(total.count()) < count)) {
    const std::int64_t now = runtime::monotonic_ns();
    if (now >= end) break;
    inbox->wait_until(std::min({now + 100'000'000, next_report, end}));
    std::int64_t arrival = 0;
    while ((count <= 0 || static_cast<long>(total.count()) < count) && inbox->take(*sample, arrival)) {
      total.add(arrival);
      window.add(arrival);
      cycles.observe(layout.source(sample.get()), layout.cycle(sample.get()));
    }
    if (runtime::monotonic_ns() >= next_report) {
      print_stats("window", t.name, window.stats(), cycles);
      next_report += 1'000'000'000;
    }
  }
  const std::uint64_t dropped = inbox->dropped();
  print_stats("total", t.name, total.stats(), cycles);
  if (dropped > 0) std::printf("warning: %llu samples dropped by this tool's own queue\n",
                               static_cast<unsigned long long>(dropped));
  if (total.count() < 2) {
    std::fprintf(stderr, "skinwbc hz: %zu message(s) on '%s': no rate\n", total.count(), t.name.c_str());
    return 1;
  }
  return 0;
}
}  // namespace

int run_hz(const CommonOptions& o, const std::string& topic, double window_s, long count, double duration_s) {
  const Target target = resolve_target(o.domain, o.graph);
  Discovery d("skinwbc hz", target.domain);
  const TopicInfo t = d.wait_for_writer(topic, o.wait_s, stop_flag());
  require_known_type(t);
  const char* profile = describe_topic(t, target);
  int rc = 0;
  with_type(t.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    rc = hz_typed<T>(d, t, profile, window_s, count, duration_s);
  });
  return rc;
}

}  // namespace skinwbc::observe

// ---------------------------------------------------------------------------
// The command line
// ---------------------------------------------------------------------------

namespace skinwbc::cli {

namespace {

using namespace skinwbc::observe;

void add_common(CLI::App* sub, CommonOptions& o, double default_wait) {
  o.wait_s = default_wait;
  sub->add_option("--domain", o.domain, "DDS domain id (else --graph's, else $SKINWBC_DOMAIN)")
      ->check(CLI::Range(0, 232));
  sub->add_option("--graph", o.graph, "graph file: its domain, and which topics are slot outputs")
      ->check(CLI::ExistingFile);
  sub->add_option("--wait", o.wait_s, "s to wait for discovery to show the topic(s)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
}

// Runs a subcommand body: its exit code into rc, a message for errors.
template <typename F>
void guarded(const char* name, int& rc, F&& body) {
  install_stop_signals();
  try {
    rc = body();
  } catch (const UsageError& e) {
    std::fprintf(stderr, "skinwbc %s: %s\n", name, e.what());
    rc = 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc %s: %s\n", name, e.what());
    rc = 1;
  }
  std::fflush(stdout);
}

}  // namespace

void add_observe_commands(CLI::App& app, int& rc) {
  // -- topics ----------------------------------------------------------------
  {
    auto o = std::make_shared<CommonOptions>();
    auto* sub = app.add_subcommand(
        "topics",
        "List the topics on a DDS domain as discovery shows them: topic, type, how many writers and\n"
        "readers, their ownership, and the participants (components) writing and reading each.");
    add_common(sub, *o, 2.0);
    sub->footer(
        "Examples:\n"
        "  skinwbc topics --graph deploy/arm_pd.xml      the topics of the running arm graph\n"
        "  SKINWBC_DOMAIN=17 skinwbc topics --wait 5     wait longer for slow discovery\n"
        "Exit: 0 with the table, 1 if no topic was seen within --wait, 2 bad arguments.");
    sub->callback([o, &rc] { guarded("topics", rc, [&] { return run_topics(*o); }); });
  }
  // -- echo ------------------------------------------------------------------
  {
    auto o = std::make_shared<CommonOptions>();
    auto topic = std::make_shared<std::string>();
    auto count = std::make_shared<long>(0);
    auto* sub = app.add_subcommand(
        "echo",
        "Print a topic's samples field by field (cycle and sim_time first, arrays cut to their used\n"
        "length such as n_joints). The type comes from discovery; the reader's QoS follows the writers'.");
    sub->add_option("TOPIC", *topic, "topic name, e.g. joint_state")->required();
    sub->add_option("--count,-n", *count, "stop after this many samples (0: until Ctrl-C)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    add_common(sub, *o, 5.0);
    sub->footer(
        "Examples:\n"
        "  skinwbc echo joint_state --count 3 --domain 17\n"
        "  skinwbc echo status --graph deploy/arm_pd.xml     each component's latest status, then updates\n"
        "Exit: 0, 2 if no writer of TOPIC was seen within --wait (the topics seen are listed).");
    sub->callback([o, topic, count, &rc] { guarded("echo", rc, [&] { return run_echo(*o, *topic, *count); }); });
  }
  // -- hz --------------------------------------------------------------------
  {
    auto o = std::make_shared<CommonOptions>();
    auto topic = std::make_shared<std::string>();
    auto window = std::make_shared<double>(1.0);
    auto count = std::make_shared<long>(0);
    auto duration = std::make_shared<double>(0.0);
    auto* sub = app.add_subcommand(
        "hz",
        "Measure a topic's message rate: every second the rate, mean/min/max interval and its\n"
        "standard deviation over a sliding window, and the gaps seen in the cycle index (cycles that\n"
        "never arrived) and re-sent cycles; at the end the same over every message received.");
    sub->add_option("TOPIC", *topic, "topic name, e.g. torque_command")->required();
    sub->add_option("--window", *window, "s, the sliding window of the periodic lines")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    sub->add_option("--count,-n", *count, "stop after this many messages (0: no limit)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--duration", *duration, "s, stop after this long (0: until Ctrl-C or --count)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    add_common(sub, *o, 5.0);
    sub->footer(
        "Examples:\n"
        "  skinwbc hz joint_state --domain 17                 until Ctrl-C, a line per second\n"
        "  skinwbc hz torque_command --count 1000 --graph deploy/arm_pd.xml\n"
        "Output: 'window ...' lines each second, then 'total TOPIC: rate R Hz over N msgs in T s; ...'.\n"
        "Exit: 0, 1 if fewer than 2 messages came, 2 bad arguments or TOPIC not seen within --wait.");
    sub->callback([o, topic, window, count, duration, &rc] {
      guarded("hz", rc, [&] { return run_hz(*o, *topic, *window, *count, *duration); });
    });
  }
  // -- record ----------------------------------------------------------------
  {
    auto o = std::make_shared<RecordOptions>();
    auto* sub = app.add_subcommand(
        "record",
        "Record topics into DIR: one <topic>.skrec file per topic and run.txt (docs/RECORDING.md),\n"
        "the same files as the skinwbc_record component writes. Types and QoS come from discovery;\n"
        "re-sent cycles are skipped and lost cycles counted. Stops at --duration or Ctrl-C/SIGTERM,\n"
        "closing every file.");
    sub->add_option("DIR", o->dir, "run directory (created if missing)")->required();
    sub->add_option("--topics,-t", o->topics, "comma list of topics (topic or topic:Type)")
        ->required()
        ->delimiter(',');
    sub->add_option("--duration", o->duration_s, "s to record once every reader matched (0: until Ctrl-C)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    sub->add_flag("--overwrite", o->overwrite, "replace a recording already in DIR");
    add_common(sub, o->common, 10.0);
    sub->footer(
        "Examples:\n"
        "  skinwbc record /tmp/run1 --topics joint_state,torque_command --duration 5 --domain 17\n"
        "  skinwbc_recording info /tmp/run1             list it (skinwbc_recording csv exports a topic)\n"
        "Output: 'recording N topic(s) ...' once the readers matched, a table of samples, cycles,\n"
        "gaps at the end. Exit: 0, 2 bad arguments or a topic not seen within --wait.");
    sub->callback([o, &rc] { guarded("record", rc, [&] { return run_record(*o); }); });
  }
  // -- replay ----------------------------------------------------------------
  {
    auto o = std::make_shared<ReplayOptions>();
    auto exclusive = std::make_shared<std::vector<std::string>>();
    auto* sub = app.add_subcommand(
        "replay",
        "Publish a recording's samples again, unchanged (cycle, stamps and all), on a domain: after\n"
        "waiting for a matching reader on every topic, in the recorded order and timing (the\n"
        "samples' stamp_ns differences divided by --speed; --speed 0: as fast as the slowest\n"
        "matched reader takes them, never overwriting a sample it has not received). Topics use the QoS of their type (control, status, events), and\n"
        "EXCLUSIVE ownership for --exclusive topics and the slot outputs of --graph.");
    sub->add_option("DIR", o->dir, "run directory written by record")->required()->check(CLI::ExistingDirectory);
    sub->add_option("--speed", o->speed, "time scale (2: twice as fast; 0: as fast as the readers take them)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--topics,-t", o->topics, "comma list of the recorded topics to replay (default: all)")
        ->delimiter(',');
    sub->add_option("--exclusive", *exclusive, "comma list of topics to write with EXCLUSIVE ownership")
        ->delimiter(',');
    sub->add_option("--readers", o->readers, "matched readers to wait for on each topic")
        ->capture_default_str()
        ->check(CLI::Range(0, 64));
    add_common(sub, o->common, 10.0);
    sub->footer(
        "Examples:\n"
        "  skinwbc replay /tmp/run1 --domain 30                      at the recorded pace\n"
        "  skinwbc replay /tmp/run1 --speed 0 --topics joint_state --domain 30\n"
        "Exit: 0, 1 if no topic found a reader within --wait, 2 bad arguments.");
    sub->callback([o, exclusive, &rc] {
      o->exclusive = std::set<std::string>(exclusive->begin(), exclusive->end());
      guarded("replay", rc, [&] { return run_replay(*o); });
    });
  }
}

}  // namespace skinwbc::cli
