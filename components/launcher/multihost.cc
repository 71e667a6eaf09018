#include "components/launcher/multihost.h"

#include <arpa/inet.h>
#include <unistd.h>

#include <tinyxml2.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>

namespace skinwbc::launcher {

namespace {

using tinyxml2::XMLElement;

std::string at(const runtime::GraphSpec& g, int line) {
  return g.file + ":" + std::to_string(line) + ": ";
}

std::string host_list(const runtime::GraphSpec& g) {
  std::string s;
  for (const auto& h : g.hosts) s += (s.empty() ? "" : ", ") + h.name;
  return s;
}

void check_address(const runtime::GraphSpec& g, const runtime::HostSpec& h) {
  in_addr a{};
  if (inet_pton(AF_INET, h.address.c_str(), &a) != 1) {
    throw runtime::ConfigError(at(g, h.line) + "<host name=\"" + h.name +
                               "\">: attribute 'address': expected an IPv4 address, got '" +
                               h.address + "'");
  }
  if ((ntohl(a.s_addr) >> 24) == 127) {
    // Every host would whitelist its own loopback: they would not reach
    // each other, and on one machine they would all be one host.
    throw runtime::ConfigError(at(g, h.line) + "<host name=\"" + h.name +
                               "\">: attribute 'address': expected an address other hosts "
                               "can reach, got the loopback address '" +
                               h.address + "'");
  }
}

XMLElement* child(XMLElement* parent, const char* name) {
  return parent == nullptr ? nullptr : parent->FirstChildElement(name);
}

void remove_children(XMLElement* parent, const char* name) {
  for (XMLElement* e = parent->FirstChildElement(name); e != nullptr;) {
    XMLElement* next = e->NextSiblingElement(name);
    parent->DeleteChild(e);
    e = next;
  }
}

XMLElement* add(XMLElement* parent, const char* name, const std::string& text = "") {
  XMLElement* e = parent->GetDocument()->NewElement(name);
  if (!text.empty()) e->SetText(text.c_str());
  parent->InsertEndChild(e);
  return e;
}

/// <NAME><locator><udpv4><address>A</address></udpv4></locator>...</NAME>
void add_locator_list(XMLElement* parent, const char* name,
                      const std::vector<std::string>& addresses) {
  XMLElement* list = add(parent, name);
  for (const auto& a : addresses) add(add(add(list, "locator"), "udpv4"), "address", a);
}

}  // namespace

const runtime::HostSpec& find_host(const runtime::GraphSpec& graph, const std::string& name) {
  for (const auto& h : graph.hosts) {
    if (h.name == name) return h;
  }
  if (graph.hosts.empty()) {
    throw runtime::ConfigError(graph.file + ": graph '" + graph.name +
                               "' has no <host> elements: it is a single-host graph (run it "
                               "with `skinwbc up`), host '" +
                               name + "' is not in it");
  }
  throw runtime::ConfigError(graph.file + ": no host named '" + name + "' in graph '" +
                             graph.name + "' (hosts: " + host_list(graph) + ")");
}

std::vector<std::string> components_on_host(const runtime::GraphSpec& graph,
                                            const std::string& host) {
  const runtime::HostSpec& wanted = find_host(graph, host);
  std::vector<std::string> names;
  for (const auto& c : graph.components) {
    if (!c.host.empty()) {
      bool known = false;
      for (const auto& h : graph.hosts) known = known || h.name == c.host;
      if (!known) {
        throw runtime::ConfigError(at(graph, c.line) + "component '" + c.name +
                                   "': attribute 'host': expected one of the graph's hosts (" +
                                   host_list(graph) + "), got '" + c.host + "'");
      }
    }
    const std::string& placed = c.host.empty() ? graph.hosts.front().name : c.host;
    if (placed == wanted.name) names.push_back(c.name);
  }
  return names;
}

std::string host_profile_xml(const runtime::GraphSpec& graph, const std::string& host,
                             const std::string& base_profile_path) {
  const runtime::HostSpec& self = find_host(graph, host);
  std::set<std::string> seen;
  std::vector<std::string> peers;
  for (const auto& h : graph.hosts) {
    check_address(graph, h);
    if (!seen.insert(h.address).second) {
      throw runtime::ConfigError(at(graph, h.line) + "<host name=\"" + h.name +
                                 "\">: attribute 'address': '" + h.address +
                                 "' is already another host's");
    }
    peers.push_back(h.address);
  }

  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(base_profile_path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error(base_profile_path + ": cannot read the base DDS profile: " +
                             doc.ErrorStr());
  }
  auto fail = [&](const std::string& what) {
    return std::runtime_error(base_profile_path + ": not a skinwbc DDS profile: " + what);
  };
  XMLElement* profiles = child(doc.RootElement(), "profiles");
  if (profiles == nullptr) throw fail("no <dds><profiles>");
  XMLElement* participant = nullptr;
  for (XMLElement* p = profiles->FirstChildElement("participant"); p != nullptr;
       p = p->NextSiblingElement("participant")) {
    const char* n = p->Attribute("profile_name");
    if (n != nullptr && std::string(n) == "skinwbc_participant") participant = p;
  }
  if (participant == nullptr) throw fail("no <participant profile_name=\"skinwbc_participant\">");
  // The transports every participant profile used (UDP on localhost; the
  // shared memory of skinwbc_participant_shm) go, and with them the other
  // participant profiles: this host's profile replaces them all.
  std::set<std::string> old_ids;
  for (XMLElement* p = profiles->FirstChildElement("participant"); p != nullptr;) {
    XMLElement* next = p->NextSiblingElement("participant");
    for (XMLElement* t = child(child(child(p, "rtps"), "userTransports"), "transport_id"); t != nullptr;
         t = t->NextSiblingElement("transport_id")) {
      if (t->GetText() != nullptr) old_ids.insert(t->GetText());
    }
    if (p != participant) profiles->DeleteChild(p);
    p = next;
  }
  XMLElement* rtps = child(participant, "rtps");
  if (rtps == nullptr) throw fail("the participant profile has no <rtps>");

  // Keep the UDP descriptor's initial-peer probing range.
  XMLElement* descriptors = child(profiles, "transport_descriptors");
  if (descriptors == nullptr) {
    descriptors = doc.NewElement("transport_descriptors");
    profiles->InsertFirstChild(descriptors);
  }
  std::string peers_range = "32";
  for (XMLElement* d = descriptors->FirstChildElement("transport_descriptor"); d != nullptr;) {
    XMLElement* next = d->NextSiblingElement("transport_descriptor");
    XMLElement* id = child(d, "transport_id");
    if (id != nullptr && id->GetText() != nullptr && old_ids.count(id->GetText()) != 0) {
      XMLElement* range = child(d, "maxInitialPeersRange");
      if (range != nullptr && range->GetText() != nullptr) peers_range = range->GetText();
      descriptors->DeleteChild(d);
    }
    d = next;
  }
  const std::string transport_id = "skinwbc_udp_" + self.name;
  XMLElement* udp = add(descriptors, "transport_descriptor");
  add(udp, "transport_id", transport_id);
  add(udp, "type", "UDPv4");
  add(add(udp, "interfaceWhiteList"), "address", self.address);
  add(udp, "maxInitialPeersRange", peers_range);

  remove_children(rtps, "useBuiltinTransports");
  remove_children(rtps, "userTransports");
  // Built-in transports off: Fast DDS would otherwise add its own UDPv4 on
  // every interface and shared memory (XML order: these lead <rtps>).
  XMLElement* builtin_off = doc.NewElement("useBuiltinTransports");
  builtin_off->SetText("false");
  XMLElement* users = doc.NewElement("userTransports");
  add(users, "transport_id", transport_id);
  rtps->InsertFirstChild(users);
  rtps->InsertFirstChild(builtin_off);

  XMLElement* builtin = child(rtps, "builtin");
  if (builtin == nullptr) builtin = add(rtps, "builtin");
  for (const char* n : {"metatrafficUnicastLocatorList", "metatrafficMulticastLocatorList",
                        "initialPeersList"}) {
    remove_children(builtin, n);
  }
  // A custom metatraffic unicast locator removes the default multicast ones.
  add_locator_list(builtin, "metatrafficUnicastLocatorList", {self.address});
  add_locator_list(builtin, "initialPeersList", peers);

  const std::string note = " Generated by skinwbc for host '" + self.name + "' (" + self.address +
                           ") of graph '" + graph.name + "' from " + base_profile_path +
                           ": only the participant's transports and discovery differ. ";
  tinyxml2::XMLNode* first = doc.FirstChild();
  if (first != nullptr && first->ToDeclaration() != nullptr) {
    doc.InsertAfterChild(first, doc.NewComment(note.c_str()));
  } else {
    doc.InsertFirstChild(doc.NewComment(note.c_str()));
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  return printer.CStr();
}

HostProfile::HostProfile(const runtime::GraphSpec& graph, const std::string& host,
                         const std::string& base_profile_path) {
  const std::string xml = host_profile_xml(graph, host, base_profile_path);
  std::string templ =
      (std::filesystem::temp_directory_path() / ("skinwbc_host_" + host + "_XXXXXX")).string();
  if (mkdtemp(templ.data()) == nullptr) {
    throw std::runtime_error("cannot create a folder for host '" + host +
                             "''s DDS profile: " + std::strerror(errno));
  }
  dir_ = templ;
  path_ = dir_ + "/fastdds_" + host + ".xml";
  std::ofstream out(path_);
  out << xml;
  out.close();
  if (!out) {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
    throw std::runtime_error(path_ + ": cannot write host '" + host + "''s DDS profile");
  }
}

HostProfile::~HostProfile() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

}  // namespace skinwbc::launcher
