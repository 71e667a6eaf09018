#pragma once
/// @file
/// The DDS layer every skinwbc process shares: one participant made from the
/// shipped XML profile, typed readers and writers whose QoS come from named
/// profiles in that file, and waiting for matches instead of sleeping.
///
/// Reads and writes copy into caller-owned samples and never allocate, so
/// they are fit for the control loop.

#include <sys/types.h>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/runtime/types.h"

namespace skinwbc::runtime {

namespace dds = eprosima::fastdds::dds;

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The shipped profile: $SKINWBC_DDS_PROFILE if set, else the one in the
/// source tree's deploy/ folder this build was configured from.
std::string default_profile_path();
/// The participant profile of that file to use: "skinwbc_participant" (UDP
/// on 127.0.0.1 only, the default), or with SKINWBC_DDS_TRANSPORT=shm
/// "skinwbc_participant_shm" (shared memory beside the same UDP). UDP is the
/// default because it is kill-safe: over Fast DDS 2.9.1's shared memory a
/// SIGKILLed peer can leave a port's interprocess mutex locked, and every
/// write to that port then blocks 1 s (docs/SUPERVISION.md). DdsError on
/// another value.
std::string participant_profile_name();

enum class PortDirection { kRead, kWrite };

/// What an endpoint is created with once the graph had its say.
struct EndpointChoice {
  std::string profile;  // the QoS profile to use
  int strength = -1;    // writers: ownership strength to set; < 0: the profile's
};

/// Decides, for every reader and writer a participant creates, the QoS it
/// gets and whether it may exist at all: a component may only read and
/// write what its graph declares (runtime::wiring_for in node.h). Called
/// with the topic, its type name (MsgTraits<T>::kName), the direction and
/// the profile the code asked for; throws ConfigError to refuse.
using WiringPolicy = std::function<EndpointChoice(const std::string& topic, const char* type,
                                                  PortDirection dir, const char* profile)>;

/// The policy of participants that have none of their own (the launcher's,
/// a test's, an experiment's): set from the graph they run so that their
/// readers of a slot's exclusive topics match (runtime::use_graph_qos).
/// Empty: every endpoint gets the profile it asked for.
void set_process_wiring(WiringPolicy policy);

struct GraphSpec;
/// Let every participant of this process without a policy of its own use
/// `graph`'s QoS choices: set_process_wiring(wiring_for(graph, nullptr))
/// (node.h). What the launcher does for the graph it runs.
void use_graph_qos(const GraphSpec& graph);

class Participant {
 public:
  /// Loads `profile_path` (once per process) and creates a participant on
  /// `domain` from its participant profile participant_profile_name()
  /// names, named `name`.
  /// `listener`, if given, is installed at creation (no status mask: its
  /// participant-discovery callback only), so it hears every discovery; one
  /// set afterwards misses the peers found in between. It must outlive the
  /// participant, or be removed before it goes.
  Participant(const std::string& name, int domain, const std::string& profile_path,
              dds::DomainParticipantListener* listener = nullptr);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  const std::string& name() const { return name_; }
  int domain() const { return domain_; }

  /// Install the wiring policy every later reader and writer goes through.
  void set_wiring(WiringPolicy policy) { wiring_ = std::move(policy); }
  /// What an endpoint on `topic` gets: this participant's policy, else the
  /// process's, else `profile` unchanged.
  EndpointChoice wire(const std::string& topic, const char* type, PortDirection dir,
                      const char* profile) const;
  dds::DomainParticipant* get() { return participant_; }
  dds::Publisher* publisher() { return publisher_; }
  dds::Subscriber* subscriber() { return subscriber_; }
  /// The UDP ports this participant's user data arrives on, from its
  /// readers' listening locators (note_reader); discovery arrives on
  /// others (thread_roles.h). Empty until a reader exists.
  const std::vector<std::uint16_t>& user_data_ports() const { return user_ports_; }
  /// Record the UDP ports `reader` listens on; create_reader calls it.
  void note_reader(dds::DataReader* reader);
  /// The threads that appeared while the participant was created: Fast
  /// DDS's own (event thread, receivers, flow controller; thread_roles.h).
  /// Exact when nothing else starts a thread meanwhile, as in a node.
  const std::vector<pid_t>& created_threads() const { return created_threads_; }

  /// The topic `topic_name` of type T, created on first use.
  template <typename T>
  dds::Topic* topic(const std::string& topic_name) {
    auto it = topics_.find(topic_name);
    if (it != topics_.end()) return it->second;
    dds::TypeSupport ts(new typename MsgTraits<T>::PubSubType());
    if (participant_->find_type(ts.get_type_name()).empty()) {
      if (ts.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
        throw DdsError("cannot register type " + ts.get_type_name());
      }
    }
    dds::Topic* t = participant_->create_topic(topic_name, ts.get_type_name(),
                                               participant_->get_default_topic_qos());
    if (t == nullptr) throw DdsError("cannot create topic '" + topic_name + "'");
    topics_.emplace(topic_name, t);
    return t;
  }

