#include "components/runtime/thread_roles.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/futex.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace skinwbc::runtime {

const char* to_string(ThreadRole r) {
  switch (r) {
    case ThreadRole::kUnknown: return "unknown";
    case ThreadRole::kOther: return "other";
    case ThreadRole::kUntimedWait: return "untimed wait";
    case ThreadRole::kUserDataReceiver: return "user-data receiver";
    case ThreadRole::kDiscoveryReceiver: return "discovery receiver";
  }
  return "unknown";
}

namespace {

bool is_receive_call(long nr) {
  // Fast DDS 2.9's UDP receivers wait in asio's receive_from: recvfrom on
  // x86-64; recvmsg and recvmmsg in case another build uses those.
  return nr == SYS_recvfrom || nr == SYS_recvmsg || nr == SYS_recvmmsg;
}

/// The local port of UDP socket `fd`, or -1 if it is not one.
int udp_port(int fd) {
  int type = 0;
  socklen_t len = sizeof type;
  if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) return -1;
  sockaddr_storage addr{};
  len = sizeof addr;
  if (getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return -1;
  if (addr.ss_family == AF_INET) return ntohs(reinterpret_cast<const sockaddr_in*>(&addr)->sin_port);
  if (addr.ss_family == AF_INET6) return ntohs(reinterpret_cast<const sockaddr_in6*>(&addr)->sin6_port);
  return -1;
}

}  // namespace

ThreadRole thread_role(pid_t tid, const std::uint16_t* user_ports, std::size_t n) {
  char path[64];
  std::snprintf(path, sizeof path, "/proc/self/task/%d/syscall", static_cast<int>(tid));
  const int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return ThreadRole::kUnknown;
  // "<nr> <arg0> ... <arg5> <sp> <pc>", or "running", or "-1 <sp> <pc>"
  // (blocked outside a syscall). proc(5).
  char text[256];
  const ssize_t len = read(fd, text, sizeof text - 1);
  close(fd);
  if (len <= 0) return ThreadRole::kUnknown;
  text[len] = '\0';
  char* end = nullptr;
  const long nr = std::strtol(text, &end, 10);
  if (end == text || nr < 0) return ThreadRole::kUnknown;
  unsigned long args[4] = {};
  const char* at = end;
  for (auto& a : args) {
    char* next = nullptr;
    a = std::strtoul(at, &next, 16);
    if (next == at) return ThreadRole::kOther;
    at = next;
  }
  if (nr == SYS_futex) {
    // futex(uaddr, op, val, timeout, ...): a wait with no timeout, on a
    // futex of this process's own (a condition variable). A shared one is
    // another process's too: the shared-memory transport's ports.
    const unsigned long cmd = args[1] & ~static_cast<unsigned long>(FUTEX_PRIVATE_FLAG | FUTEX_CLOCK_REALTIME);
    const bool wait = cmd == FUTEX_WAIT || cmd == FUTEX_WAIT_BITSET;
    const bool own = (args[1] & FUTEX_PRIVATE_FLAG) != 0;
    return wait && own && args[3] == 0 ? ThreadRole::kUntimedWait : ThreadRole::kOther;
  }
  if (!is_receive_call(nr)) return ThreadRole::kOther;
  const unsigned long sock = args[0];
  const int port = udp_port(static_cast<int>(sock));
  if (port < 0) return ThreadRole::kOther;
  if (n == 0) return ThreadRole::kUserDataReceiver;
  for (std::size_t i = 0; i < n; ++i) {
    if (user_ports[i] == port) return ThreadRole::kUserDataReceiver;
  }
  return ThreadRole::kDiscoveryReceiver;
}

std::vector<pid_t> current_threads() {
  std::vector<pid_t> out;
  const int fd = open("/proc/self/task", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return out;
  alignas(8) char buf[4096];
  out.resize(64);
  for (;;) {
    const long n = list_threads(fd, buf, sizeof buf, out.data(), out.size());
    if (n < 0) {
      out.clear();
      break;
    }
    if (static_cast<std::size_t>(n) <= out.size()) {
      out.resize(static_cast<std::size_t>(n));
      break;
    }
    out.resize(static_cast<std::size_t>(n) + 16);
  }
  close(fd);
  return out;
}

long list_threads(int task_fd, char* buf, std::size_t buf_size, pid_t* tids, std::size_t capacity) {
  if (task_fd < 0 || lseek(task_fd, 0, SEEK_SET) != 0) return -1;
  long count = 0;
  for (;;) {
    const ssize_t got = getdents64(task_fd, buf, buf_size);
    if (got < 0) return -1;
    if (got == 0) break;
    for (ssize_t off = 0; off < got;) {
      const auto* e = reinterpret_cast<const dirent64*>(buf + off);
      off += e->d_reclen;
      if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;  // "." and ".."
      if (static_cast<std::size_t>(count) < capacity) {
        tids[count] = static_cast<pid_t>(std::strtol(e->d_name, nullptr, 10));
      }
      ++count;
    }
  }
  return count;
}

}  // namespace skinwbc::runtime
