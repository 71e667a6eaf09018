// What the observing commands share: choosing the domain, discovery, the
// QoS a reader of a discovered topic needs, printing a sample from its
// layout, and SIGINT/SIGTERM.
#include <csignal>
#include <cstdlib>
#include <sstream>
#include <thread>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantFactoryQos.hpp>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>

#include "components/runtime/params.h"
#include "components/runtime/types.h"
#include "components/tools/observe.h"

namespace skinwbc::observe {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// ---------------------------------------------------------------------------
// Domain and QoS
// ---------------------------------------------------------------------------

Target resolve_target(int domain_option, const std::string& graph_option) {
  Target t;
  if (!graph_option.empty()) {
    runtime::GraphSpec g;
    try {
      g = runtime::load_graph(graph_option);
    } catch (const std::exception& e) {
      throw UsageError(std::string("--graph: ") + e.what());
    }
    t.graph = graph_option;
    t.domain = g.domain;
    t.origin = graph_option;
    for (const auto& c : g.components) {
      if (c.slot.empty()) continue;
      for (const auto& out : c.outputs) t.exclusive_topics.insert(out.topic);
    }
  }
  if (domain_option >= 0) {
    t.domain = domain_option;
    t.origin = "--domain";
  } else if (graph_option.empty()) {
    const char* env = std::getenv("SKINWBC_DOMAIN");
    if (env == nullptr || *env == '\0') {
      throw UsageError(
          "no DDS domain: give --domain N, or --graph FILE (its domain), or set SKINWBC_DOMAIN");
    }
    char* end = nullptr;
    const long d = std::strtol(env, &end, 10);
    if (end == env || *end != '\0' || d < 0 || d > 232) {
      throw UsageError(std::string("SKINWBC_DOMAIN: expected a DDS domain id 0..232, got '") + env + "'");
    }
    t.domain = static_cast<int>(d);
    t.origin = "$SKINWBC_DOMAIN";
  }
  if (t.domain < 0 || t.domain > 232) {
    throw UsageError(t.origin + ": expected a DDS domain id 0..232, got " + std::to_string(t.domain));
  }
  return t;
}

namespace {
bool is_event_type(const std::string& type) {
  return type == "GraphEvent" || type == "SwapCommand" || type == "GraphCommand";
}
bool is_status_type(const std::string& type) {
  return type == "ComponentStatus" || type == "TrackingReport";
}
}  // namespace

const char* default_profile(const std::string& type, bool exclusive) {
  if (is_event_type(type)) return runtime::qos::kEvents;
  if (is_status_type(type)) return runtime::qos::kStatus;
  return exclusive ? runtime::qos::kControlExclusive : runtime::qos::kControl;
}

const char* TopicInfo::reader_profile(std::string* why) const {
  bool exclusive = false, transient = false;
  std::string exclusive_by, transient_by;
  for (const auto& [guid, w] : writers) {
    if (w.exclusive && !exclusive) exclusive = true, exclusive_by = w.participant;
    if (w.transient_local && !transient) transient = true, transient_by = w.participant;
  }
  auto say = [&](const std::string& s) {
    if (why != nullptr) *why = s;
  };
  if (writers.empty()) {
    say("no writer seen: the default for " + type);
    return default_profile(type, false);
  }
  if (exclusive) {
    // An EXCLUSIVE reader does not match a SHARED writer and vice versa:
    // follow the writers (a slot's outputs are all exclusive).
    say("writer of '" + exclusive_by + "' has EXCLUSIVE ownership");
    return runtime::qos::kControlExclusive;
  }
  if (transient) {
    say("writer of '" + transient_by + "' is TRANSIENT_LOCAL");
    return is_event_type(type) ? runtime::qos::kEvents : runtime::qos::kStatus;
  }
  say("writers are VOLATILE with SHARED ownership");
  return runtime::qos::kControl;
}

namespace {
std::vector<std::string> names_of(const std::map<std::string, Endpoint>& m) {
  std::set<std::string> s;
  for (const auto& [guid, e] : m) s.insert(e.participant.empty() ? "?" : e.participant);
  return {s.begin(), s.end()};
}
}  // namespace

std::vector<std::string> TopicInfo::writer_participants() const { return names_of(writers); }
std::vector<std::string> TopicInfo::reader_participants() const { return names_of(readers); }

// ---------------------------------------------------------------------------
// Discovery
// ---------------------------------------------------------------------------

namespace {
template <typename G>
std::string to_text(const G& g) {
  std::ostringstream s;
  s << g;
  return s.str();
}

// "skinwbc::msg::JointState" -> "JointState"
std::string idl_name(const std::string& dds_type) {
  const auto at = dds_type.rfind("::");
  return at == std::string::npos ? dds_type : dds_type.substr(at + 2);
}
}  // namespace

Discovery::Discovery(const std::string& name, int domain) {
  // Create the participant disabled, install the listener, then enable it:
  // a listener set after creation could miss the first announcements.
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantFactoryQos fq, disabled;
  factory->get_qos(fq);
  disabled = fq;
  disabled.entity_factory().autoenable_created_entities = false;
  factory->set_qos(disabled);
  try {
    participant_ = std::make_unique<runtime::Participant>(name, domain, runtime::default_profile_path());
  } catch (...) {
    factory->set_qos(fq);
    throw;
  }
  factory->set_qos(fq);
  own_prefix_ = to_text(participant_->get()->guid().guidPrefix);
  // StatusMask::none(): only the discovery callbacks (which ignore the
  // mask); data of our readers must never be routed here.
  participant_->get()->set_listener(this, dds::StatusMask::none());
  if (participant_->get()->enable() != ReturnCode_t::RETCODE_OK) {
    throw runtime::DdsError("cannot enable the DDS participant on domain " + std::to_string(domain));
  }
}

Discovery::~Discovery() {
  if (participant_) participant_->get()->set_listener(nullptr);
  participant_.reset();
}

void Discovery::on_participant_discovery(dds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) {
  const std::string prefix = to_text(info.info.m_guid.guidPrefix);
  std::lock_guard<std::mutex> lock(mu_);
  if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT ||
      info.status == rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT) {
    participants_[prefix] = info.info.m_participantName.to_string();
  }
  // A participant that left keeps its name: endpoints removed later still
  // print with it.
}

