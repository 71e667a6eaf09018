#pragma once
/// @file
/// One topic into one recording file: what `skinwbc_record` and `skinwbc
/// record` both run per topic.
///
/// The topic is read through a runtime::Inbox (Fast DDS's receive thread
/// copies each sample into a preallocated ring and returns: file I/O never
/// runs in a DDS callback), drained by the caller's own thread into a
/// RecordingWriter. A CycleTracker per source skips re-sent cycles (the
/// sim's lock-step re-send) and counts the lost ones as gaps.
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "components/recorder/recording.h"
#include "components/runtime/inbox.h"
#include "components/runtime/types.h"

namespace skinwbc::recording {

/// 2048 samples: two seconds of a 1 kHz topic between two drains before the
/// ring drops the oldest (counted as dropped, and as gaps).
inline constexpr std::size_t kRecorderInbox = 2048;

/// Topic names of letters, digits, '_', '-', '.': they name files.
inline bool valid_topic_name(const std::string& t) {
  if (t.empty() || t.size() >= kTopicNameSize) return false;
  for (char c : t) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

/// Periodic reports on the status QoS (transient local), the event log on
/// the events QoS, everything else per-cycle control data.
template <typename T>
const char* default_profile() {
  if constexpr (std::is_same_v<T, msg::ComponentStatus> || std::is_same_v<T, msg::TrackingReport>)
    return runtime::qos::kStatus;
  else if constexpr (std::is_same_v<T, msg::GraphEvent> || std::is_same_v<T, msg::GraphCommand> ||
                     std::is_same_v<T, msg::SwapCommand>)
    return runtime::qos::kEvents;
  else
    return runtime::qos::kControl;
}

class TopicRecorder {
 public:
  virtual ~TopicRecorder() = default;
  virtual int matched() const = 0;
  /// Everything queued into the file; returns how many samples were
  /// written, and the newest written cycle and sim time if asked.
  virtual std::size_t drain(std::uint64_t* newest_cycle = nullptr, double* newest_time = nullptr) = 0;
  virtual void flush() = 0;
  /// Stop reading, write what is queued, close the file.
  virtual void finish() = 0;
  virtual TopicSummary summary() const = 0;
  virtual std::uint64_t gaps() const = 0;
};

template <typename T>
class TypedRecorder final : public TopicRecorder {
 public:
  TypedRecorder(runtime::Participant& p, const std::string& topic, const char* profile, const std::string& dir)
      : layout_(layout_of<T>()),
        topic_(topic),
        file_(topic_file(dir, topic), layout_, topic),
        inbox_(std::make_unique<runtime::Inbox<T, kRecorderInbox>>(p, topic, profile)) {}

  int matched() const override { return inbox_ ? inbox_->matched() : 0; }
  std::size_t drain(std::uint64_t* newest_cycle, double* newest_time) override {
    if (!inbox_) return 0;
    std::size_t n = 0;
    while (inbox_->take(*sample_)) {
      const std::uint64_t cycle = sample_->cycle();
      if (layout_.per_cycle) {
        if (tracker_.observe(layout_.source(sample_.get()), cycle) == CycleTracker::Verdict::kDuplicate)
          continue;  // a re-send
      } else {
        range_.observe(0, cycle);  // first/last only
      }
      file_.append(*sample_);
      if (newest_cycle) *newest_cycle = cycle;
      if (newest_time) *newest_time = sample_->sim_time();
      ++n;
    }
    return n;
  }
  void flush() override { file_.flush(); }
  void finish() override {
    if (inbox_) inbox_->stop_listening();
    drain(nullptr, nullptr);
    dropped_ = inbox_ ? inbox_->dropped() : dropped_;
    inbox_.reset();  // deletes the reader: no callback runs after this
    file_.close();
  }
  TopicSummary summary() const override {
    TopicSummary s;
    s.topic = topic_;
    s.type = layout_.name;
    s.file = topic_ + kFileExtension;
    s.samples = file_.count();
    const auto& t = layout_.per_cycle ? tracker_ : range_;
    s.first_cycle = t.any() ? t.first_cycle() : 0;
    s.last_cycle = t.any() ? t.last_cycle() : 0;
    s.per_cycle = layout_.per_cycle;
    if (layout_.per_cycle) {
      s.gaps = tracker_.gaps();
      s.duplicates = tracker_.duplicates();
      s.backwards = tracker_.backwards();
    }
    s.dropped = inbox_ ? inbox_->dropped() : dropped_;
    return s;
  }
  std::uint64_t gaps() const override { return layout_.per_cycle ? tracker_.gaps() : 0; }

 private:
  const TypeLayout& layout_;
  std::string topic_;
  RecordingWriter file_;
  std::unique_ptr<runtime::Inbox<T, kRecorderInbox>> inbox_;
  CycleTracker tracker_, range_;
  std::uint64_t dropped_ = 0;
  std::unique_ptr<T> sample_ = std::make_unique<T>();  // DynamicsTerms is 16 kB
};

/// The recorder of `topic` with type `type` (a recording layout's name, which
/// is the DDS type name); nullptr if the type is not known. `profile`: the
/// reader's QoS, nullptr for default_profile<T>().
inline std::unique_ptr<TopicRecorder> make_topic_recorder(runtime::Participant& p, const std::string& topic,
                                                          const std::string& type, const char* profile,
                                                          const std::string& dir) {
  std::unique_ptr<TopicRecorder> r;
  for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    if (r != nullptr || type != layout_of<T>().name) return;
    if (layout_of<T>().name != runtime::MsgTraits<T>::kName)
      throw std::logic_error("recording layout " + type + " is for DDS type " + runtime::MsgTraits<T>::kName);
    r = std::make_unique<TypedRecorder<T>>(p, topic, profile ? profile : default_profile<T>(), dir);
  });
  return r;
}

}  // namespace skinwbc::recording
