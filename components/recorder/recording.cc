#include "components/recorder/recording.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <ostream>
#include <sstream>
#include <utility>

namespace skinwbc::recording {

namespace {

[[noreturn]] void logic(const std::string& what) { throw std::logic_error(what); }

std::string errno_text() { return std::strerror(errno); }

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// ---------------------------------------------------------------------------
// Layout tables, built from the generated classes' own accessors: offsets
// and element types come from the class, so only a missing field can go
// unnoticed — and the coverage check in finish() catches that.
// ---------------------------------------------------------------------------

template <typename E>
constexpr Scalar scalar_of() {
  if constexpr (std::is_same_v<E, std::uint8_t>) return Scalar::kU8;
  else if constexpr (std::is_same_v<E, std::int32_t>) return Scalar::kI32;
  else if constexpr (std::is_same_v<E, std::uint32_t>) return Scalar::kU32;
  else if constexpr (std::is_same_v<E, std::int64_t>) return Scalar::kI64;
  else if constexpr (std::is_same_v<E, std::uint64_t>) return Scalar::kU64;
  else if constexpr (std::is_same_v<E, float>) return Scalar::kF32;
  else {
    static_assert(std::is_same_v<E, double>, "a topic field of a type the recorder does not know");
    return Scalar::kF64;
  }
}

template <typename M>
struct MemberShape {
  using Element = M;
  static constexpr std::size_t kCount = 1;
};
template <typename E, std::size_t N>
struct MemberShape<std::array<E, N>> {
  using Element = E;
  static constexpr std::size_t kCount = N;
};

template <typename T>
class LayoutBuilder {
 public:
  explicit LayoutBuilder(const char* name) {
    layout_.name = name;
    layout_.size = sizeof(T);
  }
  T& probe() { return probe_; }

  template <typename M>
  void add(const char* name, const M& member, const char* count_field = "", bool text = false) {
    using Shape = MemberShape<M>;
    FieldLayout f;
    f.name = name;
    f.scalar = scalar_of<typename Shape::Element>();
    f.offset = static_cast<std::size_t>(reinterpret_cast<const unsigned char*>(&member) -
                                        reinterpret_cast<const unsigned char*>(&probe_));
    f.count = Shape::kCount;
    f.count_field = count_field;
    f.text = text;
    layout_.fields.push_back(f);
  }

  TypeLayout finish(bool per_cycle, const char* source_field) {
    TypeLayout& l = layout_;
    l.per_cycle = per_cycle;
    l.source_field = source_field;
    std::sort(l.fields.begin(), l.fields.end(),
              [](const FieldLayout& a, const FieldLayout& b) { return a.offset < b.offset; });
    const std::string where = "recording layout of " + l.name + " (components/recorder/recording.cc)";
    std::size_t end = 0;
    for (const auto& f : l.fields) {
      if (f.offset != end) {
        logic(where + ": field '" + f.name + "' at offset " + std::to_string(f.offset) +
              ", expected " + std::to_string(end) +
              ": a field of idl/skinwbc.idl is missing from the table (or the type has padding)");
      }
      end += f.bytes();
    }
    if (end != l.size) {
      logic(where + ": the fields cover " + std::to_string(end) + " of sizeof " +
            std::to_string(l.size) + " bytes: a field of idl/skinwbc.idl is missing from the table");
    }
    const FieldLayout* c = l.field("cycle");
    const FieldLayout* t = l.field("sim_time");
    if (c == nullptr || c->scalar != Scalar::kU64 || c->count != 1 || t == nullptr ||
        t->scalar != Scalar::kF64 || t->count != 1) {
      logic(where + ": every topic type needs 'unsigned long long cycle' and 'double sim_time'");
    }
    l.cycle_offset = c->offset;
    l.sim_time_offset = t->offset;
    for (const auto& f : l.fields) {
      if (f.count_field.empty()) continue;
      const FieldLayout* n = l.field(f.count_field);
      if (n == nullptr || n->count != 1 || n->scalar == Scalar::kF32 || n->scalar == Scalar::kF64)
        logic(where + ": count field '" + f.count_field + "' of '" + f.name + "' is not an integer field");
    }
    if (!l.source_field.empty()) {
      const FieldLayout* s = l.field(l.source_field);
      if (s == nullptr || s->count != 1 || s->scalar == Scalar::kF32 || s->scalar == Scalar::kF64)
        logic(where + ": source field '" + l.source_field + "' is not an integer field");
    }
    std::ostringstream text;
    for (const auto& f : l.fields) {
      text << f.name << ' ' << f.numpy_format() << ' ' << f.offset;
      if (!f.count_field.empty()) text << " count=" << f.count_field;
      if (f.text) text << " string";
      text << '\n';
    }
    l.text = text.str();
    l.fingerprint = fnv1a(l.name + '\n' + std::to_string(l.size) + '\n' + l.text);
    return l;
  }

