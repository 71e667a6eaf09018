// `skinwbc record` and `skinwbc replay`: the files are those of the
// recording library (components/recorder/recording.h, docs/RECORDING.md),
// the same as the skinwbc_record component writes, so `skinwbc_recording`
// lists and exports them and a replayed recording can be recorded again and
// compared byte for byte.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <thread>

#include "components/runtime/clock.h"
#include "components/recorder/topic_recorder.h"
#include "components/runtime/msg_text.h"
#include "components/runtime/inbox.h"
#include "components/tools/observe.h"

namespace skinwbc::observe {

namespace {

namespace fs = std::filesystem;
namespace dds = eprosima::fastdds::dds;
using runtime::monotonic_ns;

// ---------------------------------------------------------------------------
// record
// ---------------------------------------------------------------------------

using recording::TopicRecorder;
using recording::valid_topic_name;

void print_manifest(const recording::RunManifest& m, const std::string& dir) {
  std::printf("recorded %zu topic(s) -> %s\n", m.topics.size(), dir.c_str());
  std::printf("  %-20s %-18s %10s %21s %8s %10s %8s\n", "topic", "type", "samples", "cycles", "gaps", "duplicates",
              "dropped");
  for (const auto& t : m.topics) {
    char range[48];
    std::snprintf(range, sizeof range, "%llu..%llu", static_cast<unsigned long long>(t.first_cycle),
                  static_cast<unsigned long long>(t.last_cycle));
    std::printf("  %-20s %-18s %10llu %21s %8s %10llu %8llu\n", t.topic.c_str(), t.type.c_str(),
                static_cast<unsigned long long>(t.samples), t.samples ? range : "-",
                t.per_cycle ? std::to_string(t.gaps).c_str() : "-", static_cast<unsigned long long>(t.duplicates),
                static_cast<unsigned long long>(t.dropped));
  }
  std::fflush(stdout);
}

}  // namespace

int run_record(const RecordOptions& o) {
  // Topics, as "name" or "name:Type" (the type is then checked against
  // discovery's).
  std::vector<std::pair<std::string, std::string>> wanted;
  std::set<std::string> seen;
  for (const auto& item : o.topics) {
    if (item.empty()) continue;
    const auto colon = item.find(':');
    std::string name = item.substr(0, colon), type = colon == std::string::npos ? "" : item.substr(colon + 1);
    if (!valid_topic_name(name)) {
      throw UsageError("--topics: '" + item + "': expected topic names of letters, digits, '_', '-', '.' (they name files)");
    }
    if (!type.empty() && recording::find_layout(type) == nullptr) {
      throw UsageError("--topics: '" + item + "': unknown type '" + type + "' (known: " +
                       recording::known_type_names() + ")");
    }
    if (!seen.insert(name).second) throw UsageError("--topics: topic '" + name + "' given twice");
    wanted.emplace_back(name, type);
  }
  if (wanted.empty()) throw UsageError("--topics: expected at least one topic");

  std::error_code ec;
  fs::create_directories(o.dir, ec);
  if (ec || !fs::is_directory(o.dir)) {
    throw UsageError(o.dir + ": cannot create the run directory (" + (ec ? ec.message() : "not a directory") + ")");
  }
  if (!o.overwrite && fs::exists(fs::path(o.dir) / recording::kManifestName)) {
    throw UsageError(o.dir + ": holds a recording already (" + recording::kManifestName +
                     "); give --overwrite to replace it");
  }

  const Target target = resolve_target(o.common.domain, o.common.graph);
  Discovery d("skinwbc record", target.domain);
  auto& stop = stop_flag();
  // One deadline for all topics: --wait is how long discovery may take.
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(o.common.wait_s * 1e9);
  std::vector<std::unique_ptr<TopicRecorder>> recorders;
  for (const auto& [name, type] : wanted) {
    const double left = std::max(0.0, static_cast<double>(deadline - monotonic_ns()) * 1e-9);
    const TopicInfo t = d.wait_for_writer(name, left, stop);
    if (!type.empty() && type != t.type) {
      throw UsageError("--topics: topic '" + name + "' was given as " + type + " but its writers announce " + t.dds_type);
    }
    if (recording::find_layout(t.type) == nullptr) {
      throw UsageError("topic '" + name + "' has type '" + t.dds_type + "', which is not a skinwbc type");
    }
    std::string why;
    const char* profile = t.reader_profile(&why);
    recorders.push_back(recording::make_topic_recorder(d.participant(), name, t.type, profile, o.dir));
    std::printf("topic %s: %s from [%s], QoS %s (%s)\n", name.c_str(), t.type.c_str(),
                [&] {
                  std::string s;
                  for (const auto& p : t.writer_participants()) s += (s.empty() ? "" : ", ") + p;
                  return s;
                }()
                    .c_str(),
                profile, why.c_str());
  }

  recording::RunManifest manifest;
  manifest.graph = target.graph.empty() ? "domain " + std::to_string(target.domain) : target.graph;
  manifest.component = "skinwbc record";
  manifest.started_unix_ns = runtime::realtime_ns();
  auto summarise = [&] {
    manifest.topics.clear();
    for (const auto& r : recorders) manifest.topics.push_back(r->summary());
  };
  summarise();
  recording::write_manifest(o.dir, manifest);  // a killed recorder still leaves the topic list

  // Wait for every reader to match before saying so: a user (or a test)
  // starting the graph's clock on that line must not lose the start.
  for (std::size_t i = 0; i < recorders.size(); ++i) {
    while (recorders[i]->matched() < 1 && !stop.load() && monotonic_ns() < deadline + 2'000'000'000) {
      recorders[i]->drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (recorders[i]->matched() < 1) {
      std::fprintf(stderr, "warning: the reader of '%s' matched no writer (QoS mismatch?)\n", wanted[i].first.c_str());
    }
  }
  std::printf("recording %zu topic(s) from domain %d to %s (%s)\n", recorders.size(), target.domain, o.dir.c_str(),
              o.duration_s > 0 ? ("for " + std::to_string(o.duration_s) + " s").c_str() : "Ctrl-C to stop");
  std::fflush(stdout);

  const std::int64_t start = monotonic_ns();
  const std::int64_t end = o.duration_s > 0 ? start + static_cast<std::int64_t>(o.duration_s * 1e9) : INT64_MAX;
  std::int64_t next_flush = start + 500'000'000;
  while (!stop.load() && monotonic_ns() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    for (auto& r : recorders) r->drain();
    if (monotonic_ns() >= next_flush) {
      for (auto& r : recorders) r->flush();
      next_flush += 500'000'000;
    }
  }
  for (auto& r : recorders) r->finish();
  summarise();
  manifest.stopped_unix_ns = runtime::realtime_ns();
  recording::write_manifest(o.dir, manifest);
  print_manifest(manifest, o.dir);
  return 0;
}

// ---------------------------------------------------------------------------
// replay
// ---------------------------------------------------------------------------

namespace {

class RawWriter {
 public:
  virtual ~RawWriter() = default;
  virtual bool write(const void* sample) = 0;
  virtual int matched() const = 0;
  virtual bool flush(std::chrono::milliseconds timeout) = 0;
};

/// The profile's writer QoS with KEEP_ALL history of kReplayHistory
/// samples and a long max_blocking_time: once that many samples are
/// unacknowledged, write() waits for the slowest matched reader instead of
/// overwriting what it has not yet received (KEEP_LAST would). Per-sample
/// wait_for_acknowledgments() is no substitute: readers acknowledge on the
/// writer's heartbeats, which made it ~1 s a sample.
constexpr int kReplayHistory = 256;
/// At most this many samples of a topic in flight: then wait until every
/// matched reader acknowledged them. Half the readers' history depth
/// (skinwbc_control: 64): a reader receiving faster than it delivers (a
/// burst over shared memory, a lost packet's repair) holds the samples
/// behind a hole in that history, and a KEEP_LAST reader drops what does
/// not fit. Measured without it: --speed 0 lost a quarter of the samples.
constexpr std::uint64_t kAckEvery = 32;

template <typename T>
class TypedWriter final : public RawWriter {
 public:
  TypedWriter(runtime::Participant& p, const std::string& topic, const char* profile) {
    dds::DataWriterQos qos;
    if (p.publisher()->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
      throw runtime::DdsError("no writer profile '" + std::string(profile) + "' in " + runtime::default_profile_path());
    }
    qos.history().kind = dds::KEEP_ALL_HISTORY_QOS;
    qos.resource_limits().max_samples = kReplayHistory;
    qos.resource_limits().max_instances = 1;
    qos.resource_limits().max_samples_per_instance = kReplayHistory;
    qos.resource_limits().allocated_samples = kReplayHistory;
    qos.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(10, 0);
    // Heartbeats often, so the readers' acknowledgments that pace the
    // replay (see kAckEvery) come within milliseconds, not the default 3 s.
    qos.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 2'000'000);
    writer_ = p.publisher()->create_datawriter(p.topic<T>(topic), qos);
    if (writer_ == nullptr) throw runtime::DdsError("cannot create a writer on '" + topic + "' (" + profile + ")");
    publisher_ = p.publisher();
  }
  ~TypedWriter() override { publisher_->delete_datawriter(writer_); }
  // The topic types are plain (recording.h): a sample's bytes are the object.
  bool write(const void* sample) override {
    std::memcpy(static_cast<void*>(sample_.get()), sample, sizeof(T));
    try {
      return writer_->write(sample_.get());
    } catch (const std::exception&) {
      return false;
    }
  }
  int matched() const override {
    dds::PublicationMatchedStatus st;
    writer_->get_publication_matched_status(st);
    return st.current_count;
  }
  bool flush(std::chrono::milliseconds timeout) override {
    return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(static_cast<double>(timeout.count()) / 1e3)) ==
           ReturnCode_t::RETCODE_OK;
  }

 private:
  dds::Publisher* publisher_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  std::unique_ptr<T> sample_ = std::make_unique<T>();
};

struct ReplayTopic {
  std::string name;
  const recording::TypeLayout* layout = nullptr;
  std::vector<unsigned char> bytes;  // count * layout->size
  std::uint64_t count = 0;
  const char* profile = nullptr;
  std::unique_ptr<RawWriter> writer;
  std::uint64_t written = 0, failed = 0, in_flight = 0;
};

}  // namespace

