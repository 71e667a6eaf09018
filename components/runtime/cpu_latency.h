#pragma once
/// @file
/// A real-time node's request that the CPUs wake from idle at once: a PM QoS
/// CPU-latency request on /dev/cpu_dma_latency (the kernel's
/// Documentation/power/pm_qos_interface.rst), held for as long as the file
/// stays open, as cyclictest holds one for its measurement.
///
/// With a limit of 0 µs the idle governor picks only its polling state: an
/// idle CPU spins instead of halting. On bare metal that keeps it out of the
/// deep C-states whose exit costs tens to hundreds of microseconds. In a VM
/// a halt is an exit to the hypervisor, which may give the physical CPU to
/// another guest; waking the vCPU then waits for the host's scheduler. On
/// the 2-vCPU development VM (docs/PERFORMANCE.md, "Idle CPUs that halt")
/// the real-time arm graph's 30 s runs at 1 kHz missed 596–3 220 cycles
/// with the CPUs halting and 38–73 with the request held, and the stall
/// probe's FIFO 99 thread on the sim's CPU woke over 0.3 ms late 395–1 833
/// times against 4–15.
///
/// The kernel drops the request when the file is closed, by the process's
/// exit too, so a SIGKILLed node leaves nothing behind. The limit is the
/// least of all open requests: the graph's nodes agree on 0.
#include <cstdint>

namespace skinwbc::runtime {

/// The kernel's current CPU-latency limit, µs (the least open request, or
/// its default of 2 000 000 000 when none is open); -1 if it cannot be read
/// (no /dev/cpu_dma_latency, or not permitted: the file is root's).
std::int64_t cpu_latency_limit_us();

/// One CPU-latency request, held from construction until destruction or
/// release(). Move-only.
class CpuLatencyRequest {
 public:
  CpuLatencyRequest() = default;
  /// Requests `max_us` (>= 0). held() says whether the kernel took it;
  /// error() is the errno if not.
  explicit CpuLatencyRequest(std::int32_t max_us);
  ~CpuLatencyRequest() { release(); }
  CpuLatencyRequest(CpuLatencyRequest&& o) noexcept : fd_(o.fd_), error_(o.error_) { o.fd_ = -1; }
  CpuLatencyRequest& operator=(CpuLatencyRequest&& o) noexcept;
  CpuLatencyRequest(const CpuLatencyRequest&) = delete;
  CpuLatencyRequest& operator=(const CpuLatencyRequest&) = delete;

  bool held() const { return fd_ >= 0; }
  int error() const { return error_; }
  /// Gives the request up (the file closed); nothing if none is held.
  void release();

 private:
  int fd_ = -1;
  int error_ = 0;
};

}  // namespace skinwbc::runtime
