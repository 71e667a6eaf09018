#include "components/runtime/dds.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/rtps/common/LocatorList.hpp>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <set>

#include "components/runtime/thread_roles.h"

#ifndef SKINWBC_SOURCE_DEPLOY_DIR
#error "SKINWBC_SOURCE_DEPLOY_DIR must be defined by the build"
#endif

namespace skinwbc::runtime {

std::string default_profile_path() {
  if (const char* env = std::getenv("SKINWBC_DDS_PROFILE"); env != nullptr && *env != '\0') {
    return env;
  }
  return std::string(SKINWBC_SOURCE_DEPLOY_DIR) + "/fastdds_profile.xml";
}

namespace {

void load_profile_once(const std::string& path) {
  static std::mutex mu;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mu);
  if (loaded.count(path) != 0) return;
  if (!std::ifstream(path)) throw DdsError(path + ": cannot open DDS profile file");
  auto* factory = dds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK) {
    throw DdsError(path + ": Fast DDS rejected the profile file (see its log above)");
  }
  loaded.insert(path);
}

}  // namespace

std::string participant_profile_name() {
  const char* t = std::getenv("SKINWBC_DDS_TRANSPORT");
  const std::string transport = t != nullptr ? t : "";
  if (transport.empty() || transport == "udp") return "skinwbc_participant";
  if (transport == "shm") return "skinwbc_participant_shm";
  throw DdsError("SKINWBC_DDS_TRANSPORT='" + transport + "': expected 'udp' (UDP on 127.0.0.1 only, the default) "
                 "or 'shm' (shared memory and UDP on 127.0.0.1)");
}

Participant::Participant(const std::string& name, int domain, const std::string& profile_path,
                         dds::DomainParticipantListener* listener)
    : name_(name), domain_(domain) {
  load_profile_once(profile_path);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos;
  const std::string participant_profile = participant_profile_name();
  if (factory->get_participant_qos_from_profile(participant_profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw DdsError(profile_path + ": no participant profile named '" + participant_profile + "'");
  }
  qos.name(name);
  const std::vector<pid_t> before = current_threads();
  participant_ =
      factory->create_participant(static_cast<dds::DomainId_t>(domain), qos, listener, dds::StatusMask::none());
  for (pid_t t : current_threads()) {
    if (std::find(before.begin(), before.end(), t) == before.end()) created_threads_.push_back(t);
  }
  if (participant_ == nullptr) {
    throw DdsError("cannot create DDS participant '" + name + "' on domain " +
                   std::to_string(domain));
  }
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    throw DdsError("cannot create publisher/subscriber for '" + name + "'");
  }
}

void Participant::note_reader(dds::DataReader* reader) {
  eprosima::fastdds::rtps::LocatorList locators;
  if (reader->get_listening_locators(locators) != ReturnCode_t::RETCODE_OK) return;
  for (const auto& l : locators) {
    if (l.kind != LOCATOR_KIND_UDPv4 && l.kind != LOCATOR_KIND_UDPv6) continue;
    const auto port = static_cast<std::uint16_t>(l.port);
    if (std::find(user_ports_.begin(), user_ports_.end(), port) == user_ports_.end()) user_ports_.push_back(port);
  }
}

Participant::~Participant() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

namespace {
std::mutex& process_wiring_mutex() {
  static std::mutex mu;
  return mu;
}
WiringPolicy& process_wiring() {
  static WiringPolicy policy;
  return policy;
}
}  // namespace

void set_process_wiring(WiringPolicy policy) {
  std::lock_guard<std::mutex> lock(process_wiring_mutex());
  process_wiring() = std::move(policy);
}

EndpointChoice Participant::wire(const std::string& topic, const char* type, PortDirection dir,
                                 const char* profile) const {
  if (wiring_) return wiring_(topic, type, dir, profile);
  WiringPolicy fallback;
  {
    std::lock_guard<std::mutex> lock(process_wiring_mutex());
    fallback = process_wiring();
  }
  if (fallback) return fallback(topic, type, dir, profile);
  return EndpointChoice{profile, -1};
}

dds::DataWriter* create_writer(Participant& p, dds::Topic* topic, const EndpointChoice& choice,
                               const std::string& topic_name) {
  dds::DataWriter* w = nullptr;
  if (choice.strength < 0) {
    w = p.publisher()->create_datawriter_with_profile(topic, choice.profile);
  } else {
    // The strength is the component's (its graph's strength="N"), not the
    // profile's: take the profile's QoS and set it.
    dds::DataWriterQos qos;
    if (p.publisher()->get_datawriter_qos_from_profile(choice.profile, qos) !=
        ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot create writer on '" + topic_name + "': no writer profile '" +
                     choice.profile + "' in the DDS profile file");
    }
    qos.ownership_strength().value = static_cast<uint32_t>(choice.strength);
    w = p.publisher()->create_datawriter(topic, qos);
  }
  if (w == nullptr) {
    throw DdsError("cannot create writer on '" + topic_name + "' with profile '" +
                   choice.profile + "' (is it in the DDS profile file?)");
  }
  return w;
}

dds::DataReader* create_reader(Participant& p, dds::Topic* topic, const EndpointChoice& choice,
                               const std::string& topic_name) {
  dds::DataReader* r = p.subscriber()->create_datareader_with_profile(topic, choice.profile);
  if (r == nullptr) {
    throw DdsError("cannot create reader on '" + topic_name + "' with profile '" +
                   choice.profile + "' (is it in the DDS profile file?)");
  }
  p.note_reader(r);
  return r;
}

bool wait_for_matches(dds::Entity* entity, const std::function<int()>& matched, int count,
                      std::chrono::milliseconds timeout,
                      const std::function<bool()>& keep_waiting) {
  dds::StatusCondition& cond = entity->get_statuscondition();
  const dds::StatusMask previous = cond.get_enabled_statuses();
  dds::StatusMask mask = dds::StatusMask::publication_matched();
  mask << dds::StatusMask::subscription_matched();
  cond.set_enabled_statuses(mask);
  dds::WaitSet ws;
  ws.attach_condition(cond);
  const auto deadline = Clock::now() + timeout;
  bool ok = matched() >= count;
  while (!ok && keep_waiting() && Clock::now() < deadline) {
    dds::ConditionSeq active;
    // Short slices so a shutdown request is noticed while discovery runs.
    ws.wait(active, eprosima::fastrtps::Duration_t(0, 50'000'000));
    ok = matched() >= count;
  }
  ws.detach_condition(cond);
  cond.set_enabled_statuses(previous);
  return ok;
}

InputWait::InputWait(dds::GuardCondition& shutdown) {
  ws_.attach_condition(shutdown);
  active_.reserve(16);
}

bool InputWait::wait(std::chrono::microseconds timeout) {
  active_.clear();
  const auto us = timeout.count();
  const auto rc = ws_.wait(active_, eprosima::fastrtps::Duration_t(
                                        static_cast<int32_t>(us / 1'000'000),
                                        static_cast<uint32_t>((us % 1'000'000) * 1000)));
  return rc == ReturnCode_t::RETCODE_OK;
}

}  // namespace skinwbc::runtime
