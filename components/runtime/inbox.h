#pragma once
/// @file
/// A reader served by a thread of its own: the consumer never calls into
/// DDS.
///
/// Even take() can wait ~1 s in Fast DDS 2.9.1 when the writer's process was
/// SIGKILLed holding an interprocess lock (the reader's own ACKNACK to it
/// holds the reader's mutex meanwhile). A loop that must keep its cycle —
/// the sim playing the hardware, whose watchdog must fire on time precisely
/// when a controller died — reads through an Inbox: Fast DDS's receive
/// thread takes samples as they arrive (a listener, so no extra thread wake
/// on the critical path), stamps their arrival (CLOCK_MONOTONIC), and queues
/// them in a preallocated ring; the loop waits on a condition variable with
/// its own deadline.

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>

#include "components/runtime/clock.h"
#include "components/runtime/dds.h"

namespace skinwbc::runtime {

template <typename T, std::size_t Capacity = 16>
class Inbox : private dds::DataReaderListener {
 public:
  Inbox(Participant& p, const std::string& topic_name, const char* qos_profile)
      : reader_(p, topic_name, qos_profile) {
    // Create an Inbox before its peers match (as every node does): a sample
    // that arrives between this drain and set_listener() is only taken with
    // the next one. The drain runs before the listener exists because Fast
    // DDS calls the listener holding the reader's mutex: draining from here
    // under a lock of ours while the listener waited for it deadlocked.
    drain();
    reader_.set_listener(this);
  }
  // The reader goes first: a callback still running in Fast DDS's receive
  // thread would otherwise use the ring and mutexes after they are gone.
  ~Inbox() override { reader_.close(); }
  Inbox(const Inbox&) = delete;
  Inbox& operator=(const Inbox&) = delete;

  const std::string& topic_name() const { return reader_.topic_name(); }
  int matched() const { return reader_.matched(); }

  /// Block until a sample is queued or `deadline_ns` (CLOCK_MONOTONIC)
  /// passes; true if one is queued.
  bool wait_until(std::int64_t deadline_ns) {
    std::unique_lock<std::mutex> lock(mu_);
    while (count_ == 0) {
      const std::int64_t now = monotonic_ns();
      if (now >= deadline_ns) return false;
      cv_.wait_for(lock, std::chrono::nanoseconds(deadline_ns - now));
    }
    return true;
  }
  /// Pop the oldest queued sample and the time it arrived; false if none.
  bool take(T& out, std::int64_t& arrival_ns) {
    std::lock_guard<std::mutex> lock(mu_);
    if (count_ == 0) return false;
    out = ring_[head_].sample;
    arrival_ns = ring_[head_].arrival_ns;
    head_ = (head_ + 1) % Capacity;
    --count_;
    return true;
  }
  /// Same, without the arrival time.
  bool take(T& out) {
    std::int64_t arrival = 0;
    return take(out, arrival);
  }
  /// No more callbacks; what DDS still holds is queued now (in order: a
  /// callback in flight holds the reader's mutex until it is done). For a
  /// consumer that must get every sample before it closes (a recorder).
  void stop_listening() {
    reader_.set_listener(nullptr);
    drain();
  }
  /// Samples dropped because the consumer fell `Capacity` behind.
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  struct Entry {
    T sample{};
    std::int64_t arrival_ns = 0;
  };

  void on_data_available(dds::DataReader*) override { drain(); }

  // Called from the constructor (no listener yet) or from the listener,
  // which Fast DDS serialises by the reader's mutex: never concurrently.
  void drain() {
    while (reader_.take(scratch_)) {
      const std::int64_t now = monotonic_ns();
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (count_ == Capacity) {
          head_ = (head_ + 1) % Capacity;
          --count_;
          dropped_.fetch_add(1, std::memory_order_relaxed);
        }
        Entry& e = ring_[(head_ + count_) % Capacity];
        e.sample = scratch_;
        e.arrival_ns = now;
        ++count_;
      }
      cv_.notify_one();
    }
  }

  Reader<T> reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::array<Entry, Capacity> ring_{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  T scratch_{};
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace skinwbc::runtime
