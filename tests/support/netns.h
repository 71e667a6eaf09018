#pragma once
/// @file
/// "Hosts" for multi-host tests, made of Linux network namespaces on this
/// machine.
///
/// NetnsHosts(n) creates n namespaces, each with one veth interface `eth0`
/// (address 10.213.X.i/24, X unique to this test process) and its loopback
/// up, all joined to a bridge that lives in a namespace of its own — nothing
/// is created in the root namespace, so no address of these hosts is
/// reachable from it, and no other address is reachable from them. Commands
/// run on a host with `ip netns exec NAME ...` (exec_prefix()).
///
/// Everything is removed in the destructor, and on SIGINT/SIGTERM/SIGHUP
/// (a handler runs a prepared shell script, then the default action):
/// processes still in a namespace are SIGKILLed, then the namespaces are
/// deleted (which deletes their interfaces). Namespaces a crashed earlier
/// run left (same name prefix, its pid gone) are removed at construction.
///
/// Needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN) and iproute2; a test checks
/// unavailable_reason() first and skips with it.
#include <sys/types.h>

#include <string>
#include <vector>

namespace skinwbc::test {

class NetnsHosts {
 public:
  struct Host {
    std::string name;       // h1, h2, ...
    std::string netns;      // the namespace's name
    std::string address;    // IPv4 on its eth0
  };

  /// Why namespace hosts cannot be made on this machine (not root, no `ip`,
  /// `ip netns add` refused), or "" if they can. Tries once and caches.
  static std::string unavailable_reason();

  /// Creates hosts h1 … hn. Throws std::runtime_error with the failing
  /// command and its output (and removes what it had made).
  explicit NetnsHosts(int n);
  ~NetnsHosts();
  NetnsHosts(const NetnsHosts&) = delete;
  NetnsHosts& operator=(const NetnsHosts&) = delete;

  const std::vector<Host>& hosts() const { return hosts_; }
  const Host& host(std::size_t i) const { return hosts_.at(i); }
  const std::string& bridge_netns() const { return bridge_; }
  /// "ip netns exec <netns> " for host i: prefix a command with it.
  std::string exec_prefix(std::size_t i) const;
  /// The processes now in host i's namespace (`ip netns pids`).
  std::vector<pid_t> pids(std::size_t i) const;
  /// The network namespace inode of `pid` (/proc/PID/ns/net), 0 if unknown:
  /// two processes are on the same "host" exactly when these are equal.
  static unsigned long netns_inode(pid_t pid);

  /// Remove everything now (the destructor calls it; idempotent).
  void remove();

 private:
  std::string prefix_;
  std::string bridge_;
  std::vector<Host> hosts_;
  bool removed_ = false;
};

/// Run `command` through /bin/sh, stdout and stderr into `output`; the exit
/// code (128 + signal if killed).
int shell(const std::string& command, std::string& output);

}  // namespace skinwbc::test
