#pragma once
/// @file
/// The observing half of the `skinwbc` command line (docs/CLI.md,
/// "Observe"): `topics`, `echo`, `hz`, `record`, `replay`. They join a
/// running graph's DDS domain as one more participant and learn what is
/// there from DDS discovery alone — topic and type names, writers and
/// readers and their participants, and each writer's QoS — so they need no
/// graph file and never mismatch a writer's QoS: a reader takes the profile
/// the writer's discovered QoS calls for (EXCLUSIVE ownership ->
/// skinwbc_control_exclusive, TRANSIENT_LOCAL -> skinwbc_status or
/// skinwbc_events, else skinwbc_control).
///
/// Samples are handled through the field tables of components/recorder
/// (recording::TypeLayout): one printer, recorder and replayer serve every
/// IDL type, and a type added to the IDL and to the recording library is
/// observable with no change here.
///
/// Everything here runs in a command-line process, never in a control
/// loop: allocation and blocking are fine.

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include "components/recorder/recording.h"
#include "components/runtime/dds.h"

namespace skinwbc::observe {

/// A bad argument or a state of the domain that makes the command
/// impossible (no domain given, a topic never seen): exit code 2, message
/// on stderr.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------
// Where to look
// ---------------------------------------------------------------------------

/// What --domain / --graph chose. `graph` is the graph file's path (empty
/// without --graph); `exclusive_topics` the outputs of its swappable
/// components (ComponentSpec::slot), which carry EXCLUSIVE ownership.
struct Target {
  int domain = -1;
  std::string origin;  ///< "--domain", the graph file, or "$SKINWBC_DOMAIN"
  std::string graph;
  std::set<std::string> exclusive_topics;
};

/// --domain N (>= 0) wins, then --graph FILE's domain, then
/// $SKINWBC_DOMAIN; none of them is a UsageError saying so. A graph file
/// that does not parse is a UsageError carrying its file:line message.
Target resolve_target(int domain_option, const std::string& graph_option);

/// The profile of deploy/fastdds_profile.xml a topic of `type` uses when
/// discovery cannot tell (replay, a topic without writers): status-like
/// reports skinwbc_status, graph events and orders skinwbc_events,
/// everything else skinwbc_control, or skinwbc_control_exclusive if
/// `exclusive`.
const char* default_profile(const std::string& type, bool exclusive);

// ---------------------------------------------------------------------------
// Discovery
// ---------------------------------------------------------------------------

/// One remote writer or reader as discovery announced it.
struct Endpoint {
  std::string participant;  ///< the participant's name (the component's)
  bool exclusive = false;   ///< EXCLUSIVE ownership
  bool transient_local = false;
};

struct TopicInfo {
  std::string name;
  std::string type;       ///< the IDL struct name, e.g. "JointState"
  std::string dds_type;   ///< as announced, e.g. "skinwbc::msg::JointState"
  std::map<std::string, Endpoint> writers, readers;  ///< by GUID

  /// The reader profile that matches every writer seen (and the type's
  /// default without writers); `why` says which writer QoS decided it.
  const char* reader_profile(std::string* why = nullptr) const;
  /// Sorted, unique participant names of the writers (or readers).
  std::vector<std::string> writer_participants() const;
  std::vector<std::string> reader_participants() const;
};

/// A participant on `domain` that keeps a table of everything discovery
/// reports (DomainParticipantListener::on_publisher_discovery /
/// on_subscriber_discovery / on_participant_discovery). The listener is
/// installed before the participant is enabled, so no announcement is
/// missed. Its own endpoints (the readers and writers the command creates)
/// are not listed.
class Discovery : private eprosima::fastdds::dds::DomainParticipantListener {
 public:
  Discovery(const std::string& name, int domain);
  ~Discovery() override;
  Discovery(const Discovery&) = delete;
  Discovery& operator=(const Discovery&) = delete;

  runtime::Participant& participant() { return *participant_; }
  int domain() const { return participant_->domain(); }

  /// A copy of the table, by topic name.
  std::map<std::string, TopicInfo> topics() const;
  /// Wait up to `wait_s` for a writer of `topic`; UsageError naming the
  /// topics seen otherwise. `stop` ends the wait early (SIGINT).
  TopicInfo wait_for_writer(const std::string& topic, double wait_s, const std::atomic<bool>& stop) const;

 private:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant*,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;
  std::string participant_name(const std::string& guid_prefix) const;  // mu_ held

  mutable std::mutex mu_;
  std::string own_prefix_;
  std::map<std::string, std::string> participants_;  // GUID prefix -> name
  std::map<std::string, TopicInfo> topics_;
  std::unique_ptr<runtime::Participant> participant_;
};

// ---------------------------------------------------------------------------
// Samples
// ---------------------------------------------------------------------------

/// One sample as text, field by field in the layout's order with `cycle`
/// and `sim_time` first; arrays cut to their count field (n_joints,
/// n_taxels, ...), octet strings as text.
std::string format_sample(const recording::TypeLayout& layout, const void* sample);

/// Calls f(TypeTag<T>{}) for the generated type whose layout is called
/// `type`; false if there is none.
template <typename F>
bool with_type(const std::string& type, F&& f) {
  bool found = false;
  recording::for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    if (!found && recording::layout_of<T>().name == type) {
      found = true;
      f(tag);
    }
  });
  return found;
}

/// Set by SIGINT/SIGTERM once install_stop_signals() ran.
std::atomic<bool>& stop_flag();
void install_stop_signals();

// ---------------------------------------------------------------------------
// The subcommands' bodies (observe.cc, observe_record.cc); each returns the
// exit code and throws UsageError for bad input.
// ---------------------------------------------------------------------------

struct CommonOptions {
  int domain = -1;
  std::string graph;
  double wait_s = 5.0;  ///< how long discovery may take to show a topic
};

int run_topics(const CommonOptions& o);
int run_echo(const CommonOptions& o, const std::string& topic, long count);
int run_hz(const CommonOptions& o, const std::string& topic, double window_s, long count, double duration_s);

struct RecordOptions {
  CommonOptions common;
  std::string dir;
  std::vector<std::string> topics;
  double duration_s = 0.0;  ///< 0: until SIGINT/SIGTERM
  bool overwrite = false;
};
int run_record(const RecordOptions& o);

struct ReplayOptions {
  CommonOptions common;
  std::string dir;
  std::vector<std::string> topics;  ///< empty: all in the recording
  double speed = 1.0;               ///< 0: as fast as the readers take them
  std::set<std::string> exclusive;  ///< --exclusive: topics written with EXCLUSIVE ownership
  int readers = 1;                  ///< matched readers to wait for, per topic
};
int run_replay(const ReplayOptions& o);

}  // namespace skinwbc::observe
