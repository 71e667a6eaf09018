#include "components/runtime/dds.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include <cstdlib>
#include <fstream>
#include <mutex>
#include <set>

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

Participant::Participant(const std::string& name, int domain, const std::string& profile_path)
    : name_(name), domain_(domain) {
  load_profile_once(profile_path);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("skinwbc_participant", qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw DdsError(profile_path + ": no participant profile named 'skinwbc_participant'");
  }
  qos.name(name);
  participant_ = factory->create_participant(static_cast<dds::DomainId_t>(domain), qos);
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

Participant::~Participant() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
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
