#pragma once
/// @file
/// Maps each generated topic type to its fastddsgen PubSubType, so the typed
/// Reader/Writer templates can register types without naming them twice.

#include "skinwbc/msg/skinwbc.h"
#include "skinwbc/msg/skinwbcPubSubTypes.h"

namespace skinwbc::msg {
inline constexpr unsigned kMaxJoints = SKINWBC_MAX_JOINTS;
inline constexpr unsigned kMaxTaxels = SKINWBC_MAX_TAXELS;
inline constexpr unsigned kNameLength = SKINWBC_NAME_LENGTH;
inline constexpr unsigned long long kNoCommand = SKINWBC_NO_COMMAND;
inline constexpr unsigned kSkinCalibrating = 1u;  // SkinActivation::flags
inline constexpr unsigned kWrenchTaring = 1u;     // Wrench::flags (F/T reader output)
inline constexpr unsigned kMaxDof = SKINWBC_MAX_DOF;
inline constexpr unsigned kMaxContacts = SKINWBC_MAX_CONTACTS;
inline constexpr unsigned kEstimateDegenerate = 1u;  // DynamicsTerms::flags
inline constexpr unsigned kModelEstimating = 2u;     // DynamicsTerms::flags: h, COM offset not yet estimated
inline constexpr unsigned kWboFallback = 1u;         // ContactForces::flags
}  // namespace skinwbc::msg

namespace skinwbc::runtime {

template <typename T>
struct MsgTraits;

#define SKINWBC_MSG_TRAITS(T)                  \
  template <>                                  \
  struct MsgTraits<msg::T> {                   \
    using PubSubType = msg::T##PubSubType;     \
    static constexpr const char* kName = #T;   \
  }

SKINWBC_MSG_TRAITS(JointState);
SKINWBC_MSG_TRAITS(TorqueCommand);
SKINWBC_MSG_TRAITS(ReferenceSample);
SKINWBC_MSG_TRAITS(SkinFrame);
SKINWBC_MSG_TRAITS(Wrench);
SKINWBC_MSG_TRAITS(ComponentStatus);
SKINWBC_MSG_TRAITS(TrackingReport);
SKINWBC_MSG_TRAITS(SkinActivation);
SKINWBC_MSG_TRAITS(ExpertActivation);
SKINWBC_MSG_TRAITS(ContactTorque);
SKINWBC_MSG_TRAITS(JointTorques);
SKINWBC_MSG_TRAITS(ControlTerms);
SKINWBC_MSG_TRAITS(ContactTruth);
SKINWBC_MSG_TRAITS(HumanoidTruth);
SKINWBC_MSG_TRAITS(FootWrenches);
SKINWBC_MSG_TRAITS(PushCommand);
SKINWBC_MSG_TRAITS(DynamicsTerms);
SKINWBC_MSG_TRAITS(BalanceCommand);
SKINWBC_MSG_TRAITS(ContactForces);

#undef SKINWBC_MSG_TRAITS

/// Lifecycle states carried by ComponentStatus::state.
enum class LifecycleState : unsigned {
  kConfiguring = 1,  // parsing parameters, creating entities, waiting for peers
  kActive = 2,       // running its cycle
  kFinished = 3,     // done with its job (e.g. the sim reached its duration), still up
  kShutdown = 4,     // leaving cleanly
  kError = 5,        // failed; the message went to stderr
};

const char* to_string(LifecycleState s);

/// Bits of ComponentStatus::flags.
namespace status_flags {
inline constexpr unsigned kDamping = 1u << 0;         // sim: watchdog tripped, joints damped
inline constexpr unsigned kWaitingCommand = 1u << 1;  // sim: no first command yet
inline constexpr unsigned kRealTime = 1u << 2;        // component runs on the wall clock
}  // namespace status_flags

/// QoS profile names defined in deploy/fastdds_profile.xml.
namespace qos {
inline constexpr const char* kControl = "skinwbc_control";  // per-cycle loop data
inline constexpr const char* kStatus = "skinwbc_status";    // status and reports
}  // namespace qos

}  // namespace skinwbc::runtime