int run_replay(const ReplayOptions& o) {
  const recording::RunManifest m = recording::read_manifest(o.dir);
  std::vector<std::string> names = o.topics;
  if (names.empty()) {
    for (const auto& t : m.topics) names.push_back(t.topic);
  }
  for (const auto& n : names) {
    if (m.topic(n) == nullptr) {
      std::string have;
      for (const auto& t : m.topics) have += (have.empty() ? "" : ", ") + t.topic;
      throw UsageError("--topics: '" + n + "' is not in the recording " + o.dir + " (it has: " + have + ")");
    }
  }
  for (const auto& n : o.exclusive) {
    if (std::find(names.begin(), names.end(), n) == names.end()) {
      throw UsageError("--exclusive: '" + n + "' is not among the replayed topics");
    }
  }
  const Target target = resolve_target(o.common.domain, o.common.graph);

  // Load the samples (a recording of a few minutes of the arm fits in
  // memory many times over; replay's timing must not wait on the disk).
  // Declared before the writers: they go first.
  std::unique_ptr<runtime::Participant> participant;
  std::vector<ReplayTopic> topics(names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    ReplayTopic& t = topics[i];
    t.name = names[i];
    recording::RecordingReader r(recording::topic_file(o.dir, t.name));
    t.layout = &r.layout();
    t.count = r.count();
    t.bytes.resize(static_cast<std::size_t>(t.count) * t.layout->size);
    for (std::uint64_t k = 0; k < t.count; ++k) r.next_raw(t.bytes.data() + k * t.layout->size);
    if (t.layout->field("stamp_ns") == nullptr) {
      throw UsageError(r.path() + ": type " + t.layout->name + " has no stamp_ns: replay cannot time it");
    }
    const bool exclusive = o.exclusive.count(t.name) != 0 || target.exclusive_topics.count(t.name) != 0;
    t.profile = default_profile(t.layout->name, exclusive);
  }

  // Every sample in the order of its stamp (CLOCK_MONOTONIC of its writing),
  // across topics; a stable sort keeps each topic's own order.
  struct Item {
    std::int64_t stamp;
    std::uint32_t topic;
    std::uint64_t index;
  };
  std::vector<Item> items;
  for (std::uint32_t i = 0; i < topics.size(); ++i) {
    const auto& t = topics[i];
    const recording::FieldLayout& f = *t.layout->field("stamp_ns");
    for (std::uint64_t k = 0; k < t.count; ++k) {
      items.push_back({static_cast<std::int64_t>(t.layout->integer(t.bytes.data() + k * t.layout->size, f, 0)), i, k});
    }
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.stamp < b.stamp; });

  participant = std::make_unique<runtime::Participant>("skinwbc replay", target.domain, runtime::default_profile_path());
  for (auto& t : topics) {
    with_type(t.layout->name, [&](auto tag) {
      using T = typename decltype(tag)::type;
      t.writer = std::make_unique<TypedWriter<T>>(*participant, t.name, t.profile);
    });
  }

  // Samples written before a reader matched are lost (volatile topics).
  auto& stop = stop_flag();
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(o.common.wait_s * 1e9);
  auto all_matched = [&] {
    return std::all_of(topics.begin(), topics.end(), [&](const ReplayTopic& t) { return t.writer->matched() >= o.readers; });
  };
  while (!all_matched() && !stop.load() && monotonic_ns() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::size_t with_readers = 0;
  for (const auto& t : topics) {
    const int n = t.writer->matched();
    if (n >= std::max(o.readers, 1)) ++with_readers;
    std::printf("topic %s: %s, %llu samples, QoS %s, %d reader(s) matched\n", t.name.c_str(), t.layout->name.c_str(),
                static_cast<unsigned long long>(t.count), t.profile, n);
    if (n < o.readers) std::fprintf(stderr, "warning: topic '%s' has %d of %d reader(s) after --wait\n", t.name.c_str(), n, o.readers);
  }
  if (stop.load()) return 1;
  if (o.readers > 0 && with_readers == 0) {
    std::fprintf(stderr, "skinwbc replay: no reader of any topic on domain %d within %.1f s (--wait)\n",
                 target.domain, o.common.wait_s);
    return 1;
  }
  std::fflush(stdout);

  const std::int64_t t0 = monotonic_ns();
  const std::int64_t s0 = items.empty() ? 0 : items.front().stamp;
  for (const Item& it : items) {
    if (stop.load()) break;
    ReplayTopic& t = topics[it.topic];
    if (o.speed > 0) {
      const auto due = t0 + static_cast<std::int64_t>(static_cast<double>(it.stamp - s0) / o.speed);
      const auto now = monotonic_ns();
      if (due > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
    }
    if (t.writer->write(t.bytes.data() + it.index * t.layout->size)) ++t.written;
    else ++t.failed;
    if (++t.in_flight >= kAckEvery) {
      t.writer->flush(std::chrono::milliseconds(5000));
      t.in_flight = 0;
    }
    // --speed 0: no pause; the KEEP_ALL history blocks write() while
    // kReplayHistory samples are unacknowledged.
  }
  const double took = static_cast<double>(monotonic_ns() - t0) * 1e-9;
  bool acked = true;
  for (auto& t : topics) acked = t.writer->flush(std::chrono::milliseconds(5000)) && acked;
  const double span = items.empty() ? 0.0 : static_cast<double>(items.back().stamp - s0) * 1e-9;
  std::printf("replayed %zu sample(s) of %zu topic(s) in %.3f s (recorded over %.3f s, speed %g)%s\n", items.size(),
              topics.size(), took, span, o.speed, stop.load() ? ", interrupted" : "");
  std::uint64_t failed = 0;
  for (const auto& t : topics) {
    std::printf("  %-20s %10llu written %6llu failed\n", t.name.c_str(), static_cast<unsigned long long>(t.written),
                static_cast<unsigned long long>(t.failed));
    failed += t.failed;
  }
  if (!acked) std::fprintf(stderr, "warning: not every reader acknowledged every sample within 5 s\n");
  std::fflush(stdout);
  return failed == 0 && !stop.load() ? 0 : 1;
}

}  // namespace skinwbc::observe