std::string Discovery::participant_name(const std::string& guid_prefix) const {
  auto it = participants_.find(guid_prefix);
  return it == participants_.end() ? "" : it->second;
}

void Discovery::on_publisher_discovery(dds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) {
  const auto& d = info.info;
  const std::string prefix = to_text(d.guid().guidPrefix);
  if (prefix == own_prefix_) return;
  const std::string guid = to_text(d.guid());
  const std::string topic = d.topicName().to_string();
  std::lock_guard<std::mutex> lock(mu_);
  if (info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER) {
    auto it = topics_.find(topic);
    if (it != topics_.end()) it->second.writers.erase(guid);
    return;
  }
  TopicInfo& t = topics_[topic];
  t.name = topic;
  t.dds_type = d.typeName().to_string();
  t.type = idl_name(t.dds_type);
  Endpoint e;
  e.participant = prefix;  // resolved to a name in topics()
  e.exclusive = d.m_qos.m_ownership.kind == dds::EXCLUSIVE_OWNERSHIP_QOS;
  e.transient_local = d.m_qos.m_durability.kind != dds::VOLATILE_DURABILITY_QOS;
  t.writers[guid] = e;
}

void Discovery::on_subscriber_discovery(dds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) {
  const auto& d = info.info;
  const std::string prefix = to_text(d.guid().guidPrefix);
  if (prefix == own_prefix_) return;
  const std::string guid = to_text(d.guid());
  const std::string topic = d.topicName().to_string();
  std::lock_guard<std::mutex> lock(mu_);
  if (info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER) {
    auto it = topics_.find(topic);
    if (it != topics_.end()) it->second.readers.erase(guid);
    return;
  }
  TopicInfo& t = topics_[topic];
  t.name = topic;
  if (t.dds_type.empty()) {
    t.dds_type = d.typeName().to_string();
    t.type = idl_name(t.dds_type);
  }
  Endpoint e;
  e.participant = prefix;
  e.exclusive = d.m_qos.m_ownership.kind == dds::EXCLUSIVE_OWNERSHIP_QOS;
  e.transient_local = d.m_qos.m_durability.kind != dds::VOLATILE_DURABILITY_QOS;
  t.readers[guid] = e;
}

