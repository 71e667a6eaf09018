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
inline constexpr unsigned kTextLength = SKINWBC_TEXT_LENGTH;
inline constexpr unsigned long long kNoCommand = SKINWBC_NO_COMMAND;
inline constexpr unsigned kSkinCalibrating = 1u;  // SkinActivation::flags
inline constexpr unsigned kWrenchTaring = 1u;     // Wrench::flags (F/T reader output)
inline constexpr unsigned kMaxDof = SKINWBC_MAX_DOF;
inline constexpr unsigned kMaxContacts = SKINWBC_MAX_CONTACTS;
inline constexpr unsigned kEstimateDegenerate = 1u;  // DynamicsTerms::flags
inline constexpr unsigned kModelEstimating = 2u;     // DynamicsTerms::flags: h, COM offset not yet estimated
inline constexpr unsigned kWboFallback = 1u;         // ContactForces::flags

/// Whether the sim applied, over the step before state `s`, the command of
/// the cycle before (JointState::command_cycle); if not, `s` ends a cycle
/// without a fresh command: a missed cycle, or one answered late.
inline bool fresh_command(const JointState& s) {
  return s.command_cycle() != kNoCommand && s.command_cycle() + 1 >= s.cycle();
}
}  // namespace skinwbc::msg

namespace skinwbc::runtime {

template <typename T>
struct MsgTraits;

// Every topic type, once: the traits below and the list of type names a
// graph file may name in <input type=".."/> / <output type=".."/> are both
// made from it, so a type added to the IDL and here is known to both.
#define SKINWBC_MSG_TYPES(X) \
  X(JointState)              \
  X(TorqueCommand)           \
  X(ReferenceSample)         \
  X(SkinFrame)               \
  X(Wrench)                  \
  X(ComponentStatus)         \
  X(TrackingReport)          \
  X(SkinActivation)          \
  X(ExpertActivation)        \
  X(ContactTorque)           \
  X(JointTorques)            \
  X(ControlTerms)            \
  X(ContactTruth)            \
  X(HumanoidTruth)           \
  X(FootWrenches)            \
  X(PushCommand)             \
  X(DynamicsTerms)           \
  X(BalanceCommand)          \
  X(ContactForces)           \
  X(SwapCommand)             \
  X(GraphEvent)              \
  X(GraphCommand)

#define SKINWBC_MSG_TRAITS(T)                  \
  template <>                                  \
  struct MsgTraits<msg::T> {                   \
    using PubSubType = msg::T##PubSubType;     \
    static constexpr const char* kName = #T;   \
  };

SKINWBC_MSG_TYPES(SKINWBC_MSG_TRAITS)

#undef SKINWBC_MSG_TRAITS

/// The names of every MsgTraits type (MsgTraits<T>::kName), for checking the
/// types a graph file names.
#define SKINWBC_MSG_NAME(T) #T,
inline constexpr const char* kMsgTypeNames[] = {SKINWBC_MSG_TYPES(SKINWBC_MSG_NAME)};
#undef SKINWBC_MSG_NAME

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
inline constexpr unsigned kDegraded = 1u << 3;        // a consumer runs without an input (runtime/peer_health.h)
}  // namespace status_flags

/// QoS profile names defined in deploy/fastdds_profile.xml.
namespace qos {
inline constexpr const char* kControl = "skinwbc_control";  // per-cycle loop data
inline constexpr const char* kStatus = "skinwbc_status";    // status and reports
// Per-cycle data of a swappable slot's output: kControl plus EXCLUSIVE
// ownership (the strongest live writer wins) and a deadline, so a standby
// or a replacement takes over when the owner stops writing.
inline constexpr const char* kControlExclusive = "skinwbc_control_exclusive";
inline constexpr const char* kEvents = "skinwbc_events";    // graph events, swap orders, commands
}  // namespace qos

}  // namespace skinwbc::runtime
