#pragma once
/// @file
/// A writer whose write() never blocks the caller on DDS.
///
/// Fast DDS 2.9.1 sends on the calling thread, and a peer SIGKILLed while it
/// held one of Fast DDS's interprocess locks (shared-memory port, data
/// sharing notification) makes the next send to it wait ~1 s for the lock —
/// or throw "Interprocess mutex timeout when locking" (measured: about one
/// kill in ten in tests/integration/watchdog_test.cc). The process that
/// plays the hardware must keep its cycle and its watchdog through that, so
/// it hands samples to this writer: the caller copies the sample into a
/// preallocated ring (a short uncontended lock, no allocation) and one
/// thread of its own does the DDS write. If that thread is stuck the ring
/// keeps the newest `Capacity` samples and counts what it dropped.

#include <algorithm>
#include <array>
#include <chrono>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "components/runtime/dds.h"

namespace skinwbc::runtime {

template <typename T, std::size_t Capacity = 64>
class AsyncWriter {
 public:
  AsyncWriter(Participant& p, const std::string& topic_name, const char* qos_profile)
      : writer_(p, topic_name, qos_profile), thread_([this] { run(); }) {}
  ~AsyncWriter() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }
  AsyncWriter(const AsyncWriter&) = delete;
  AsyncWriter& operator=(const AsyncWriter&) = delete;

  const std::string& topic_name() const { return writer_.topic_name(); }
  int matched() const { return writer_.matched(); }
  /// Block until `count` readers matched on this writer's side (what a
  /// first write needs: a sample written before that is lost).
  bool wait_matched(int count, std::chrono::milliseconds timeout) { return writer_.wait_matched(count, timeout); }

  /// Queue `sample` for writing; never waits for DDS.
  void write(const T& sample) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (count_ == Capacity) {  // the sender is stuck: keep the newest
        head_ = (head_ + 1) % Capacity;
        --count_;
        dropped_.fetch_add(1, std::memory_order_relaxed);
      }
      ring_[(head_ + count_) % Capacity] = sample;
      ++count_;
    }
    cv_.notify_one();
  }
  /// Wait (bounded) until the queue is empty and every reader acknowledged.
  bool flush(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    {
      std::unique_lock<std::mutex> lock(mu_);
      if (!idle_cv_.wait_until(lock, deadline, [this] { return count_ == 0 && !busy_; })) {
        return false;
      }
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    return writer_.flush(std::max(left, std::chrono::milliseconds(1)));
  }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  std::uint64_t failed() const { return failed_.load(std::memory_order_relaxed); }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      cv_.wait(lock, [this] { return stop_ || count_ > 0; });
      if (count_ == 0 && stop_) return;
      out_ = ring_[head_];
      head_ = (head_ + 1) % Capacity;
      --count_;
      busy_ = true;
      lock.unlock();
      if (!writer_.write(out_)) failed_.fetch_add(1, std::memory_order_relaxed);
      lock.lock();
      busy_ = false;
      if (count_ == 0) idle_cv_.notify_all();
    }
  }

  Writer<T> writer_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::condition_variable idle_cv_;
  std::array<T, Capacity> ring_{};
  T out_{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  bool stop_ = false;
  bool busy_ = false;
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> failed_{0};
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace skinwbc::runtime