std::map<std::string, TopicInfo> Discovery::topics() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::string, TopicInfo> out = topics_;
  for (auto& [name, t] : out) {
    for (auto* m : {&t.writers, &t.readers}) {
      for (auto& [guid, e] : *m) {
        const std::string n = participant_name(e.participant);
        e.participant = n.empty() ? "(unnamed " + e.participant + ")" : n;
      }
    }
  }
  return out;
}

TopicInfo Discovery::wait_for_writer(const std::string& topic, double wait_s,
                                     const std::atomic<bool>& stop) const {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  while (true) {
    auto all = topics();
    auto it = all.find(topic);
    if (it != all.end() && !it->second.writers.empty()) return it->second;
    if (stop.load() || std::chrono::steady_clock::now() >= deadline) {
      std::string seen;
      for (const auto& [name, t] : all) {
        if (t.writers.empty()) continue;
        seen += (seen.empty() ? "" : ", ") + name;
      }
      char waited[32];
      std::snprintf(waited, sizeof waited, "%.1f", wait_s);
      throw UsageError("no writer of topic '" + topic + "' seen on domain " + std::to_string(domain()) +
                       " within " + waited + " s (--wait); topics with writers: " +
                       (seen.empty() ? "none (is the graph running on this domain?)" : seen));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// ---------------------------------------------------------------------------
// Printing a sample
// ---------------------------------------------------------------------------

namespace {
void append_field(std::string& out, const recording::TypeLayout& l, const recording::FieldLayout& f,
                  const void* sample) {
  std::size_t n = f.count;
  if (!f.count_field.empty()) {
    const recording::FieldLayout* c = l.field(f.count_field);
    if (c != nullptr) n = std::min<std::size_t>(n, static_cast<std::size_t>(l.integer(sample, *c, 0)));
  }
  out += "  " + f.name;
  if (f.text) {
    const char* p = static_cast<const char*>(sample) + f.offset;
    std::size_t len = 0;
    while (len < f.count && p[len] != '\0') ++len;
    out += ": \"" + std::string(p, len) + "\"\n";
    return;
  }
  const bool is_float = f.scalar == recording::Scalar::kF32 || f.scalar == recording::Scalar::kF64;
  if (f.count > 1) out += "[" + std::to_string(n) + (n < f.count ? " of " + std::to_string(f.count) : "") + "]";
  out += ":";
  char buf[40];
  for (std::size_t i = 0; i < n; ++i) {
    if (is_float) {
      std::snprintf(buf, sizeof buf, " %.9g", l.value(sample, f, i));
    } else if (f.scalar == recording::Scalar::kI32 || f.scalar == recording::Scalar::kI64) {
      std::snprintf(buf, sizeof buf, " %lld", static_cast<long long>(l.integer(sample, f, i)));
    } else {
      std::snprintf(buf, sizeof buf, " %llu", static_cast<unsigned long long>(l.integer(sample, f, i)));
    }
    out += buf;
  }
  out += "\n";
}
}  // namespace

std::string format_sample(const recording::TypeLayout& layout, const void* sample) {
  std::string out;
  for (const char* first : {"cycle", "sim_time"}) {
    if (const auto* f = layout.field(first)) append_field(out, layout, *f, sample);
  }
  for (const auto& f : layout.fields) {
    if (f.name == "cycle" || f.name == "sim_time") continue;
    append_field(out, layout, f, sample);
  }
  return out;
}

// ---------------------------------------------------------------------------
// Signals
// ---------------------------------------------------------------------------

std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {
void on_stop_signal(int) { stop_flag().store(true); }
}  // namespace

void install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace skinwbc::observe
