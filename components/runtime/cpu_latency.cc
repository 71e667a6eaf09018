#include "components/runtime/cpu_latency.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>

namespace skinwbc::runtime {
namespace {
constexpr const char* kPath = "/dev/cpu_dma_latency";
}

std::int64_t cpu_latency_limit_us() {
  const int fd = open(kPath, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  std::int32_t v = 0;
  const ssize_t n = read(fd, &v, sizeof v);
  close(fd);
  return n == static_cast<ssize_t>(sizeof v) ? v : -1;
}

CpuLatencyRequest::CpuLatencyRequest(std::int32_t max_us) {
  if (max_us < 0) {
    error_ = EINVAL;
    return;
  }
  // The request is made by the write and lives as long as this descriptor
  // (pm_qos_interface.rst); O_CLOEXEC keeps it out of spawned children.
  fd_ = open(kPath, O_WRONLY | O_CLOEXEC);
  if (fd_ < 0) {
    error_ = errno;
    return;
  }
  if (write(fd_, &max_us, sizeof max_us) != static_cast<ssize_t>(sizeof max_us)) {
    error_ = errno;
    close(fd_);
    fd_ = -1;
  }
}

CpuLatencyRequest& CpuLatencyRequest::operator=(CpuLatencyRequest&& o) noexcept {
  if (this != &o) {
    release();
    fd_ = o.fd_;
    error_ = o.error_;
    o.fd_ = -1;
  }
  return *this;
}

void CpuLatencyRequest::release() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

}  // namespace skinwbc::runtime