 private:
  std::string name_;
  int domain_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, dds::Topic*> topics_;
  WiringPolicy wiring_;
  std::vector<std::uint16_t> user_ports_;
  std::vector<pid_t> created_threads_;
};

/// Create a DataWriter from `choice` (its profile, and its ownership
/// strength if set); throws DdsError if Fast DDS refuses.
dds::DataWriter* create_writer(Participant& p, dds::Topic* topic, const EndpointChoice& choice,
                               const std::string& topic_name);
/// Create a DataReader from `choice.profile`; throws DdsError if refused.
dds::DataReader* create_reader(Participant& p, dds::Topic* topic, const EndpointChoice& choice,
                               const std::string& topic_name);

using Clock = std::chrono::steady_clock;

/// Poll `matched()` until it reaches `count` or `timeout` passes; returns
/// whether it did. Uses the entity's status condition, not sleeps.
bool wait_for_matches(dds::Entity* entity, const std::function<int()>& matched, int count,
                      std::chrono::milliseconds timeout,
                      const std::function<bool()>& keep_waiting);

template <typename T>
class Writer {
 public:
  /// `qos_profile` as asked; the participant's wiring policy may refuse
  /// the topic (ConfigError) or pick the exclusive profile and a strength.
  Writer(Participant& p, const std::string& topic_name, const char* qos_profile)
      : Writer(p, topic_name,
               p.wire(topic_name, MsgTraits<T>::kName, PortDirection::kWrite, qos_profile)) {}
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  const std::string& topic_name() const { return topic_name_; }
  /// False if DDS refused or failed: Fast DDS can throw from a send to a
  /// peer that died holding one of its interprocess locks; that must not
  /// take this process down.
  bool write(const T& sample) {
    try {
      return writer_->write(const_cast<T*>(&sample));
    } catch (const std::exception&) {
      return false;
    }
  }
  int matched() const {
    dds::PublicationMatchedStatus st;
    writer_->get_publication_matched_status(st);
    return st.current_count;
  }
  /// Block until `count` readers matched; false on timeout or when
  /// `keep_waiting` says stop.
  bool wait_matched(int count, std::chrono::milliseconds timeout,
                    const std::function<bool()>& keep_waiting = [] { return true; }) {
    return wait_for_matches(writer_, [this] { return matched(); }, count, timeout,
                            keep_waiting);
  }
  /// Wait until every reader acknowledged what was written (reliable only).
  bool flush(std::chrono::milliseconds timeout) {
    return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(
               static_cast<double>(timeout.count()) / 1000.0)) == ReturnCode_t::RETCODE_OK;
  }
  dds::DataWriter* get() { return writer_; }

 private:
  Writer(Participant& p, const std::string& topic_name, const EndpointChoice& choice)
      : topic_name_(topic_name) {
    writer_ = create_writer(p, p.topic<T>(topic_name), choice, topic_name);
  }

  std::string topic_name_;
  dds::DataWriter* writer_ = nullptr;
};

template <typename T>
class Reader {
 public:
  /// `qos_profile` as asked; the participant's wiring policy may refuse
  /// the topic (ConfigError) or pick the exclusive profile.
  Reader(Participant& p, const std::string& topic_name, const char* qos_profile)
      : topic_name_(topic_name), subscriber_(p.subscriber()) {
    reader_ = create_reader(
        p, p.topic<T>(topic_name),
        p.wire(topic_name, MsgTraits<T>::kName, PortDirection::kRead, qos_profile), topic_name);
    reader_->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  const std::string& topic_name() const { return topic_name_; }

  /// Take the oldest unread sample into `out`; false when none is waiting.
  bool take(T& out) {
    dds::SampleInfo info;
    while (reader_->take_next_sample(&out, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) return true;
    }
    return false;
  }
  /// Take everything waiting and keep only the newest in `out`; returns how
  /// many valid samples were taken (0: `out` untouched).
  int take_latest(T& out) {
    int n = 0;
    while (take(scratch_)) {
      out = scratch_;
      ++n;
    }
    return n;
  }
  int matched() const {
    dds::SubscriptionMatchedStatus st;
    reader_->get_subscription_matched_status(st);
    return st.current_count;
  }
  bool wait_matched(int count, std::chrono::milliseconds timeout,
                    const std::function<bool()>& keep_waiting = [] { return true; }) {
    return wait_for_matches(reader_, [this] { return matched(); }, count, timeout,
                            keep_waiting);
  }
  dds::Condition& data_condition() { return reader_->get_statuscondition(); }
  /// Have `listener` called on data arrival in Fast DDS's receive thread
  /// (then the data condition no longer triggers). nullptr removes it.
  void set_listener(dds::DataReaderListener* listener) {
    reader_->set_listener(listener, listener ? dds::StatusMask::data_available()
                                             : dds::StatusMask::none());
  }
  dds::DataReader* get() { return reader_; }
  /// Delete the DataReader now, before the participant goes. Fast DDS calls
  /// a listener with the reader's own mutex held, so once this returns no
  /// callback is running or will run: an object that is the listener may
  /// then be destroyed. Nothing else may be called afterwards.
  void close() {
    if (reader_ == nullptr) return;
    reader_->set_listener(nullptr, dds::StatusMask::none());
    subscriber_->delete_datareader(reader_);
    reader_ = nullptr;
  }

 private:
  std::string topic_name_;
  dds::Subscriber* subscriber_ = nullptr;
  dds::DataReader* reader_ = nullptr;
  T scratch_{};
};

/// A wait set over reader data conditions plus a guard that the node's
/// signal thread triggers, so a loop blocked on input wakes up at shutdown.
class InputWait {
 public:
  explicit InputWait(dds::GuardCondition& shutdown);
  template <typename T>
  void attach(Reader<T>& r) {
    ws_.attach_condition(r.data_condition());
  }
  /// Block until data arrives on any attached reader, shutdown is requested
  /// or `timeout` passes. Returns false on timeout.
  bool wait(std::chrono::microseconds timeout);

 private:
  dds::WaitSet ws_;
  dds::ConditionSeq active_;
};

}  // namespace skinwbc::runtime
