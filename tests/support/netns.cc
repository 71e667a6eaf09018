#include "tests/support/netns.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace skinwbc::test {

namespace {

constexpr const char* kPrefix = "skwmh";  // every namespace this library makes

// The removal script of the live NetnsHosts, for the signal handler: a
// fixed buffer filled at construction, since a handler may not allocate.
char g_cleanup_script[8192] = {0};
struct sigaction g_previous[3];
constexpr int kSignals[3] = {SIGINT, SIGTERM, SIGHUP};

void on_signal(int sig) {
  if (g_cleanup_script[0] != 0) {
    const pid_t pid = fork();  // fork, execl and waitpid are async-signal-safe
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", g_cleanup_script, static_cast<char*>(nullptr));
      _exit(127);
    }
    if (pid > 0) {
      int st = 0;
      waitpid(pid, &st, 0);
    }
    g_cleanup_script[0] = 0;
  }
  signal(sig, SIG_DFL);
  raise(sig);
}

std::string run_or_throw(const std::string& command) {
  std::string out;
  const int rc = shell(command, out);
  if (rc != 0) {
    throw std::runtime_error("`" + command + "` failed (exit " + std::to_string(rc) + "): " + out);
  }
  return out;
}

/// The script that kills what runs in `namespaces` and deletes them.
std::string removal_script(const std::vector<std::string>& namespaces) {
  std::string s;
  for (const auto& n : namespaces) {
    s += "for p in $(ip netns pids " + n + " 2>/dev/null); do kill -9 $p 2>/dev/null; done; ";
  }
  for (const auto& n : namespaces) s += "ip netns del " + n + " 2>/dev/null; ";
  return s + "true";
}

/// Remove namespaces an earlier run of this library left (its pid is gone).
void remove_stale() {
  std::string out;
  if (shell("ip netns list", out) != 0) return;
  std::istringstream in(out);
  std::string line;
  std::vector<std::string> stale;
  while (std::getline(in, line)) {
    const std::string name = line.substr(0, line.find(' '));
    if (name.rfind(kPrefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + std::strlen(kPrefix), nullptr, 10);
    if (pid > 0 && kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) stale.push_back(name);
  }
  if (!stale.empty()) shell(removal_script(stale), out);
}

}  // namespace

int shell(const std::string& command, std::string& output) {
  output.clear();
  FILE* f = popen(("(" + command + ") 2>&1").c_str(), "r");
  if (f == nullptr) return -1;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), f)) > 0) output.append(buf.data(), n);
  const int st = pclose(f);
  if (WIFEXITED(st)) return WEXITSTATUS(st);
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  return -1;
}

std::string NetnsHosts::unavailable_reason() {
  static std::once_flag once;
  static std::string reason;
  std::call_once(once, [] {
    if (geteuid() != 0) {
      reason = "network namespaces need root (euid " + std::to_string(geteuid()) + ")";
      return;
    }
    std::string out;
    if (shell("ip -V", out) != 0) {
      reason = "iproute2's `ip` is not available: " + out;
      return;
    }
    const std::string probe = std::string(kPrefix) + std::to_string(getpid()) + "probe";
    if (shell("ip netns add " + probe, out) != 0) {
      reason = "`ip netns add` refused: " + out;
      return;
    }
    shell("ip netns del " + probe, out);
  });
  return reason;
}

NetnsHosts::NetnsHosts(int n) {
  if (n < 1 || n > 200) throw std::invalid_argument("NetnsHosts: 1..200 hosts, got " + std::to_string(n));
  remove_stale();
  const pid_t self = getpid();
  prefix_ = std::string(kPrefix) + std::to_string(self);
  bridge_ = prefix_ + "br";
  // 10.213.X.0/24 with X from the pid: two test processes at once get
  // different subnets (their namespaces could not reach each other anyway).
  const int subnet = static_cast<int>(self % 250) + 1;
  std::vector<std::string> all{bridge_};
  for (int i = 1; i <= n; ++i) {
    Host h;
    h.name = "h" + std::to_string(i);
    h.netns = prefix_ + h.name;
    h.address = "10.213." + std::to_string(subnet) + "." + std::to_string(i);
    hosts_.push_back(h);
    all.push_back(h.netns);
  }
  // Ready for a signal from the first namespace made on.
  const std::string script = removal_script(all);
  if (script.size() >= sizeof g_cleanup_script) throw std::runtime_error("NetnsHosts: too many hosts");
  std::memcpy(g_cleanup_script, script.c_str(), script.size() + 1);
  for (int i = 0; i < 3; ++i) {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(kSignals[i], &sa, &g_previous[i]);
  }
  try {
    run_or_throw("ip netns add " + bridge_);
    run_or_throw("ip -n " + bridge_ + " link set lo up");
    run_or_throw("ip -n " + bridge_ + " link add br0 type bridge");
    run_or_throw("ip -n " + bridge_ + " link set br0 up");
    for (std::size_t i = 0; i < hosts_.size(); ++i) {
      const Host& h = hosts_[i];
      const std::string port = "p" + h.name;
      run_or_throw("ip netns add " + h.netns);
      run_or_throw("ip -n " + h.netns + " link set lo up");
      // Both ends made in the namespaces directly: never in the root one.
      run_or_throw("ip -n " + h.netns + " link add eth0 type veth peer name " + port + " netns " +
                   bridge_);
      run_or_throw("ip -n " + h.netns + " addr add " + h.address + "/24 dev eth0");
      run_or_throw("ip -n " + h.netns + " link set eth0 up");
      run_or_throw("ip -n " + bridge_ + " link set " + port + " master br0");
      run_or_throw("ip -n " + bridge_ + " link set " + port + " up");
    }
    // Every eth0 has carrier before anything runs there: Fast DDS 2.9 lists
    // only running interfaces (IPFinder), for its interface whitelist and
    // for the host id it computes once per process.
    for (const Host& h : hosts_) {
      std::string out;
      bool up = false;
      for (int tries = 0; tries < 250 && !up; ++tries) {
        shell("ip -n " + h.netns + " link show eth0", out);
        up = out.find("LOWER_UP") != std::string::npos;
        if (!up) usleep(20'000);
      }
      if (!up) throw std::runtime_error("NetnsHosts: eth0 of " + h.netns + " has no carrier: " + out);
    }
  } catch (...) {
    remove();
    throw;
  }
}

NetnsHosts::~NetnsHosts() { remove(); }

void NetnsHosts::remove() {
  if (removed_) return;
  removed_ = true;
  std::vector<std::string> all{bridge_};
  for (const auto& h : hosts_) all.push_back(h.netns);
  std::string out;
  shell(removal_script(all), out);
  g_cleanup_script[0] = 0;
  for (int i = 0; i < 3; ++i) sigaction(kSignals[i], &g_previous[i], nullptr);
}

std::string NetnsHosts::exec_prefix(std::size_t i) const {
  return "ip netns exec " + hosts_.at(i).netns + " ";
}

std::vector<pid_t> NetnsHosts::pids(std::size_t i) const {
  std::string out;
  std::vector<pid_t> result;
  if (shell("ip netns pids " + hosts_.at(i).netns, out) != 0) return result;
  std::istringstream in(out);
  long p = 0;
  while (in >> p) result.push_back(static_cast<pid_t>(p));
  return result;
}

unsigned long NetnsHosts::netns_inode(pid_t pid) {
  struct stat st {};
  const std::string path = "/proc/" + std::to_string(pid) + "/ns/net";
  if (stat(path.c_str(), &st) != 0) return 0;
  return static_cast<unsigned long>(st.st_ino);
}

}  // namespace skinwbc::test