 private:
  T probe_{};
  TypeLayout layout_;
};

// The tables: every member of idl/skinwbc.idl, any order (sorted by offset).
#define SKREC_FIELD(f) b.add(#f, b.probe().f())
#define SKREC_JOINTS(f) b.add(#f, b.probe().f(), "n_joints")
#define SKREC_TAXELS(f) b.add(#f, b.probe().f(), "n_taxels")
#define SKREC_TEXT(f) b.add(#f, b.probe().f(), "", true)
#define SKREC_HEAD() \
  SKREC_FIELD(cycle); \
  SKREC_FIELD(sim_time); \
  SKREC_FIELD(stamp_ns)

TypeLayout build(TypeTag<msg::JointState>) {
  LayoutBuilder<msg::JointState> b("JointState");
  SKREC_HEAD();
  SKREC_FIELD(command_cycle);
  SKREC_JOINTS(position);
  SKREC_JOINTS(velocity);
  SKREC_JOINTS(torque);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::TorqueCommand>) {
  LayoutBuilder<msg::TorqueCommand> b("TorqueCommand");
  SKREC_HEAD();
  SKREC_FIELD(source_stamp_ns);
  SKREC_JOINTS(torque);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::ReferenceSample>) {
  LayoutBuilder<msg::ReferenceSample> b("ReferenceSample");
  SKREC_HEAD();
  SKREC_JOINTS(position);
  SKREC_JOINTS(velocity);
  SKREC_JOINTS(acceleration);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::SkinFrame>) {
  LayoutBuilder<msg::SkinFrame> b("SkinFrame");
  SKREC_HEAD();
  SKREC_FIELD(n_taxels);
  SKREC_FIELD(patch_id);
  SKREC_TAXELS(taxels);
  return b.finish(true, "patch_id");
}

TypeLayout build(TypeTag<msg::SkinActivation>) {
  LayoutBuilder<msg::SkinActivation> b("SkinActivation");
  SKREC_HEAD();
  SKREC_FIELD(sum);
  SKREC_FIELD(max);
  SKREC_FIELD(n_taxels);
  SKREC_FIELD(patch_id);
  SKREC_FIELD(active);
  SKREC_FIELD(max_taxel);
  SKREC_FIELD(flags);
  SKREC_FIELD(reserved);
  SKREC_TAXELS(activation);
  return b.finish(true, "patch_id");
}

TypeLayout build(TypeTag<msg::ExpertActivation>) {
  LayoutBuilder<msg::ExpertActivation> b("ExpertActivation");
  SKREC_HEAD();
  SKREC_FIELD(mask);
  SKREC_FIELD(n_experts);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::JointTorques>) {
  LayoutBuilder<msg::JointTorques> b("JointTorques");
  SKREC_HEAD();
  SKREC_JOINTS(torque);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::ContactTorque>) {
  LayoutBuilder<msg::ContactTorque> b("ContactTorque");
  SKREC_HEAD();
  SKREC_JOINTS(torque);
  SKREC_JOINTS(variance);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(expert_id);
  SKREC_FIELD(active);
  SKREC_FIELD(flags);
  return b.finish(true, "expert_id");
}

TypeLayout build(TypeTag<msg::ControlTerms>) {
  LayoutBuilder<msg::ControlTerms> b("ControlTerms");
  SKREC_HEAD();
  SKREC_JOINTS(q_des);
  SKREC_JOINTS(q);
  SKREC_JOINTS(qd_des);
  SKREC_JOINTS(qd);
  SKREC_JOINTS(qdd_des);
  SKREC_JOINTS(tau_pd);
  SKREC_JOINTS(tau_id);
  SKREC_JOINTS(tau_cm);
  SKREC_JOINTS(u);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(expert_mask);
  SKREC_FIELD(flags);
  SKREC_FIELD(reserved);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::ContactTruth>) {
  LayoutBuilder<msg::ContactTruth> b("ContactTruth");
  SKREC_HEAD();
  SKREC_FIELD(force);
  SKREC_FIELD(point);
  SKREC_FIELD(normal_force);
  SKREC_FIELD(mask);
  SKREC_FIELD(n_obstacles);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::Wrench>) {
  LayoutBuilder<msg::Wrench> b("Wrench");
  SKREC_HEAD();
  SKREC_FIELD(force);
  SKREC_FIELD(torque);
  SKREC_FIELD(sensor_id);
  SKREC_FIELD(flags);
  return b.finish(true, "sensor_id");
}

TypeLayout build(TypeTag<msg::ComponentStatus>) {
  LayoutBuilder<msg::ComponentStatus> b("ComponentStatus");
  SKREC_HEAD();
  SKREC_FIELD(cycles);
  SKREC_FIELD(missed_cycles);
  SKREC_FIELD(rejected_inputs);
  SKREC_FIELD(late_inputs);
  SKREC_FIELD(compute_us_mean);
  SKREC_FIELD(compute_us_p99);
  SKREC_FIELD(compute_us_max);
  SKREC_FIELD(latency_us_p50);
  SKREC_FIELD(latency_us_p99);
  SKREC_FIELD(latency_us_max);
  SKREC_FIELD(flags_changed_ns);
  SKREC_FIELD(shadow_cycles);
  SKREC_FIELD(takeover_cycle);
  SKREC_FIELD(shadow_diff_max);
  SKREC_FIELD(shadow_diff_rms);
  SKREC_FIELD(pid);
  SKREC_FIELD(state);
  SKREC_FIELD(flags);
  SKREC_FIELD(swap_role);
  SKREC_TEXT(name);
  return b.finish(false, "");  // periodic, from every node
}

TypeLayout build(TypeTag<msg::TrackingReport>) {
  LayoutBuilder<msg::TrackingReport> b("TrackingReport");
  SKREC_HEAD();
  SKREC_FIELD(samples);
  SKREC_JOINTS(mean_abs_error);
  SKREC_JOINTS(rms_error);
  SKREC_JOINTS(max_abs_error);
  SKREC_FIELD(n_joints);
  SKREC_FIELD(flags);
  return b.finish(false, "");  // every report_every cycles
}

TypeLayout build(TypeTag<msg::HumanoidTruth>) {
  LayoutBuilder<msg::HumanoidTruth> b("HumanoidTruth");
  SKREC_HEAD();
  SKREC_FIELD(base_position);
  SKREC_FIELD(base_orientation);
  SKREC_FIELD(base_angular_velocity);
  SKREC_FIELD(base_linear_velocity);
  SKREC_FIELD(com);
  SKREC_FIELD(com_velocity);
  SKREC_FIELD(cop);
  SKREC_FIELD(contact_force);
  SKREC_FIELD(contact_cop);
  SKREC_FIELD(push_force);
  SKREC_FIELD(contact_mask);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::FootWrenches>) {
  LayoutBuilder<msg::FootWrenches> b("FootWrenches");
  SKREC_HEAD();
  SKREC_FIELD(force);
  SKREC_FIELD(torque);
  SKREC_FIELD(n_feet);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::PushCommand>) {
  LayoutBuilder<msg::PushCommand> b("PushCommand");
  SKREC_HEAD();
  SKREC_FIELD(force);
  SKREC_FIELD(point);
  SKREC_FIELD(duration);
  SKREC_FIELD(flags);
  SKREC_FIELD(reserved);
  SKREC_TEXT(body);
  return b.finish(false, "");  // now and then
}

TypeLayout build(TypeTag<msg::DynamicsTerms>) {
  LayoutBuilder<msg::DynamicsTerms> b("DynamicsTerms");
  SKREC_HEAD();
  SKREC_FIELD(source_stamp_ns);
  SKREC_FIELD(mass_matrix);
  SKREC_FIELD(bias);
  SKREC_FIELD(gravity);
  SKREC_FIELD(velocity);
  SKREC_FIELD(external_force);
  SKREC_FIELD(joint_position);
  SKREC_FIELD(joint_torque);
  SKREC_FIELD(contact_jacobian);
  SKREC_FIELD(contact_bias);
  SKREC_FIELD(measured_wrench);
  SKREC_FIELD(contact_point);
  SKREC_FIELD(contact_rotation);
  SKREC_FIELD(base_position);
  SKREC_FIELD(base_orientation);
  SKREC_FIELD(com);
  SKREC_FIELD(com_velocity);
  SKREC_FIELD(com_reference);
  SKREC_FIELD(total_mass);
  SKREC_FIELD(estimate_rms);
  SKREC_FIELD(nu);
  SKREC_FIELD(n_contacts);
  SKREC_FIELD(flags);
  SKREC_FIELD(reserved);
  return b.finish(true, "source_stamp_ns");
}

TypeLayout build(TypeTag<msg::BalanceCommand>) {
  LayoutBuilder<msg::BalanceCommand> b("BalanceCommand");
  SKREC_HEAD();
  SKREC_FIELD(cop);
  SKREC_FIELD(com_reference);
  SKREC_FIELD(state);
  SKREC_FIELD(flags);
  SKREC_FIELD(reserved);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::ContactForces>) {
  LayoutBuilder<msg::ContactForces> b("ContactForces");
  SKREC_HEAD();
  SKREC_FIELD(optimized);
  SKREC_FIELD(measured);
  SKREC_FIELD(cop_desired);
  SKREC_FIELD(cop_optimized);
  SKREC_FIELD(cop_measured);
  SKREC_FIELD(blend);
  SKREC_FIELD(cost);
  SKREC_FIELD(n_contacts);
  SKREC_FIELD(flags);
  return b.finish(true, "");
}

TypeLayout build(TypeTag<msg::SwapCommand>) {
  LayoutBuilder<msg::SwapCommand> b("SwapCommand");
  SKREC_HEAD();
  SKREC_FIELD(takeover_cycle);
  SKREC_FIELD(decide_cycle);
  SKREC_FIELD(tolerance);
  SKREC_FIELD(order);
  SKREC_FIELD(action);
  SKREC_TEXT(target);
  SKREC_TEXT(slot);
  return b.finish(false, "");  // per swap
}

TypeLayout build(TypeTag<msg::GraphEvent>) {
  LayoutBuilder<msg::GraphEvent> b("GraphEvent");
  SKREC_HEAD();
  SKREC_FIELD(serial);
  SKREC_FIELD(kind);
  SKREC_FIELD(pid);
  SKREC_FIELD(detail);
  SKREC_FIELD(reply_to);
  SKREC_FIELD(reserved);
  SKREC_TEXT(subject);
  SKREC_TEXT(text);
  return b.finish(false, "");  // per event
}

TypeLayout build(TypeTag<msg::GraphCommand>) {
  LayoutBuilder<msg::GraphCommand> b("GraphCommand");
  SKREC_HEAD();
  SKREC_FIELD(serial);
  SKREC_FIELD(verb);
  SKREC_TEXT(target);
  SKREC_TEXT(argument);
  return b.finish(false, "");  // per request
}

#undef SKREC_HEAD
#undef SKREC_TEXT
#undef SKREC_TAXELS
#undef SKREC_JOINTS
#undef SKREC_FIELD

const std::vector<const TypeLayout*>& all_layouts() {
  static const std::vector<const TypeLayout*> all = [] {
    std::vector<const TypeLayout*> v;
    for_each_type([&v](auto tag) { v.push_back(&layout_of<typename decltype(tag)::type>()); });
    return v;
  }();
  return all;
}

template <typename V>
V load(const unsigned char* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <typename V>
void store(unsigned char* p, V v) {
  std::memcpy(p, &v, sizeof v);
}

// Header byte offsets (docs/RECORDING.md).
constexpr std::size_t kOffMagic = 0, kOffVersion = 8, kOffDataOffset = 12, kOffSampleSize = 16,
                      kOffSampleCount = 24, kOffFingerprint = 32, kOffFlags = 40,
                      kOffLayoutSize = 44, kOffCreated = 48, kOffByteOrder = 56,
                      kOffTypeName = 64, kOffTopic = 128;
static_assert(kOffTopic + kTopicNameSize == kFixedHeaderSize, "header layout");

std::string fixed_string(const unsigned char* p, std::size_t n) {
  std::size_t len = 0;
  while (len < n && p[len] != 0) ++len;
  return std::string(reinterpret_cast<const char*>(p), len);
}

std::string printable(const unsigned char* p, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = p[i];
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      s += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      s += buf;
    }
  }
  return s;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::string first_token(const std::string& line) { return line.substr(0, line.find(' ')); }

std::string rest_tokens(const std::string& line) {
  const auto p = line.find(' ');
  return p == std::string::npos ? "" : line.substr(p + 1);
}

// Which field differs between two layout texts, for the mismatch error.
std::string layout_difference(const std::string& ours, const std::string& theirs) {
  const auto a = lines(ours), b = lines(theirs);
  for (std::size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
    if (i >= a.size()) return "field '" + first_token(b[i]) + "' is only in the file";
    if (i >= b.size()) return "field '" + first_token(a[i]) + "' is missing from the file";
    if (a[i] == b[i]) continue;
    if (first_token(a[i]) != first_token(b[i])) {
      return "from field " + std::to_string(i) + " on the fields differ: this build has '" +
             first_token(a[i]) + "', the file '" + first_token(b[i]) + "'";
    }
    return "field '" + first_token(a[i]) + "': this build has '" + rest_tokens(a[i]) +
           "' (format offset), the file '" + rest_tokens(b[i]) + "'";
  }
  return "the layouts read the same but their fingerprints differ";
}

std::int64_t unix_ns_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

}  // namespace

// ---------------------------------------------------------------------------
// Layouts
// ---------------------------------------------------------------------------

std::size_t FieldLayout::scalar_size() const {
  switch (scalar) {
    case Scalar::kU8: return 1;
    case Scalar::kI32:
    case Scalar::kU32:
    case Scalar::kF32: return 4;
    case Scalar::kI64:
    case Scalar::kU64:
    case Scalar::kF64: return 8;
  }
  return 0;
}

std::string FieldLayout::numpy_format() const {
  const char* s = "";
  switch (scalar) {
    case Scalar::kU8: s = "|u1"; break;
    case Scalar::kI32: s = "<i4"; break;
    case Scalar::kU32: s = "<u4"; break;
    case Scalar::kI64: s = "<i8"; break;
    case Scalar::kU64: s = "<u8"; break;
    case Scalar::kF32: s = "<f4"; break;
    case Scalar::kF64: s = "<f8"; break;
  }
  return count == 1 ? std::string(s) : "(" + std::to_string(count) + ",)" + s;
}

const FieldLayout* TypeLayout::field(const std::string& field_name) const {
  for (const auto& f : fields)
    if (f.name == field_name) return &f;
  return nullptr;
}

std::uint64_t TypeLayout::cycle(const void* sample) const {
  return load<std::uint64_t>(static_cast<const unsigned char*>(sample) + cycle_offset);
}

double TypeLayout::sim_time(const void* sample) const {
  return load<double>(static_cast<const unsigned char*>(sample) + sim_time_offset);
}

std::uint64_t TypeLayout::source(const void* sample) const {
  if (source_field.empty()) return 0;
  return integer(sample, *field(source_field), 0);
}

double TypeLayout::value(const void* sample, const FieldLayout& f, std::size_t i) const {
  const unsigned char* p = static_cast<const unsigned char*>(sample) + f.offset + i * f.scalar_size();
  switch (f.scalar) {
    case Scalar::kU8: return *p;
    case Scalar::kI32: return load<std::int32_t>(p);
    case Scalar::kU32: return load<std::uint32_t>(p);
    case Scalar::kI64: return static_cast<double>(load<std::int64_t>(p));
    case Scalar::kU64: return static_cast<double>(load<std::uint64_t>(p));
    case Scalar::kF32: return load<float>(p);
    case Scalar::kF64: return load<double>(p);
  }
  return 0.0;
}

std::uint64_t TypeLayout::integer(const void* sample, const FieldLayout& f, std::size_t i) const {
  const unsigned char* p = static_cast<const unsigned char*>(sample) + f.offset + i * f.scalar_size();
  switch (f.scalar) {
    case Scalar::kU8: return *p;
    case Scalar::kI32: return static_cast<std::uint64_t>(load<std::int32_t>(p));
    case Scalar::kU32: return load<std::uint32_t>(p);
    case Scalar::kI64: return static_cast<std::uint64_t>(load<std::int64_t>(p));
    case Scalar::kU64: return load<std::uint64_t>(p);
    case Scalar::kF32:
    case Scalar::kF64: break;
  }
  logic("TypeLayout::integer: field '" + f.name + "' of " + name + " is not an integer");
}

template <typename T>
const TypeLayout& layout_of() {
  static const TypeLayout layout = build(TypeTag<T>{});
  return layout;
}

#define SKINWBC_RECORDING_LAYOUT(T) template const TypeLayout& layout_of<msg::T>()
SKINWBC_RECORDING_LAYOUT(JointState);
SKINWBC_RECORDING_LAYOUT(TorqueCommand);
SKINWBC_RECORDING_LAYOUT(ReferenceSample);
SKINWBC_RECORDING_LAYOUT(SkinFrame);
SKINWBC_RECORDING_LAYOUT(SkinActivation);
SKINWBC_RECORDING_LAYOUT(ExpertActivation);
SKINWBC_RECORDING_LAYOUT(JointTorques);
SKINWBC_RECORDING_LAYOUT(ContactTorque);
SKINWBC_RECORDING_LAYOUT(ControlTerms);
SKINWBC_RECORDING_LAYOUT(ContactTruth);
SKINWBC_RECORDING_LAYOUT(Wrench);
SKINWBC_RECORDING_LAYOUT(ComponentStatus);
SKINWBC_RECORDING_LAYOUT(TrackingReport);
SKINWBC_RECORDING_LAYOUT(HumanoidTruth);
SKINWBC_RECORDING_LAYOUT(FootWrenches);
SKINWBC_RECORDING_LAYOUT(PushCommand);
SKINWBC_RECORDING_LAYOUT(DynamicsTerms);
SKINWBC_RECORDING_LAYOUT(BalanceCommand);
SKINWBC_RECORDING_LAYOUT(ContactForces);
SKINWBC_RECORDING_LAYOUT(SwapCommand);
SKINWBC_RECORDING_LAYOUT(GraphEvent);
SKINWBC_RECORDING_LAYOUT(GraphCommand);
#undef SKINWBC_RECORDING_LAYOUT

const TypeLayout* find_layout(const std::string& type_name) {
  for (const TypeLayout* l : all_layouts())
    if (l->name == type_name) return l;
  return nullptr;
}

std::string known_type_names() {
  std::string s;
  for (const TypeLayout* l : all_layouts()) s += (s.empty() ? "" : ", ") + l->name;
  return s;
}

// ---------------------------------------------------------------------------
// Writer
// ---------------------------------------------------------------------------

std::string topic_file(const std::string& dir, const std::string& topic) {
  return dir + "/" + topic + kFileExtension;
}

RecordingWriter::RecordingWriter(const std::string& path, const TypeLayout& layout,
                                 const std::string& topic, std::size_t buffer_bytes)
    : path_(path), layout_(layout) {
  if (topic.empty() || topic.size() >= kTopicNameSize) {
    throw RecordingError("file " + path + ": topic name '" + topic + "' must have 1.." +
                         std::to_string(kTopicNameSize - 1) + " characters");
  }
  if (layout.name.size() >= kTypeNameSize) logic("type name too long: " + layout.name);
  const std::size_t data_offset = (kFixedHeaderSize + layout.text.size() + 7) / 8 * 8;
  std::vector<unsigned char> header(data_offset, 0);
  std::memcpy(header.data() + kOffMagic, kMagic, sizeof kMagic);
  store(header.data() + kOffVersion, kFormatVersion);
  store(header.data() + kOffDataOffset, static_cast<std::uint32_t>(data_offset));
  store(header.data() + kOffSampleSize, static_cast<std::uint64_t>(layout.size));
  store(header.data() + kOffSampleCount, std::uint64_t{0});
  store(header.data() + kOffFingerprint, layout.fingerprint);
  store(header.data() + kOffFlags, std::uint32_t{0});
  store(header.data() + kOffLayoutSize, static_cast<std::uint32_t>(layout.text.size()));
  store(header.data() + kOffCreated, unix_ns_now());
  store(header.data() + kOffByteOrder, kByteOrderMark);
  std::memcpy(header.data() + kOffTypeName, layout.name.data(), layout.name.size());
  std::memcpy(header.data() + kOffTopic, topic.data(), topic.size());
  std::memcpy(header.data() + kFixedHeaderSize, layout.text.data(), layout.text.size());

  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw RecordingError("file " + path + ": cannot create: " + errno_text());
  try {
    write_all(header.data(), header.size(), 0);
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
  end_ = static_cast<std::int64_t>(data_offset);
  const std::size_t per = std::max<std::size_t>(1, buffer_bytes / layout.size);
  buffer_.assign(per * layout.size, 0);
}

RecordingWriter::~RecordingWriter() {
  if (fd_ < 0) return;
  try {
    close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc recording: %s\n", e.what());
  }
}

void RecordingWriter::check_type(const TypeLayout& l) const {
  if (&l != &layout_) {
    logic("file " + path_ + ": appending a " + l.name + " to a recording of " + layout_.name);
  }
}

void RecordingWriter::write_all(const void* data, std::size_t n, std::int64_t offset) {
  const auto* p = static_cast<const unsigned char*>(data);
  while (n > 0) {
    const ssize_t w = ::pwrite(fd_, p, n, static_cast<off_t>(offset));
    if (w < 0) {
      if (errno == EINTR) continue;
      throw RecordingError("file " + path_ + ": write failed: " + errno_text());
    }
    p += w;
    n -= static_cast<std::size_t>(w);
    offset += w;
  }
}

void RecordingWriter::append_raw(const void* sample) {
  if (fd_ < 0) throw RecordingError("file " + path_ + ": append after close");
  if (used_ + layout_.size > buffer_.size()) flush();
  std::memcpy(buffer_.data() + used_, sample, layout_.size);
  used_ += layout_.size;
  ++count_;
}

void RecordingWriter::flush() {
  if (fd_ < 0 || used_ == 0) return;
  write_all(buffer_.data(), used_, end_);
  end_ += static_cast<std::int64_t>(used_);
  used_ = 0;
}

void RecordingWriter::close() {
  if (fd_ < 0) return;
  const int fd = fd_;
  try {
    flush();
    // The count first: a reader that sees kFlagClosed sees the final count.
    unsigned char b[8];
    store(b, count_);
    write_all(b, 8, static_cast<std::int64_t>(kOffSampleCount));
    store(b, kFlagClosed);
    write_all(b, 4, static_cast<std::int64_t>(kOffFlags));
  } catch (...) {
    ::close(fd);
    fd_ = -1;
    throw;
  }
  fd_ = -1;
  if (::close(fd) != 0) throw RecordingError("file " + path_ + ": close failed: " + errno_text());
}

// ---------------------------------------------------------------------------
// Reader
// ---------------------------------------------------------------------------

namespace {

struct RawHeader {
  FileHeader h;
  std::uint64_t file_size = 0;
};

RawHeader parse_header(std::FILE* f, const std::string& path) {
  auto fail = [&](const std::string& what) -> void { throw RecordingError("file " + path + ": " + what); };
  RawHeader r;
  struct stat st{};
  if (fstat(fileno(f), &st) != 0) fail("cannot stat: " + errno_text());
  r.file_size = static_cast<std::uint64_t>(st.st_size);
  unsigned char b[kFixedHeaderSize] = {};
  const std::size_t got = std::fread(b, 1, sizeof b, f);
  if (got >= sizeof kMagic && std::memcmp(b, kMagic, sizeof kMagic) != 0) {
    fail("field 'magic': expected '" + printable(reinterpret_cast<const unsigned char*>(kMagic), 8) +
         "' (a skinwbc .skrec recording), got '" + printable(b, 8) + "'");
  }
  if (got < sizeof b) {
    fail("truncated header: the file has " + std::to_string(r.file_size) +
         " bytes, a header needs at least " + std::to_string(kFixedHeaderSize));
  }
  FileHeader& h = r.h;
  h.version = load<std::uint32_t>(b + kOffVersion);
  if (h.version != kFormatVersion) {
    fail("field 'version': expected " + std::to_string(kFormatVersion) + ", got " +
         std::to_string(h.version) + " (written by another version of skinwbc's recorder)");
  }
  const auto bom = load<std::uint32_t>(b + kOffByteOrder);
  if (bom != kByteOrderMark) {
    fail("field 'byte_order': expected " + hex(kByteOrderMark) + " (little-endian), got " + hex(bom));
  }
  h.data_offset = load<std::uint32_t>(b + kOffDataOffset);
  h.sample_size = load<std::uint64_t>(b + kOffSampleSize);
  h.sample_count = load<std::uint64_t>(b + kOffSampleCount);
  h.fingerprint = load<std::uint64_t>(b + kOffFingerprint);
  h.flags = load<std::uint32_t>(b + kOffFlags);
  h.layout_size = load<std::uint32_t>(b + kOffLayoutSize);
  h.created_unix_ns = load<std::int64_t>(b + kOffCreated);
  h.type_name = fixed_string(b + kOffTypeName, kTypeNameSize);
  h.topic = fixed_string(b + kOffTopic, kTopicNameSize);
  if (h.sample_size == 0) fail("field 'sample_size': expected > 0, got 0");
  if (static_cast<std::uint64_t>(h.data_offset) < kFixedHeaderSize + std::uint64_t{h.layout_size}) {
    fail("field 'data_offset': expected >= " + std::to_string(kFixedHeaderSize + h.layout_size) +
         " (header + layout text), got " + std::to_string(h.data_offset));
  }
  if (h.data_offset > r.file_size) {
    fail("truncated header: data_offset is " + std::to_string(h.data_offset) + ", the file has " +
         std::to_string(r.file_size) + " bytes");
  }
  h.layout_text.resize(h.layout_size);
  if (h.layout_size > 0 && std::fread(h.layout_text.data(), 1, h.layout_size, f) != h.layout_size)
    fail("cannot read the layout text: " + errno_text());
  return r;
}

}  // namespace

FileHeader read_header(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw RecordingError("file " + path + ": cannot open: " + errno_text());
  try {
    RawHeader r = parse_header(f, path);
    std::fclose(f);
    return r.h;
  } catch (...) {
    std::fclose(f);
    throw;
  }
}

RecordingReader::RecordingReader(const std::string& path, const TypeLayout& expected) : path_(path) {
  open(&expected);
}

RecordingReader::RecordingReader(const std::string& path) : path_(path) { open(nullptr); }

RecordingReader::RecordingReader(RecordingReader&& o) noexcept
    : path_(std::move(o.path_)),
      file_(std::exchange(o.file_, nullptr)),
      header_(std::move(o.header_)),
      layout_(o.layout_),
      count_(o.count_),
      trailing_(o.trailing_),
      read_(o.read_) {}

RecordingReader::~RecordingReader() {
  if (file_ != nullptr) std::fclose(file_);
}

void RecordingReader::fail(const std::string& what) const {
  throw RecordingError("file " + path_ + ": " + what);
}

void RecordingReader::open(const TypeLayout* expected) {
  file_ = std::fopen(path_.c_str(), "rb");
  if (file_ == nullptr) fail("cannot open: " + errno_text());
  try {
    const RawHeader raw = parse_header(file_, path_);
    header_ = raw.h;
    const FileHeader& h = header_;
    if (expected == nullptr) {
      expected = find_layout(h.type_name);
      if (expected == nullptr) {
        fail("field 'type': '" + h.type_name + "' is not a topic type of this build (known: " +
             known_type_names() + ")");
      }
    }
    if (h.type_name != expected->name)
      fail("field 'type': expected '" + expected->name + "', got '" + h.type_name + "'");
    if (h.sample_size != expected->size) {
      fail("field 'sample_size': expected " + std::to_string(expected->size) + " (sizeof(" +
           expected->name + ") in this build), got " + std::to_string(h.sample_size) +
           ": recorded with a different idl/skinwbc.idl (" +
           layout_difference(expected->text, h.layout_text) + ")");
    }
    if (h.fingerprint != expected->fingerprint) {
      fail("field 'layout_fingerprint': expected " + hex(expected->fingerprint) + ", got " +
           hex(h.fingerprint) + ": " + expected->name + " was recorded with a different idl/skinwbc.idl (" +
           layout_difference(expected->text, h.layout_text) + ")");
    }
    layout_ = expected;
    const std::uint64_t data = raw.file_size - h.data_offset;
    if (h.closed()) {
      const std::uint64_t want = h.sample_count * h.sample_size;
      if (data < want) {
        fail("field 'sample_count': the header says " + std::to_string(h.sample_count) +
             " samples (" + std::to_string(want) + " bytes of data), the file holds " +
             std::to_string(data) + " bytes (truncated: " + std::to_string(data / h.sample_size) +
             " complete samples)");
      }
      if (data > want) {
        fail("field 'sample_count': the header says " + std::to_string(h.sample_count) +
             " samples (" + std::to_string(want) + " bytes of data), the file holds " +
             std::to_string(data) + " bytes (appended to after it was closed?)");
      }
      count_ = h.sample_count;
    } else {
      count_ = data / h.sample_size;  // the writer was killed: every complete sample
      trailing_ = data % h.sample_size;
    }
    rewind();
  } catch (...) {
    std::fclose(file_);
    file_ = nullptr;
    throw;
  }
}

void RecordingReader::check_type(const TypeLayout& l) const {
  if (&l != layout_) logic("file " + path_ + ": reading a " + l.name + " from a recording of " + layout_->name);
}

bool RecordingReader::next_raw(void* out) {
  if (read_ >= count_) return false;
  if (std::fread(out, 1, header_.sample_size, file_) != header_.sample_size) {
    fail("read failed at sample " + std::to_string(read_) + " of " + std::to_string(count_) +
         (std::ferror(file_) ? ": " + errno_text() : std::string(" (the file shrank while open)")));
  }
  ++read_;
  return true;
}

void RecordingReader::rewind() {
  if (std::fseek(file_, static_cast<long>(header_.data_offset), SEEK_SET) != 0)
    fail("cannot seek to the samples: " + errno_text());
  read_ = 0;
}

// ---------------------------------------------------------------------------
// CycleTracker
// ---------------------------------------------------------------------------

CycleTracker::Verdict CycleTracker::observe(std::uint64_t source, std::uint64_t cycle) {
  std::size_t i = 0;
  while (i < used_ && src_[i].id != source) ++i;
  if (i == used_ && used_ == kMaxSources) i = kMaxSources - 1;  // overflow: tracked together
  if (i == used_) {
    src_[used_++] = Source{source, cycle};
    if (used_ == 1 || cycle < first_) first_ = cycle;
    if (used_ == 1 || cycle > last_) last_ = cycle;
    return Verdict::kFirst;
  }
  Source& s = src_[i];
  const std::uint64_t prev = s.last;
  s.last = cycle;
  if (cycle > last_) last_ = cycle;
  if (cycle < first_) first_ = cycle;
  if (cycle == prev) {
    ++duplicates_;
    return Verdict::kDuplicate;
  }
  if (cycle == prev + 1) return Verdict::kNext;
  if (cycle > prev) {
    gaps_ += cycle - prev - 1;
    return Verdict::kGap;
  }
  ++backwards_;
  return Verdict::kBackwards;
}

// ---------------------------------------------------------------------------
// Manifest
// ---------------------------------------------------------------------------

const TopicSummary* RunManifest::topic(const std::string& name) const {
  for (const auto& t : topics)
    if (t.topic == name) return &t;
  return nullptr;
}

void write_manifest(const std::string& dir, const RunManifest& m) {
  const std::string path = dir + "/" + kManifestName;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream os(tmp);
    if (!os) throw RecordingError("file " + tmp + ": cannot open for writing");
    os << "skinwbc-run " << kFormatVersion << '\n'
       << "# skinwbc recording manifest (docs/RECORDING.md): one <topic>.skrec file per topic line;\n"
       << "# gaps = cycles lost by cycle index, duplicates = re-sent samples skipped,\n"
       << "# dropped = lost in the recorder's queue (counted in gaps too)\n"
       << "graph " << m.graph << '\n'
       << "component " << m.component << '\n'
       << "started_unix_ns " << m.started_unix_ns << '\n'
       << "stopped_unix_ns " << m.stopped_unix_ns << '\n';
    for (const auto& t : m.topics) {
      os << "topic " << t.topic << " type " << t.type << " file " << t.file << " samples " << t.samples
         << " first_cycle " << t.first_cycle << " last_cycle " << t.last_cycle << " gaps " << t.gaps
         << " duplicates " << t.duplicates << " backwards " << t.backwards << " dropped "
         << t.dropped << " per_cycle " << (t.per_cycle ? 1 : 0) << '\n';
    }
    os.flush();
    if (!os) throw RecordingError("file " + tmp + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw RecordingError("file " + path + ": cannot replace with " + tmp + ": " + errno_text());
}

RunManifest read_manifest(const std::string& dir) {
  const std::string path = dir + "/" + kManifestName;
  std::ifstream in(path);
  if (!in) throw RecordingError("file " + path + ": cannot open for reading");
  RunManifest m;
  int line_no = 0;
  auto fail = [&](const std::string& what) -> void {
    throw RecordingError("file " + path + ", line " + std::to_string(line_no) + ": " + what);
  };
  auto number = [&](const std::string& key, const std::string& v) {
    std::uint64_t x = 0;
    const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
    if (r.ec != std::errc() || r.ptr != v.data() + v.size())
      fail("'" + key + "': expected a non-negative integer, got '" + v + "'");
    return x;
  };
  bool header = false;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const std::string key = first_token(line), value = rest_tokens(line);
    if (!header) {
      if (key != "skinwbc-run") fail("expected 'skinwbc-run " + std::to_string(kFormatVersion) + "', got '" + line + "'");
      if (number("skinwbc-run", value) != kFormatVersion)
        fail("version " + value + " not supported (expected " + std::to_string(kFormatVersion) + ")");
      header = true;
    } else if (key == "graph") {
      m.graph = value;
    } else if (key == "component") {
      m.component = value;
    } else if (key == "started_unix_ns") {
      m.started_unix_ns = static_cast<std::int64_t>(number(key, value));
    } else if (key == "stopped_unix_ns") {
      m.stopped_unix_ns = static_cast<std::int64_t>(number(key, value));
    } else if (key == "topic") {
      std::istringstream ts(value);
      TopicSummary t;
      ts >> t.topic;
      for (std::string k, v; ts >> k;) {
        if (!(ts >> v)) fail("'" + k + "' has no value");
        if (k == "type") t.type = v;
        else if (k == "file") t.file = v;
        else if (k == "samples") t.samples = number(k, v);
        else if (k == "first_cycle") t.first_cycle = number(k, v);
        else if (k == "last_cycle") t.last_cycle = number(k, v);
        else if (k == "gaps") t.gaps = number(k, v);
        else if (k == "duplicates") t.duplicates = number(k, v);
        else if (k == "backwards") t.backwards = number(k, v);
        else if (k == "dropped") t.dropped = number(k, v);
        else if (k == "per_cycle") t.per_cycle = number(k, v) != 0;
        else fail("unknown topic key '" + k + "'");
      }
      if (t.topic.empty() || t.type.empty() || t.file.empty())
        fail("a topic line needs a name, 'type' and 'file'");
      m.topics.push_back(t);
    } else {
      fail("unknown key '" + key + "'");
    }
  }
  if (!header) throw RecordingError("file " + path + ": empty (expected 'skinwbc-run " + std::to_string(kFormatVersion) + "')");
  return m;
}

// ---------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------

std::vector<std::string> csv_columns(const TypeLayout& layout, const std::vector<std::size_t>& counts) {
  if (counts.size() != layout.fields.size()) {
    logic("csv_columns: " + std::to_string(counts.size()) + " counts for the " +
          std::to_string(layout.fields.size()) + " fields of " + layout.name);
  }
  std::vector<std::string> cols;
  for (std::size_t k = 0; k < layout.fields.size(); ++k) {
    const FieldLayout& f = layout.fields[k];
    if (f.count == 1 || f.text) {
      cols.push_back(f.name);
      continue;
    }
    for (std::size_t i = 0; i < counts[k]; ++i) cols.push_back(f.name + "_" + std::to_string(i));
  }
  return cols;
}

std::vector<std::size_t> csv_counts(RecordingReader& r) {
  const TypeLayout& l = r.layout();
  std::vector<std::size_t> counts;
  std::vector<const FieldLayout*> by;
  for (const auto& f : l.fields) {
    counts.push_back(f.count_field.empty() ? f.count : 0);
    by.push_back(f.count_field.empty() ? nullptr : l.field(f.count_field));
  }
  std::vector<unsigned char> s(l.size);
  r.rewind();
  while (r.next_raw(s.data())) {
    for (std::size_t k = 0; k < counts.size(); ++k) {
      if (by[k] == nullptr) continue;
      const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(l.integer(s.data(), *by[k], 0), l.fields[k].count));
      counts[k] = std::max(counts[k], n);
    }
  }
  r.rewind();
  return counts;
}

namespace {

template <typename V>
void append_number(std::string& row, V v) {
  char buf[40];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  row.append(buf, res.ptr);
}

void append_element(std::string& row, const unsigned char* p, Scalar s) {
  switch (s) {
    case Scalar::kU8: append_number(row, static_cast<unsigned>(*p)); break;
    case Scalar::kI32: append_number(row, load<std::int32_t>(p)); break;
    case Scalar::kU32: append_number(row, load<std::uint32_t>(p)); break;
    case Scalar::kI64: append_number(row, load<std::int64_t>(p)); break;
    case Scalar::kU64: append_number(row, load<std::uint64_t>(p)); break;
    case Scalar::kF32: append_number(row, load<float>(p)); break;  // shortest round trip
    case Scalar::kF64: append_number(row, load<double>(p)); break;
  }
}

void append_text(std::string& row, const unsigned char* p, std::size_t n) {
  const std::string s = fixed_string(p, n);
  if (s.find_first_of(",\"\n\r") == std::string::npos) {
    row += s;
    return;
  }
  row += '"';
  for (char c : s) {
    if (c == '"') row += '"';
    row += c;
  }
  row += '"';
}

}  // namespace

std::uint64_t write_csv(RecordingReader& r, std::ostream& out) {
  const TypeLayout& l = r.layout();
  const auto counts = csv_counts(r);
  const auto cols = csv_columns(l, counts);
  std::string row;
  for (std::size_t i = 0; i < cols.size(); ++i) row += (i ? "," : "") + cols[i];
  row += '\n';
  out << row;
  std::vector<unsigned char> s(l.size);
  std::uint64_t rows = 0;
  while (r.next_raw(s.data())) {
    row.clear();
    bool first = true;
    for (std::size_t k = 0; k < l.fields.size(); ++k) {
      const FieldLayout& f = l.fields[k];
      const unsigned char* p = s.data() + f.offset;
      if (f.text) {
        if (!first) row += ',';
        first = false;
        append_text(row, p, f.count);
        continue;
      }
      const std::size_t n = f.count == 1 ? 1 : counts[k];
      for (std::size_t i = 0; i < n; ++i) {
        if (!first) row += ',';
        first = false;
        append_element(row, p + i * f.scalar_size(), f.scalar);
      }
    }
    row += '\n';
    out << row;
    ++rows;
  }
  r.rewind();
  if (!out) throw RecordingError("file " + r.path() + ": writing the CSV failed");
  return rows;
}

}  // namespace skinwbc::recording
