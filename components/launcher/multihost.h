#pragma once
/// @file
/// One graph across hosts: which components a host runs, and the Fast DDS
/// profile a host's processes use so that DDS carries the graph between
/// hosts and nothing else.
///
/// A multi-host graph names its hosts and places each component on one:
///
///     <host name="h1" address="10.213.0.1"/>
///     <host name="h2" address="10.213.0.2"/>
///     <component name="sim" executable="skinwbc_sim" host="h1"> ...
///
/// (a component without `host` runs on the first host). `skinwbc agent
/// --graph FILE --host h1` on each host starts that host's components with
/// the host's profile (components/launcher/agent.cc, docs/MULTIHOST.md).
///
/// The host's profile is the shipped profile (deploy/fastdds_profile.xml)
/// with only the participant's transports and discovery replaced — the QoS
/// profiles are taken from that file as they are, never restated here:
///   - one UDPv4 transport whose interface whitelist is the host's address;
///   - no shared-memory transport: hosts share no memory. In namespaces on
///     one machine they do share /dev/shm, and Fast DDS 2.9 would use it
///     between two of them whenever their processes compute the same 16-bit
///     host id (a hash of the hostname and the IPv4 addresses of the running
///     interfaces, taken once per process; docs/MULTIHOST.md) — a test of
///     "hosts" would then prove nothing about the network;
///   - metatraffic (discovery) unicast on the host's address, which also
///     removes Fast DDS's default multicast locators: no multicast at all;
///   - initial peers: every host's address (participant ids 0-31 probed, as
///     the shipped profile's maxInitialPeersRange says).
#include <string>
#include <vector>

#include "components/runtime/params.h"

namespace skinwbc::launcher {

/// The host called `name`; ConfigError naming the graph file and the hosts
/// it has otherwise (or saying it has none).
const runtime::HostSpec& find_host(const runtime::GraphSpec& graph, const std::string& name);

/// The components placed on `host` (the graph's order): those whose `host`
/// attribute names it, and, on the first host, those without one. Throws
/// ConfigError (file:line) if a component names a host the graph lacks.
std::vector<std::string> components_on_host(const runtime::GraphSpec& graph,
                                            const std::string& host);

/// The XML text of `host`'s Fast DDS profile: `base_profile_path` (a profile
/// like deploy/fastdds_profile.xml, with a participant profile named
/// "skinwbc_participant") with that participant's transports and discovery
/// locators replaced as described above. Throws ConfigError on a bad host or
/// address and std::runtime_error naming the base file if it is not such a
/// profile.
std::string host_profile_xml(const runtime::GraphSpec& graph, const std::string& host,
                             const std::string& base_profile_path);

/// `host_profile_xml()` written to a file in a temporary folder of its own
/// (under $TMPDIR or /tmp), both removed when this goes.
class HostProfile {
 public:
  HostProfile(const runtime::GraphSpec& graph, const std::string& host,
              const std::string& base_profile_path);
  ~HostProfile();
  HostProfile(const HostProfile&) = delete;
  HostProfile& operator=(const HostProfile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  std::string path_;
};

}  // namespace skinwbc::launcher
